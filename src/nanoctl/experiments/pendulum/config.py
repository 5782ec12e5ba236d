"""Configuration of the ``pendulum`` experiment (Sec. V.A, paper 5): the pydantic ``Config`` with Table 2, ``QUICK``,
the working critic settings, the ablation lists and the ``nanoctl simulate`` configuration.

One job: the validated settings. Where a value comes from is said at the field; departures carry a
``# Deviation:`` comment.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from nanoctl.config import StrictModel
from nanoctl.experiments._paper5 import CriticSettings, ObserverSettings

NAME = "pendulum"

#: Working state-feedback settings (each departure is a Deviation in the controller module).
#: alpha_a = 1: condition (32) asks alpha_a |phi_a|^2 < g_min/g_max^2 ~ 1/(lam T) = 40 for the
#: filtered mapping; alpha_a |phi_a|^2 <= 10 sits inside it.
WORKING = dict(mapping="filtered", lam=0.5, alpha_a=1.0, critic_rule="residual_gradient", jbar_weight=0.01,
               anti_windup=True)


class ModelLearningSettings(StrictModel):
    """The model-learning critic (``nanoctl.control.model_learning_critic``; Q, R from ``state_feedback``)."""

    gamma: float = Field(1.0, gt=0, le=1)  # [-], discount of the critic's Bellman sweeps (1: the undiscounted cost charged)
    n_theta: int = Field(60, ge=4, le=1000)  # [-], critic grid nodes over the wrapped angle [-pi, pi)
    n_omega: int = Field(41, ge=3, le=1000)  # [-], critic grid nodes over [-omega_max, omega_max]
    omega_max: float = Field(8.0, gt=0)  # [rad/s], half-width of the critic grid in omega
    n_u_sweep: int = Field(7, ge=3, le=1001)  # [-], action candidates per grid node in a Bellman sweep (at torque_bound; same spacing for wider bounds)
    n_u_act: int = Field(41, ge=3, le=10001)  # [-], action candidates of the applied action (at torque_bound; same spacing for wider bounds)
    max_sweeps: int = Field(4, ge=0, le=10000)  # [-], Bellman sweeps per sample at most
    eval_sweeps: int = Field(8, ge=0, le=10000)  # [-], policy-evaluation sweeps after each Bellman sweep
    sweep_tol: float = Field(0.1, gt=0)  # [-], stop sweeping when span(V_new - V_old) is below this
    model_tol: float = Field(3e-2, ge=0)  # [-], a settled critic is swept again once a model weight moved by this (relative)
    input_gain_guess: float = Field(0.5, gt=0)  # [rad/s^2 per N m], true 3/(4 m l^2) = 1
    rls_p0: float = Field(100.0, gt=0)  # [-], initial RLS covariance (identity times this)
    observer_gain: float = Field(0.6, gt=0, le=2)  # [-], L of the output-feedback velocity correction
    search_range: float = Field(20.0, gt=0)  # [N m], the action's range when there is no torque bound
    critic_on: bool = True  # False: the critic_off ablation (action from Q theta(k+1)^2 instead of V)


class Config(StrictModel):
    """Configuration of the pendulum experiment (defaults: Sec. V.A and Table 1, paper 5, plus stated choices)."""

    trials: int = Field(100, ge=1, le=100000)  # [-], Monte Carlo trials per controller (own noise and NN seeds each)
    duration_s: float = Field(20.0, gt=0)  # [s], length of each closed-loop run
    dt: float = Field(0.05, gt=0)  # [s], Sec. V.A, paper 5
    substeps: int = Field(2, ge=1, le=1000)  # RK4 steps per sample; halving the step changes theta by < 1e-6 rad (test)
    m: float = Field(1.0 / 3.0, gt=0)  # [kg], Sec. V.A, paper 5
    l: float = Field(1.5, gt=0)  # [m], Sec. V.A, paper 5
    noise_bound: float = Field(0.02, ge=0)  # [rad/s], Sec. V.A, paper 5 (d_m)
    torque_bound: float = Field(5.0, ge=0)  # [N m], 0 = no bound
    torque_sweep: list[float] = [2.0, 5.0, 10.0, 0.0]  # [N m], 0 = no bound
    sweep_trials: int = Field(20, ge=1, le=100000)  # [-], trials per controller and bound in the torque sweep and the ablation
    success_tol_rad: float = Field(0.05, gt=0)  # [rad], |theta| band for success (held for hold_s until the end)
    hold_s: float = Field(2.0, ge=0)  # [s], time inside the band at the end that counts as a success
    model_learning: ModelLearningSettings = ModelLearningSettings()  # the model-learning critic (state/output feedback)
    state_feedback: CriticSettings = CriticSettings(**WORKING)  # the previous working variant (tracking critic)
    state_feedback_as_printed: CriticSettings = CriticSettings(bounded=False)  # the scheme of paper 5 exactly as printed
    observer: ObserverSettings = ObserverSettings(kind="residual", alpha_o=0.01)  # working NN observer of the tracking variant
    observer_as_printed: ObserverSettings = ObserverSettings()  # the observer of Eq. (52), paper 5, as printed
    optimum_max_iter: int = Field(200, ge=1, le=100000)  # [-], iteration cap of the iLQR optimum (the cost baseline)
    workers: int = Field(2, ge=1, le=64)  # worker processes for independent trials (results do not depend on it)


#: One departure undone at a time (labels appear in the report's ablation table).
ABLATION = [
    ("working", {}),
    ("no J-bar (critic unused)", {"jbar_weight": 0.0}),
    ("J-bar weight 1 (as printed)", {"jbar_weight": 1.0}),
    ("critic update (24) as printed", {"critic_rule": "as_printed"}),
    ("no anti-windup", {"anti_windup": False}),
    ("alpha_a = 0.1 (Table 1)", {"alpha_a": 0.1}),
    ("mapping as printed (x2 = theta + T omega)", {"mapping": "as_printed"}),
]

#: The working design with one piece removed (summary["ablation"]).
ABLATION_MODEL_LEARNING = [
    ("working", {}),
    ("critic_off", {"critic_on": False}),  # action = argmin R u^2 + Q theta(k+1)^2: the critic's cost-to-go removed
]

QUICK = {"trials": 6, "sweep_trials": 3, "duration_s": 12.0, "optimum_max_iter": 150, "torque_sweep": [2.0, 5.0, 0.0]}


class SimConfig(Config):
    """``nanoctl simulate`` with ``experiment = "pendulum"``: one closed loop (the experiment's keys + ``controller``)."""

    controller: Literal["state_feedback", "output_feedback", "state_feedback_as_printed", "output_feedback_as_printed",
                        "lqr", "zero_control"] = "state_feedback"  # controller of the one closed loop (not the optimum)
