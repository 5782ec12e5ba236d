"""Experiment ``pendulum``: swing-up and balance with the online adaptive critic, Sec. V.A, paper 5.

Eq. (55), m = 1/3, l = 3/2, ZOH step 0.05 s, start at theta = pi, bounded
uniform disturbance on [-0.02, 0.02] (rad/s added to omega each step: the
d(k) of Eq. (1) on the last state), Table 1 parameters. 100 trials with
different seeds per controller.

Choices where the paper is silent (all configurable):

- torque bound |F| <= 5 N m (a real actuator has one; 5 N m just exceeds the
  peak gravity torque m g l = 4.9 N m, so a tracking design can lift the
  pendulum in one go; the sweep reports 2, 5, 10 N m and none);
- run length 20 s; success: the wrapped angle stays below 0.05 rad from some
  step on to the end, with at least 2 s of hold, and the run did not diverge;
- the cost of every row is the same: r(k) = Q theta(k)^2 + R F(k)^2
  (Eq. (3), paper 5, Q = R = 0.1, theta wrapped, F the applied torque);
  ``cost`` is its discounted sum (2) with gamma = 0.5, ``cost_total`` the
  undiscounted sum over the run (plus Q theta_N^2), and
  ``cost_ratio_to_optimum`` = mean cost_total / the iLQR optimum of that same
  undiscounted cost for the noise-free model from theta = pi under the same bound.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from nanoctl.config import StrictModel, validate
from nanoctl.control.gain_check import check_theorem1, check_theorem2, input_gain_range
from nanoctl.control import model_learning_critic as mlc
from nanoctl.control.linear import lqr_gain
from nanoctl.control.optimum import ilqr
from nanoctl.experiments._paper5 import (CriticSettings, ObserverSettings, map_trials, run_critic_trial,
                                         run_linear_trial, settle_index, summarize_costs)
from nanoctl.experiments.registry import claim, describe
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics
from nanoctl.sim.cost import discounted_cost
from nanoctl.sim.noise import UniformNoise
from nanoctl.sim.trajectory import Trajectory

NAME = "pendulum"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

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

#: 'Near optimal' threshold of the claims (ours): cost_total within this factor of the optimum.
NEAR_OPTIMAL_RATIO = 1.10
#: 'The observer estimates the state' threshold (ours): RMS velocity error below this fraction of the peak velocity.
OBSERVER_TOL = 0.05

QUICK = {"trials": 6, "sweep_trials": 3, "duration_s": 12.0, "optimum_max_iter": 150, "torque_sweep": [2.0, 5.0, 0.0]}


def _bound(b: float) -> np.ndarray:
    return np.array([b if b > 0 else np.inf])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _metrics(res: dict, cfg: Config, n_steps: int, Q: float, R: float, gamma: float) -> dict[str, Any]:
    th = _wrap(res["X"][:, 0])
    U = res["U"][:, 0]
    if res["diverged"]:
        return {"success": False, "settle_time_s": None, "cost": math.inf, "cost_total": math.inf, "diverged": True}
    r = Q * th[:-1] ** 2 + R * U**2
    k = settle_index(th, cfg.success_tol_rad)
    hold = int(round(cfg.hold_s / cfg.dt))
    ok = k is not None and k <= n_steps - hold
    return {"success": bool(ok), "settle_time_s": (k * cfg.dt if ok else None), "cost": discounted_cost(r, gamma),
            "cost_total": float(np.sum(r) + Q * th[-1] ** 2), "diverged": False}


def lqr_gain_of(cfg: Config) -> np.ndarray:
    """The LQR gain of the ``lqr`` baseline: ``control.dlqr`` on the ZOH linearisation of Eq. (55), paper 5, at upright."""
    p = PendulumParams(m=cfg.m, l=cfg.l)
    A = np.array([[0.0, 1.0], [p.input_gain * p.m * p.g * p.l, 0.0]])  # Eq. (55) linearised at theta = 0
    B = np.array([[0.0], [p.input_gain]])
    return lqr_gain(A, B, cfg.dt, np.diag([cfg.state_feedback.Q, 0.0]), np.array([[cfg.state_feedback.R]]))


#: Energy-pumping starts of the optimum: (kick steps, pumping gain k_E [1/(J s)], energy target / m g l).
SWING_STARTS = [(3, 0.2, 1.1), (6, 0.2, 1.0), (1, 0.5, 1.0), (1, 2.0, 1.0), (12, 0.5, 1.0)]


def _swing_guesses(cfg: Config, n: int, bound: float) -> list[np.ndarray]:
    """Control sequences (n, 1) of energy-pumping swing-ups, the starts of the optimum that swing back.

    A kick of ``u = +bound`` for a few steps, then ``F = k_E (E_top - E) omega`` with the energy
    ``E = 1/2 I omega^2 + m g l cos theta`` (I = 4 m l^2 / 3, Eq. (55), paper 5; dE/dt = F omega, so this
    pumps energy towards E_top = m g l, the upright at rest; Astrom & Furuta 2000), and LQR once
    |theta| < 0.6 rad; saturated at the bound. Noise-free, known model: starting points only.
    """
    from nanoctl.control.optimum import rollout

    p = PendulumParams(m=cfg.m, l=cfg.l)
    pa = p.as_array()
    K = lqr_gain_of(cfg)[0]
    inertia, mgl = 1.0 / p.input_gain, p.m * p.g * p.l
    b = bound if bound > 0 else 5.0
    out = []
    for kick, ke, e_top in SWING_STARTS:
        x = np.array([np.pi, 0.0])
        U = np.zeros((n, 1))
        for k in range(n):
            th = float(_wrap(np.array([x[0]]))[0])
            if k < kick:
                u = b
            elif abs(th) < 0.6 and abs(x[1]) < 3.0:
                u = -(K[0] * th + K[1] * x[1])
            else:
                u = ke * (e_top * mgl - (0.5 * inertia * x[1] ** 2 + mgl * np.cos(th))) * x[1]
            U[k, 0] = min(max(u, -b), b)
            x = rollout(pendulum_dynamics, pa, x, cfg.dt, cfg.substeps, U[k:k + 1])[1]
        out.append(U)
    return out


def optimum(cfg: Config, *, extra_guesses: list[np.ndarray] = ()) -> Any:
    """The known-model optimum of exactly the cost charged: wrapped angle, same map, bound, horizon, noise-free.

    ``sum_{k<N} Q wrap(theta_k)^2 + R F_k^2 + Q wrap(theta_N)^2`` from theta = pi by iLQR
    (:func:`nanoctl.control.optimum.ilqr` with ``wrap=True``) from zero, the energy-pumping swing-ups of
    :func:`_swing_guesses` and any ``extra_guesses`` (closed-loop control sequences); the best is kept.
    Checked against CasADi/IPOPT on the same discretisation (``tests/control/test_optimum_nlp.py``).
    """
    p = PendulumParams(m=cfg.m, l=cfg.l)
    n = int(round(cfg.duration_s / cfg.dt))
    guesses = [np.zeros((n, 1))] + _swing_guesses(cfg, n, cfg.torque_bound)
    guesses += [np.asarray(g, float).reshape(n, 1) for g in extra_guesses if np.asarray(g).shape[0] == n]
    return ilqr(pendulum_dynamics, p.as_array(), np.array([np.pi, 0.0]), dt=cfg.dt, substeps=cfg.substeps, n_steps=n,
                Q=cfg.state_feedback.Q, R=cfg.state_feedback.R, u_max=_bound(cfg.torque_bound),
                initial_guesses=guesses, max_iter=cfg.optimum_max_iter, wrap=True)


# ---- the model-learning critic's closed loop (its own compiled kernel, outside nanoctl.sim) ---------------
def model_learning_config(cfg: Config, torque_bound: float) -> mlc.ModelLearningCriticConfig:
    """The controller's configuration: what it knows is T, the bound (or the search range) and Q, R."""
    s = cfg.model_learning
    u_max = torque_bound if torque_bound > 0 else s.search_range
    # The candidates keep the spacing they have at the configured bound when the range is wider (the torque
    # sweep, no bound): 7 candidates over +-20 N m (6.7 N m apart) left the critic oscillating between
    # neighbouring greedy actions, never settling (4 sweeps every sample); 25 (1.7 N m apart) settle.
    ref = cfg.torque_bound if cfg.torque_bound > 0 else s.search_range
    n_u_sweep, n_u_act = (max(n, 1 + math.ceil((n - 1) * u_max / ref - 1e-9)) for n in (s.n_u_sweep, s.n_u_act))
    return mlc.ModelLearningCriticConfig(
        dt=cfg.dt, u_max=u_max, Q=cfg.state_feedback.Q,
        R=cfg.state_feedback.R, gamma=s.gamma, n_theta=s.n_theta, n_omega=s.n_omega, omega_max=s.omega_max,
        n_u_sweep=n_u_sweep, n_u_act=n_u_act, max_sweeps=s.max_sweeps, eval_sweeps=s.eval_sweeps,
        sweep_tol=s.sweep_tol, model_tol=s.model_tol, input_gain_guess=s.input_gain_guess, rls_p0=s.rls_p0,
        observer_gain=s.observer_gain, critic_on=s.critic_on)


