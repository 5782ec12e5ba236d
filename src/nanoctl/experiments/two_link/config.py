"""Configuration of the ``two_link`` experiment (Sec. V.B, paper 5): the pydantic ``Config`` with Table 2, ``QUICK``,
the working and as-printed critic settings and the ablation list of our design.

One job: the validated settings. Where a value comes from is said at the field; departures carry a
``# Deviation:`` comment.
"""

from __future__ import annotations

from pydantic import Field

from nanoctl.config import StrictModel
from nanoctl.experiments._paper5 import CriticSettings, ObserverSettings

NAME = "two_link"

#: Working settings. alpha_a = 0.5: (32) asks alpha_a |phi_a|^2 < g_min/g_max^2 ~ 9 here
#: (g = lam T M^-1); alpha_a |phi_a|^2 <= 5 sits inside. J-bar weight 0: with r(k) ~ R |G(0)|^2 ~ 6600
#: per step the critic output is ~1e4 and any visible weight on it wrecks the loop.
WORKING = dict(Q=1.0, R=2.0, alpha_a=0.5, alpha_c=1e-4, l1=0.1, mapping="filtered", lam=0.2,
               critic_rule="residual_gradient", jbar_weight=0.0, anti_windup=True, kv=300.0)
PRINTED = dict(Q=1.0, R=2.0, alpha_a=1e-5, alpha_c=1e-4, l1=0.1, bounded=False)  # Table 2, paper 5


class ArmModelLearningSettings(StrictModel):
    """The arm's model-learning critic (``nanoctl.control.arm_model_learning``; Q, R from ``state_feedback``)."""

    settle_time_s: float = Field(1.0, ge=0)  # [s], design goal: enter and hold the band from this time on
    hold_weight: float = Field(1e6, ge=1)  # [-], factor on Q from the settling time on
    input_gain_factor: float = Field(0.5, gt=0)  # [-], prior input gain = this x the true T M(q0)^-1 (a factor 2 low)
    rls_p0: float = Field(1e6, gt=0)  # [-], initial RLS covariance (identity times this)
    forgetting: float = Field(0.999, gt=0, le=1)  # [-], RLS forgetting factor
    model_tol: float = Field(0.02, ge=0)  # [-], the critic is recomputed once the input gain moved by this (relative)
    observer_gain: float = Field(1.0, gt=0, lt=2)  # [-], L of the output-feedback velocity correction
    critic_on: bool = True  # False: the critic_off ablation (next stage cost instead of the critic's cost-to-go)


#: The working design with its critic removed (summary["ablation"]).
ABLATION_MODEL_LEARNING = [
    ("working", {}),
    ("critic_off", {"critic_on": False}),  # action = argmin R |v|^2 + Q_{k+1} |q(k+1)|^2: the critic's cost-to-go removed
]


class Config(StrictModel):
    """Configuration of the two-link experiment (defaults: Sec. V.B and Table 2, paper 5, plus stated choices)."""

    trials: int = Field(20, ge=1, le=10000)  # [-], Monte Carlo trials per controller (own noise and NN seeds each)
    duration_s: float = Field(3.0, gt=0)  # [s], length of each closed-loop run
    dt: float = Field(1e-3, gt=0)  # [s], Sec. V.B, paper 5
    substeps: int = Field(1, ge=1, le=100000)  # [-], RK4 steps per sample
    q0_deg: float = 10.0  # [deg], Sec. V.B, paper 5
    disturbance_bound: float = Field(0.1, ge=0)  # [N m], d_m of Table 2, paper 5
    torque_bound: float = Field(100.0, gt=0)  # [N m]
    settle_band_deg: float = Field(0.2, gt=0)  # [deg], joint-angle band for the settling time
    model_learning: ArmModelLearningSettings = ArmModelLearningSettings()  # our working design (state/output feedback)
    state_feedback: CriticSettings = CriticSettings(**WORKING)  # the previous working variant (tracking critic)
    state_feedback_as_printed: CriticSettings = CriticSettings(**PRINTED)  # the scheme of paper 5 exactly as printed
    observer: ObserverSettings = ObserverSettings(kind="residual", alpha_o=0.01, b0=0.0, n_o=5)  # NN observer of the tracking variant
    observer_as_printed: ObserverSettings = ObserverSettings(alpha_o=0.01, n_o=5, l2=0.5)  # Table 2, paper 5
    pd_kp: float = Field(300.0, ge=0)  # [N m/rad]
    pd_kd: float = Field(60.0, ge=0)  # [N m s/rad]
    optimum_max_iter: int = Field(200, ge=1, le=100000)  # [-], iteration cap of each iLQR optimum (the cost baseline)
    band_bisections: int = Field(3, ge=0, le=50)  # [-], bisections of log(weight) once a weight holds the band
    band_weights: list[float] = [1e5, 10**5.5, 1e6, 10**6.5, 1e7, 10**7.5, 1e8, 10**8.5, 1e9]  # [-], error-weight factors after the settling time, tried in turn (each warm-started from the last)
    workers: int = Field(2, ge=1, le=64)  # worker processes for independent trials (results do not depend on it)


QUICK = {"trials": 3, "duration_s": 1.5, "optimum_max_iter": 60}