def _run_model_learning_trial(cfg: Config, dist: np.ndarray, n: int, torque_bound: float, *,
                              output_feedback: bool) -> dict:
    """One trial of :mod:`nanoctl.control.model_learning_critic` from theta = pi on the same plant and noise."""
    p = PendulumParams(m=cfg.m, l=cfg.l)
    return mlc.run_trial(pendulum_dynamics, p.as_array(), model_learning_config(cfg, torque_bound),
                         x0=np.array([np.pi, 0.0]), n_steps=n, dist=np.asarray(dist)[:, 0], substeps=cfg.substeps,
                         output_feedback=output_feedback)
# ------------------------------------------------------------------------------------------------------------


def _run_controller(name: str, cfg: Config, *, trials: int, seed: int, torque_bound: float, keep: int = 1,
                    progress=None) -> tuple[list[dict], list[dict]]:
    p = PendulumParams(m=cfg.m, l=cfg.l)
    pa = p.as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    x0 = np.array([np.pi, 0.0])
    u_max = _bound(torque_bound)
    Q, R, gamma = cfg.state_feedback.Q, cfg.state_feedback.R, cfg.state_feedback.gamma
    if name == "lqr":
        K = lqr_gain_of(cfg)
    bar = progress.bar(trials, f"{NAME}:{name}") if progress else None

    def one(i, drng, wrng):
        dist = UniformNoise(bound=cfg.noise_bound).sample(drng, n, 1, cfg.dt)
        common = dict(dyn=pendulum_dynamics, p=pa, x0=x0, dt=cfg.dt, substeps=cfg.substeps, n_steps=n, dist=dist,
                      dist_mode=0, u_max=u_max)
        if name == "zero_control":
            res = run_linear_trial(K=np.zeros((1, 2)), wrap=True, **common)
        elif name == "lqr":
            res = run_linear_trial(K=K, wrap=True, **common)
        elif name in ("state_feedback", "output_feedback"):
            res = _run_model_learning_trial(cfg, dist, n, torque_bound, output_feedback=name == "output_feedback")
        else:
            printed = name.endswith("as_printed")  # else the previous working variant, "*_tracking"
            crit = cfg.state_feedback_as_printed if printed else cfg.state_feedback
            obs = None
            if name.startswith("output_feedback"):
                obs = cfg.observer_as_printed if printed else cfg.observer
            res = run_critic_trial(wrap=True, critic=crit, observer=obs, weight_rng=wrng, **common)
        return _metrics(res, cfg, n, Q, R, gamma), (res if i < keep else None)

    out = map_trials(one, seed, trials, workers=cfg.workers, bar=bar)
    if bar is not None:
        bar.close()
    metrics = [m for m, _ in out]
    kept = [r for _, r in out if r is not None]
    return metrics, kept


def _row(name: str, metrics: list[dict]) -> dict[str, Any]:
    c = summarize_costs([m["cost"] for m in metrics])
    ct = summarize_costs([m["cost_total"] for m in metrics])
    st = [m["settle_time_s"] for m in metrics if m["settle_time_s"] is not None]
    return {"trials": len(metrics), "successes": int(sum(m["success"] for m in metrics)),
            "diverged": int(sum(m["diverged"] for m in metrics)),
            "cost": c["mean"], "cost_worst": c["worst"], "cost_total": ct["mean"], "cost_total_std": ct["std"],
            "settle_time_s_mean": float(np.mean(st)) if st else None}


def _trajectory(res: dict, seed: int) -> Trajectory:
    n = res["U"].shape[0]
    sig = {"theta": res["X"][:n, 0], "omega": res["X"][:n, 1], "F": res["U"][:, 0]}
    units = {"theta": "rad", "omega": "rad/s", "F": "N m"}
    if "J" in res:
        sig.update({"J_hat": res["J"], "cost_r": res["r"], "bellman_error": res["ec"], "e_n": res["En"][:, 0],
                    "theta_hat": res["Xhat"][:, 0], "omega_hat": res["Xhat"][:, 1],
                    "norm_Wa": res["norms"][:, 0], "norm_Wc": res["norms"][:, 1], "norm_Wo": res["norms"][:, 2]})
        units.update({"J_hat": "1", "cost_r": "1", "bellman_error": "1", "e_n": "rad", "theta_hat": "rad",
                      "omega_hat": "rad/s", "norm_Wa": "1", "norm_Wc": "1", "norm_Wo": "1"})
    return Trajectory(t=res["t"][:n], signals=sig, units=units, status="diverged" if res["diverged"] else "ok",
                      message=(f"diverged at step {n}" if res["diverged"] else ""), seed=seed)


def _figures(out: Path, kept: dict[str, dict], opt, cfg: Config, sweep: dict) -> list[dict]:
    from nanoctl.experiments.plotting import new_figure, save_figure

    figs = []
    for key, fname, title in [("state_feedback", "fig3_state_feedback.png", "state feedback"),
                              ("output_feedback", "fig4_output_feedback.png", "output feedback")]:
        fig, ax = new_figure(2, 1)
        for name, style in [(key, "-"), (f"{key}_tracking", "-."), (f"{key}_as_printed", "--")]:
            r = kept[name]
            ax[0, 0].plot(r["t"], _wrap(r["X"][:, 0]), style, label=name)
            ax[1, 0].plot(r["t"], r["X"][:, 1], style, label=name)
        if key == "output_feedback":
            r = kept[key]
            ax[1, 0].plot(r["t"][:-1], r["Xhat"][:, 1], ":", label="omega estimate (observer)")
        ax[0, 0].set_ylabel("theta [rad]")
        ax[1, 0].set_ylabel("omega [rad/s]")
        ax[1, 0].set_ylim(-8, 8)  # the printed scheme's divergence would flatten the rest
        ax[1, 0].set_xlabel("t [s]")
        fig.suptitle(f"Pendulum, {title} (trial 0; as printed dashed, cut where it diverged)", fontsize=10)
        ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax[1, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        save_figure(fig, out / fname)
        figs.append({"file": fname, "caption": f"Paper 5 Fig. {3 if key == 'state_feedback' else 4} analogue: {title}, "
                     "theta and omega against time: working design, previous variant (dash-dot) and the scheme as printed (dashed)."})
    fig, ax = new_figure(3, 1)
    for name in ("state_feedback_tracking", "state_feedback_as_printed"):
        r = kept[name]
        ax[0, 0].plot(r["t"][:-1], r["J"], label=name)
        ax[1, 0].semilogy(r["t"][:-1], np.maximum(r["norms"][:, 0], 1e-12), label=name)
        ax[2, 0].semilogy(r["t"][:-1], np.maximum(r["norms"][:, 1], 1e-12), label=name)
    ax[0, 0].set_ylabel("critic J_hat [1]")
    ax[1, 0].set_ylabel("|W_a| [1]")
    ax[2, 0].set_ylabel("|W_c| [1]")
    ax[2, 0].set_xlabel("t [s]")
    ax[0, 0].set_ylim(-50, 50)
    ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "learning.png")
    figs.append({"file": "learning.png", "caption": "Critic output J_hat and weight norms, trial 0: the printed critic "
                 "update (24) blows up, the residual-gradient one settles."})
    fig, ax = new_figure(2, 1)
    t_opt = np.arange(opt.X.shape[0]) * cfg.dt
    # The swing-up is mirror-symmetric: show the optimum on the side the learning controller took.
    sf_th = _wrap(kept["state_feedback"]["X"][:, 0])
    opt_th = _wrap(opt.X[:, 0])
    sgn = -1.0 if (np.sign(sf_th[len(sf_th) // 10]) != np.sign(opt_th[len(opt_th) // 10])) else 1.0
    lab = "optimum (iLQR, known model)" + (", mirrored" if sgn < 0 else "")
    ax[0, 0].plot(t_opt, sgn * opt_th, "k-", label=lab)
    ax[1, 0].plot(t_opt[:-1], sgn * opt.U[:, 0], "k-", label=lab)
    for name in ("state_feedback", "output_feedback", "state_feedback_tracking", "lqr"):
        r = kept[name]
        ax[0, 0].plot(r["t"], _wrap(r["X"][:, 0]), label=name)
        ax[1, 0].plot(r["t"][:-1], r["U"][:, 0], label=name)
    ax[0, 0].set_ylabel("theta [rad]")
    ax[1, 0].set_ylabel("F [N m]")
    ax[1, 0].set_xlabel("t [s]")
    ax[0, 0].set_xlim(0, min(cfg.duration_s, 8))
    ax[1, 0].set_xlim(0, min(cfg.duration_s, 8))
    ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "optimum.png")
    figs.append({"file": "optimum.png", "caption": "The learning controllers against the known-model optimum "
                 f"(|F| <= {cfg.torque_bound:g} N m), first seconds of trial 0."})
    fig, ax = new_figure(1, 1)
    labels = [("none" if b <= 0 else f"{b:g}") for b in cfg.torque_sweep]
    xs = np.arange(len(labels))
    names = list(next(iter(sweep.values())).keys()) if sweep else []
    for j, name in enumerate(names):
        ax[0, 0].bar(xs + (j - len(names) / 2) * 0.8 / max(len(names), 1), [sweep[b][name] for b in cfg.torque_sweep],
                     width=0.8 / max(len(names), 1), label=name)
    ax[0, 0].set_xticks(xs, labels)
    ax[0, 0].set_xlabel("torque bound |F| [N m]")
    ax[0, 0].set_ylabel(f"successes of {cfg.sweep_trials}")
    ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "torque_sweep.png")
    figs.append({"file": "torque_sweep.png", "caption": "Successes against the torque bound (no tracking design lifts "
                 "the pendulum at 2 N m < m g l = 4.9 N m: that needs energy pumping)."})
    return figs


def _conditions_text(conds: list[dict]) -> str:
    """'(34) l1 = 0.8 not in (-0.577, 0.577)'-style list of the conditions that fail, from their numbers."""
    bad = [f"{c['equation']}: {c['condition']} = {c['value']:.3g} not in ({c['lower']:.3g}, {c['upper']:.3g})"
           for c in conds if not c["holds"]]
    return "; ".join(bad) if bad else "all hold"


def _failures_text(row: dict) -> str:
    """How the failed trials of a row failed, from its counts."""
    fails = row["trials"] - row["successes"]
    if fails == 0:
        return "no trial failed"
    div = row["diverged"]
    return (f"{fails} failed: {div} diverged, {fails - div} did not stay within the success band to the end "
            "of the run")


def _velocity_error(res: dict, dt: float, skip_s: float = 1.0) -> tuple[float | None, float | None]:
    """RMS of the velocity estimate's error after ``skip_s`` and that RMS relative to the peak |velocity|."""
    if "Xhat" not in res or res["diverged"]:
        return None, None
    n = res["U"].shape[0]
    k0 = min(int(round(skip_s / dt)), n - 1)
    err = res["Xhat"][k0:n, 1] - res["X"][k0:n, 1]
    rms = float(np.sqrt(np.mean(err**2)))
    return rms, rms / max(float(np.max(np.abs(res["X"][:n, 1]))), 1e-12)


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run every controller on the same trials; write data, figures; return the summary."""
    import time

    names = ["state_feedback", "output_feedback", "state_feedback_tracking", "output_feedback_tracking",
             "state_feedback_as_printed", "output_feedback_as_printed", "lqr", "zero_control"]
    rows, kept, walls, mets = {}, {}, {}, {}
    for name in names:
        t0 = time.perf_counter()
        met, kp = _run_controller(name, cfg, trials=cfg.trials, seed=seed, torque_bound=cfg.torque_bound,
                                  progress=progress)
        walls[name] = time.perf_counter() - t0
        rows[name] = _row(name, met)
        kept[name] = kp[0]
        mets[name] = met

    def same_trials(name: str, c: Config, torque_bound: float, trials: int) -> list[dict] | None:
        """The main rows' first ``trials`` trials when a sweep or ablation row would rerun exactly them.

        Trial i's generators depend on (seed, i) only (``map_trials``), so the first ``trials`` trials of a
        main row *are* that row's trials at the same seed, configuration and bound: not run twice.
        """
        if name in mets and c == cfg and torque_bound == cfg.torque_bound and trials <= cfg.trials:
            return mets[name][:trials]
        return None
    # The known-model optimum of exactly the cost charged (wrapped angle, noise-free), from several starts.
    p = PendulumParams(m=cfg.m, l=cfg.l)
    n = int(round(cfg.duration_s / cfg.dt))
    Q, R, gamma = cfg.state_feedback.Q, cfg.state_feedback.R, cfg.state_feedback.gamma
    progress.log(f"[{NAME}] iLQR optimum over {n} steps ...")
    # (the closed loops' controls as extra starts only found worse local optima, 121-137, at a high iLQR cost)
    opt = optimum(cfg)
    r_opt = Q * _wrap(opt.X[:-1, 0]) ** 2 + R * opt.U[:, 0] ** 2
    rows["optimum"] = {"trials": 1, "successes": None, "diverged": 0, "cost": discounted_cost(r_opt, gamma),
                       "cost_worst": None, "cost_total": opt.cost, "cost_total_std": None,
                       "settle_time_s_mean": None, "iterations": opt.iterations, "converged": opt.converged,
                       "starts": opt.starts, "best_start": opt.best_start, "start_costs": list(opt.start_costs)}
    for name, row in rows.items():
        # an unconverged optimum feeds no ratio (and so no verdict)
        row["cost_ratio_to_optimum"] = ((row["cost_total"] / opt.cost) if row["cost_total"] is not None
                                        and opt.converged else None)
    # Compute time of the model-learning critic: one trial alone (no other thread), per sample.
    dist0 = UniformNoise(bound=cfg.noise_bound).sample(np.random.default_rng(seed), n, 1, cfg.dt)
    timing = {}
    for name in ("state_feedback", "output_feedback"):
        t0 = time.perf_counter()
        r0 = _run_model_learning_trial(cfg, dist0, n, cfg.torque_bound, output_feedback=name == "output_feedback")
        el = time.perf_counter() - t0
        n_first = min(20, n)
        t0 = time.perf_counter()
        _run_model_learning_trial(cfg, dist0[:n_first], n_first, cfg.torque_bound,
                                  output_feedback=name == "output_feedback")
        el_first = time.perf_counter() - t0
        timing[name] = {"step_time_ms_mean": 1e3 * el / max(r0["n_done"], 1),
                        "step_time_ms_first_s": 1e3 * el_first / n_first,
                        "sweeps_per_step_max": float(np.max(r0["sweeps"])) if r0["sweeps"].size else 0.0,
                        "sample_time_ms": 1e3 * cfg.dt}
    # Observer: how well the output-feedback designs estimate the unmeasured velocity (trial 0).
    observer = {}
    for name in ("output_feedback", "output_feedback_tracking"):
        rms, rel = _velocity_error(kept[name], cfg.dt)
        observer[name] = {"omega_error_rms_rad_s": rms, "omega_error_relative": rel}
    # Torque-bound sweep
    sweep: dict[float, dict[str, int]] = {}
    for b in cfg.torque_sweep:
        sweep[b] = {}
        for name in ("state_feedback", "output_feedback", "state_feedback_tracking", "state_feedback_as_printed",
                     "lqr"):
            c = cfg
            if name == "state_feedback_as_printed":
                c = validate(Config, {**cfg.model_dump(mode="json"),
                                      "state_feedback_as_printed": {**cfg.state_feedback_as_printed.model_dump(), "bounded": True}})
            met = same_trials(name, c, b, cfg.sweep_trials)
            if met is None:
                met, _ = _run_controller(name, c, trials=cfg.sweep_trials, seed=seed, torque_bound=b, keep=0)
            sweep[b][name] = int(sum(m["success"] for m in met))
    def ablate(controller: str, section: str, changes) -> dict[str, dict[str, Any]]:
        """Each change of the settings ``section`` in turn, for ``controller`` (the same seeds for every row)."""
        rows = {}
        for label, change in changes:
            c = validate(Config, {**cfg.model_dump(mode="json"),
                                  section: {**getattr(cfg, section).model_dump(), **change}})
            met = same_trials(controller, c, cfg.torque_bound, cfg.sweep_trials)
            if met is None:
                met, _ = _run_controller(controller, c, trials=cfg.sweep_trials, seed=seed,
                                         torque_bound=cfg.torque_bound, keep=0)
            row = _row(controller, met)
            rows[label] = {"change": change, "successes": row["successes"], "diverged": row["diverged"],
                           "cost_total": row["cost_total"]}
        return rows

    # Ablation of the working (model-learning) design: its critic removed, its model learning removed.
    ablation = ablate("state_feedback", "model_learning", ABLATION_MODEL_LEARNING)
    for row in ablation.values():
        row["cost_ratio_to_optimum"] = (row["cost_total"] / opt.cost if row["cost_total"] is not None
                                        and opt.converged else None)
    # Ablation of the previous working variant: one departure from the paper undone at a time.
    ablation_tracking = ablate("state_feedback_tracking", "state_feedback", ABLATION)
    # Gain conditions of Theorems 1 and 2 for paper 5's scheme (working tracking variant and as printed).
    gains: dict[str, Any] = {"state_feedback": {
        "applies": False,
        "reason": "the model-learning critic has no action NN tuned by Eq. (28) and no critic tuned by Eq. (24): "
                  "Theorems 1-2 of paper 5 (conditions (32)-(35), (53)-(54)) say nothing about it; its critic is "
                  "trained by Bellman sweeps through a model learned by recursive least squares"}}
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as wlist:
        warnings.simplefilter("always")
        for name, key in (("state_feedback_tracking", "state_feedback"),
                          ("state_feedback_as_printed", "state_feedback_as_printed")):
            s = getattr(cfg, key)
            X = kept[name]["X"][: max(2, kept[name]["X"].shape[0] - 1)]
            X = X[np.all(np.isfinite(X), axis=1) & (np.max(np.abs(X), axis=1) < 1e3)]
            gmin, gmax = input_gain_range(pendulum_dynamics, p.as_array(), X[::5] if X.shape[0] > 5 else X,
                                          dt=cfg.dt, substeps=cfg.substeps, mapping=s.mapping, lam=s.lam)
            common = dict(alpha_a=s.alpha_a, alpha_c=s.alpha_c, gamma=s.gamma, l1=s.l1, n_a=s.n_a, n_c=s.n_c,
                          g_min=gmin, g_max=gmax)
            gains[name] = {"applies": True, "g_min": gmin, "g_max": gmax, "theorem1": check_theorem1(where=name, **common)}
            o = cfg.observer_as_printed if name.endswith("as_printed") else cfg.observer
            gains[name]["theorem2"] = check_theorem2(alpha_o=o.alpha_o, n_o=o.n_o, where=name.replace("state", "output"),
                                                     **common)
        caught = [str(w.message) for w in wlist]
    # Data and figures
    for name, res in kept.items():
        _trajectory(res, seed).to_netcdf(out / f"trial0_{name}.nc")
    figs = _figures(out, kept, opt, cfg, sweep)
    claims = _claims(cfg, rows, ablation, ablation_tracking, gains, observer, opt)
    notes = [
        "Success: the wrapped angle stays below "
        f"{cfg.success_tol_rad} rad from some step on to the end of the {cfg.duration_s:g} s run, with at least "
        f"{cfg.hold_s:g} s of hold, and the run did not diverge.",
        f"Optimum: iLQR of the charged cost (wrapped angle) on the noise-free model from theta = pi, best of "
        f"{opt.starts} starts (start {opt.best_start}), {opt.iterations} iterations, converged = {opt.converged}, "
        f"cost {opt.cost:.6g}.",
        "Model-learning critic, per sample (one trial alone): "
        + "; ".join(f"{k} {v['step_time_ms_mean']:.3g} ms mean, {v['step_time_ms_first_s']:.3g} ms over the first "
                    f"second, of the {v['sample_time_ms']:.3g} ms sample" for k, v in timing.items()),
        "Gain conditions: " + gains["state_feedback"]["reason"] + "; for paper 5's scheme: "
        + ("; ".join(caught) if caught else "none violated"),
    ]
    tables = [
        {"title": "Per controller (same trials, same noise)",
         "columns": ["controller", "successes", "diverged", "cost (2), mean", "cost (2), worst", "cost_total, mean",
                     "ratio to optimum", "settle time [s]"],
         "rows": [[k, f"{v['successes']}/{v['trials']}" if v["successes"] is not None else "-", v["diverged"],
                   v["cost"], v["cost_worst"], v["cost_total"], v["cost_ratio_to_optimum"], v["settle_time_s_mean"]]
                  for k, v in rows.items()]},
        {"title": f"Successes of {cfg.sweep_trials} against the torque bound (0 = none)",
         "columns": ["|F| bound [N m]"] + list(next(iter(sweep.values())).keys()),
         "rows": [[("none" if b <= 0 else b)] + list(v.values()) for b, v in sweep.items()]},
        {"title": f"Ablation of the working model-learning critic ({cfg.sweep_trials} trials each, "
                  f"|F| <= {cfg.torque_bound:g} N m)",
         "columns": ["variant", "change", "successes", "diverged", "cost_total, mean", "ratio to optimum"],
         "rows": [[k, v["change"], f"{v['successes']}/{cfg.sweep_trials}", v["diverged"], v["cost_total"],
                   v["cost_ratio_to_optimum"]] for k, v in ablation.items()]},
        {"title": f"Ablation of the previous working variant ({cfg.sweep_trials} trials each, "
                  f"|F| <= {cfg.torque_bound:g} N m): one departure undone at a time",
         "columns": ["variant", "change", "successes", "diverged", "cost_total, mean"],
         "rows": [[k, v["change"], f"{v['successes']}/{cfg.sweep_trials}", v["diverged"], v["cost_total"]]
                  for k, v in ablation_tracking.items()]},
        {"title": "Gain conditions (Theorems 1, 2, paper 5) of paper 5's scheme, worst case |phi|^2 = n hidden units",
         "columns": ["configuration", "g_min", "g_max"]
         + [c["equation"] for c in gains["state_feedback_tracking"]["theorem1"]] + ["Eq. (53)", "Eq. (54)"],
         "rows": [[k, v["g_min"], v["g_max"]] + [c["holds"] for c in v["theorem1"]]
                  + [c["holds"] for c in v["theorem2"] if c["equation"] in ("Eq. (53)", "Eq. (54)")]
                  for k, v in gains.items() if v["applies"]]},
    ]
    return {"controllers": rows, "torque_bound_N_m": cfg.torque_bound, "ablation": ablation,
            "ablation_tracking": ablation_tracking, "torque_sweep": {str(k): v for k, v in sweep.items()},
            "gain_conditions": gains, "gain_warnings": caught, "timing": timing, "wall_s": walls,
            "observer": observer, "claims": claims, "tables": tables, "figures": figs, "notes": notes,
            "success_definition": notes[0]}


def _claims(cfg: Config, rows: dict, ablation: dict, ablation_tracking: dict, gains: dict, observer: dict,
            opt) -> list[dict]:
    """The claims of paper 5 on the pendulum, each verdict and explanation computed from this run's numbers."""
    T = cfg.trials
    near = NEAR_OPTIMAL_RATIO
    sf, of = rows["state_feedback"], rows["output_feedback"]
    sft, oft = rows["state_feedback_tracking"], rows["output_feedback_tracking"]
    sfp, ofp = rows["state_feedback_as_printed"], rows["output_feedback_as_printed"]
    zc, op = rows["zero_control"], rows["optimum"]
    tr = cfg.state_feedback
    t1 = gains["state_feedback_as_printed"]["theorem1"]
    t2 = gains["state_feedback_as_printed"]["theorem2"]
    t1w = gains["state_feedback_tracking"]["theorem1"]

    def ratio(row):
        r = row["cost_ratio_to_optimum"]
        return "n/a (optimum not converged)" if r is None else f"{r:.3g}"

    claims = [
        claim(f"State feedback succeeds in 100 of 100 trials: the scheme as printed ({T} trials, no bound)",
              "100/100", f"{sfp['successes']}/{T} ({sfp['diverged']} diverged)", sfp["successes"] == T,
              f"{_failures_text(sfp)}. Printed critic update (24) (a recursion of gain 1/gamma = "
              f"{1 / cfg.state_feedback_as_printed.gamma:.3g}), J-bar weight 1 in (28) and the literal mapping "
              "x2 = theta + T omega; Theorem 1 conditions: " + _conditions_text(t1) + "."),
        claim(f"State feedback succeeds in 100 of 100 trials: our working design ({T} trials, "
              f"|F| <= {cfg.torque_bound:g} N m)", "100/100", f"{sf['successes']}/{T}", sf["successes"] == T,
              f"{_failures_text(sf)}. Ours: model learned online by recursive least squares, critic trained by "
              "Bellman sweeps through it, action = argmin R u^2 + V(next state) (nanoctl.control.model_learning_critic)."),
        claim(f"State feedback succeeds in 100 of 100 trials: the previous working variant of paper 5's scheme "
              f"({T} trials)", "100/100", f"{sft['successes']}/{T}", sft["successes"] == T,
              f"{_failures_text(sft)}. Filtered error e = theta + {tr.lam:g} omega, critic rule {tr.critic_rule}, "
              f"J-bar weight {tr.jbar_weight:g}, anti-windup {tr.anti_windup}, alpha_a = {tr.alpha_a:g}."),
        claim(f"Output feedback succeeds in 100 of 100 trials: the scheme as printed ({T} trials)", "100/100",
              f"{ofp['successes']}/{T} ({ofp['diverged']} diverged)", ofp["successes"] == T,
              f"{_failures_text(ofp)}. The printed observer (36)/(52) has no output injection; Theorem 2 "
              "conditions: " + _conditions_text(t2) + "."),
        claim(f"Output feedback succeeds in 100 of 100 trials: our working design ({T} trials)", "100/100",
              f"{of['successes']}/{T}", of["successes"] == T,
              f"{_failures_text(of)}. The same design on the measured angle only: the learned model predicts the "
              f"velocity, the angle corrects it (gain L = {cfg.model_learning.observer_gain:g})."),
        claim(f"Output feedback succeeds in 100 of 100 trials: the previous working variant ({T} trials)", "100/100",
              f"{oft['successes']}/{T}", oft["successes"] == T,
              f"{_failures_text(oft)}. Residual NN observer (alpha_o = {cfg.observer.alpha_o:g}) feeding the "
              "previous working controller."),
        claim("Theorem 1 conditions (32)-(35) hold for the Table 1 parameters", "implied",
              {c["equation"]: c["holds"] for c in t1}, all(c["holds"] for c in t1), _conditions_text(t1) + "."),
        claim("Theorem 2 conditions (53)-(54) hold for the Table 1 parameters", "implied",
              {c["equation"]: c["holds"] for c in t2}, all(c["holds"] for c in t2), _conditions_text(t2) + "."),
        claim("Theorem 1 conditions hold for the previous working variant", "(conditions of the theorem)",
              {c["equation"]: c["holds"] for c in t1w}, all(c["holds"] for c in t1w),
              _conditions_text(t1w) + ". The working design (model-learning critic) is outside the theorems: "
              + gains["state_feedback"]["reason"] + "."),
    ]
    # Near-optimality: both feedback designs, on the undiscounted cost charged.
    rs, ro = sf["cost_ratio_to_optimum"], of["cost_ratio_to_optimum"]
    verdict = None
    if rs is not None and ro is not None:
        verdict = bool(rs <= near and ro <= near and sf["successes"] == T and of["successes"] == T)
    worse = [k for k, r in (("state feedback", rs), ("output feedback", ro)) if r is not None and r > near]
    claims.append(claim(
        "The controller is near optimal: its cost approaches the optimum (state and output feedback)", "near optimal",
        f"cost_total ratio to the optimum: state feedback {ratio(sf)} ({sf['successes']}/{T}), output feedback "
        f"{ratio(of)} ({of['successes']}/{T}); previous variant {ratio(sft)} / {ratio(oft)}; LQR {ratio(rows['lqr'])}",
        verdict,
        ("The optimum did not converge: no verdict. " if not op["converged"] else "")
        + f"'Near' = within {near:g} of the known-model optimum of the same undiscounted cost (our threshold, not "
        f"the paper's; the optimum knows the model, the start and the noise-free future). "
        + (f"Over the threshold: {', '.join(worse)}." if worse else "Both designs are within it.")))
    claims.append(claim(
        "The scheme as printed or its previous working variant is near optimal", "near optimal",
        f"previous variant: state feedback {ratio(sft)}, output feedback {ratio(oft)}",
        None if sft["cost_ratio_to_optimum"] is None or oft["cost_ratio_to_optimum"] is None
        else bool(sft["cost_ratio_to_optimum"] <= near and oft["cost_ratio_to_optimum"] <= near),
        f"Same threshold {near:g}; the as-printed scheme has no finite cost (it diverges: "
        f"{sfp['diverged']}/{T} and {ofp['diverged']}/{T})."))
    # The discounted cost (2) as a measure of quality: does it rank doing nothing below the optimum?
    if op["cost"] and zc["cost"] is not None:
        gap = zc["cost"] / op["cost"] - 1.0
        ranks_wrong = zc["cost"] < op["cost"]
        claims.append(claim(
            f"The discounted cost (2) with gamma = {cfg.state_feedback.gamma:g} measures control quality",
            "used as the criterion",
            f"zero control scores {zc['cost']:.4g}, the optimum's trajectory {op['cost']:.4g} "
            f"({100 * abs(gap):.3g} % {'below' if gap < 0 else 'above'}); undiscounted: zero control "
            f"{ratio(zc)} x the optimum",
            not ranks_wrong,
            (f"At gamma = {cfg.state_feedback.gamma:g} and T = {cfg.dt:g} s only the first steps count: doing "
             f"nothing scores {100 * abs(gap):.3g} % below the optimum's trajectory, which spends torque at the "
             "start to swing up, so (2) ranks doing nothing first. " if ranks_wrong else
             "The discounted cost ranks doing nothing above the optimum here. ")
            + "Quality is judged on the undiscounted cost over the run (cost_total)."))
    # The critic matters (working design) and the J-bar path of the previous variant.
    w, off = ablation.get("working"), ablation.get("critic_off")
    if w and off and w["cost_total"] is not None:
        inc = (off["cost_total"] / w["cost_total"] - 1.0) if off["cost_total"] is not None else None
        claims.append(claim(
            "The critic NN improves the control (the action is shaped by the critic's cost-to-go, Sec. III.D)",
            "critic shapes the action",
            f"working: {w['successes']}/{cfg.sweep_trials}, cost_total {w['cost_total']:.4g}; critic_off: "
            f"{off['successes']}/{cfg.sweep_trials}, cost_total "
            + (f"{off['cost_total']:.4g} ({100 * inc:+.3g} %)" if inc is not None else "inf (diverged)"),
            bool(inc is None or inc >= 0.05),
            "critic_off: the action minimises R u^2 + Q theta(k+1)^2 of the learned model's next state instead of "
            "R u^2 + V(next state), everything else equal; 'improves' = at least 5 % cheaper (our threshold)."))
    ab0, ab1 = ablation_tracking.get("working"), ablation_tracking.get("no J-bar (critic unused)")
    if ab0 and ab1 and ab0["cost_total"] is not None and ab1["cost_total"] is not None:
        d = ab0["cost_total"] / ab1["cost_total"] - 1.0
        claims.append(claim(
            "In paper 5's scheme the critic improves the control (previous working variant, through J-bar)",
            "critic shapes the action",
            f"J-bar weight {tr.jbar_weight:g}: cost_total {ab0['cost_total']:.4g}; J-bar weight 0: "
            f"{ab1['cost_total']:.4g} ({100 * d:+.3g} %)",
            bool(d <= -0.05),
            "The critic reaches the action of (28) only through J-bar; 'improves' = at least 5 % cheaper with it "
            f"(our threshold); here the difference is {100 * abs(d):.2g} %."))
    # The observer estimates the unmeasured states (Sec. IV, paper 5).
    ob, obt = observer["output_feedback"], observer["output_feedback_tracking"]
    if ob["omega_error_relative"] is not None:
        claims.append(claim(
            "The NN observer estimates the unmeasured states (Sec. IV, paper 5)", "estimates converge",
            f"velocity estimate error after the first second (trial 0): working design "
            f"{ob['omega_error_rms_rad_s']:.3g} rad/s RMS ({100 * ob['omega_error_relative']:.3g} % of the peak "
            "velocity)" + (f"; previous variant {obt['omega_error_rms_rad_s']:.3g} rad/s "
                           f"({100 * obt['omega_error_relative']:.3g} %)" if obt["omega_error_relative"] is not None
                           else ""),
            bool(ob["omega_error_relative"] < OBSERVER_TOL),
            f"'Estimates' = RMS error after 1 s below {100 * OBSERVER_TOL:g} % of the peak velocity (our threshold)."))
    return claims


class SimConfig(Config):
    """``nanoctl simulate`` with ``experiment = "pendulum"``: one closed loop (the experiment's keys + ``controller``)."""

    controller: Literal["state_feedback", "output_feedback", "state_feedback_as_printed", "output_feedback_as_printed",
                        "lqr", "zero_control"] = "state_feedback"  # controller of the one closed loop (not the optimum)


def simulate_one(data: dict, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run one configured closed loop; write ``trajectory.nc`` and ``trajectory.png``."""
    from nanoctl.errors import ConfigError

    sc = validate(SimConfig, data)
    if sc.controller not in CONTROLLERS or sc.controller == "optimum":
        raise ConfigError(f"configuration key 'controller' = {sc.controller!r}: must be one of "
                          f"{', '.join(k for k in CONTROLLERS if k != 'optimum')}.")
    met, kept = _run_controller(sc.controller, sc, trials=1, seed=seed, torque_bound=sc.torque_bound)
    traj = _trajectory(kept[0], seed)
    traj.to_netcdf(out / "trajectory.nc")
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(2, 1)
    ax[0, 0].plot(traj.t, _wrap(traj["theta"]))
    ax[0, 0].set_ylabel("theta [rad]")
    ax[1, 0].plot(traj.t, traj["F"])
    ax[1, 0].set_ylabel("F [N m]")
    ax[1, 0].set_xlabel("t [s]")
    save_figure(fig, out / "trajectory.png")
    return {"status": traj.status, "message": traj.message, "controller": sc.controller, **met[0]}
