"""Experiment ``two_link``: the two-link planar arm back to q = 0, Sec. V.B, paper 5.

Eq. (56), Table 2 (m1 = 0.8, m2 = 2.3, a1 = a2 = 1, Q = 1, R = 2,
gamma = 0.5, d_m = 0.1, ...), 1 ms step, from q1 = q2 = 10 deg.

Choices where the paper is silent (all configurable):

- disturbance: "a bounded random disturbance (give more details)": a torque
  uniform on [-d_m, d_m] = [-0.1, 0.1] N m on each joint, drawn every step;
- torque bound |tau_i| <= 100 N m (about twice the 52.9 N m that holds the
  stretched arm against gravity);
- run length 3 s; settling time: first time after which max_i |q_i| < 0.2 deg
  (2 % of the initial 10 deg) to the end;
- costs: ``cost`` is the discounted cost (2)-(3), paper 5, with
  r(k) = Q |q|^2 + R |tau|^2 and gamma = 0.5, as the paper; because holding q = 0
  needs the constant torque G(0), an undiscounted sum of R |tau|^2 never
  converges, so ``cost_beyond_gravity`` is the undiscounted sum over the run
  of Q |q|^2 + R |tau - G(q)|^2 (the torque beyond gravity compensation), the
  same for every controller and for the iLQR optimum (noise-free, same bound).

Controllers: ``state_feedback`` / ``output_feedback`` are **our** design, the
online model-learning critic of :mod:`nanoctl.control.arm_model_learning`
(the arm counterpart of the pendulum's working design, under the same rules:
one trial, no model, no offline phase; known are the control-affine form, T,
the torque bound, Q, R and an input-gain guess a factor 2 low). Paper 5's
scheme runs beside it as printed (``*_as_printed``) and as the previous
working variant (``*_tracking``: filtered error, kv = 300 feedback, residual
gradient critic). The yardstick ``optimum`` is the known-model iLQR optimum
of ``cost_beyond_gravity`` that enters and holds the band by the later of the
two working designs' mean settling times (penalty continuation: the error
weight after that time raised by half decades, each solve warm-started from
the last, until the band holds).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from nanoctl.config import StrictModel, validate
from nanoctl.control import arm_model_learning as aml
from nanoctl.control.gain_check import check_theorem1, check_theorem2, input_gain_range
from nanoctl.control.linear import lqr_gain, pd_gain
from nanoctl.control.optimum import ilqr
from nanoctl.experiments._paper5 import (CriticSettings, ObserverSettings, map_trials, run_critic_trial,
                                         run_linear_trial, settle_index, summarize_costs)
from nanoctl.experiments.registry import claim, describe
from nanoctl.plants.two_link import (TwoLinkParams, two_link_dynamics, two_link_gravity, two_link_gravity_of_state,
                                     two_link_mass)
from nanoctl.sim.cost import discounted_cost
from nanoctl.sim.noise import UniformNoise
from nanoctl.sim.trajectory import Trajectory

NAME = "two_link"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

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


def _metrics(res: dict, cfg: Config, p: np.ndarray, gamma: float, Q: float, R: float) -> dict[str, Any]:
    """Settling, final error, costs; ``tail[j]`` = sum over k >= j of Q |q_k|^2 (for the band-penalised cost)."""
    if res["diverged"]:
        return {"settling_time_s": None, "final_error_deg": None, "cost": np.inf, "cost_beyond_gravity": np.inf,
                "tail": None}
    X, U = res["X"], res["U"]
    q = X[:, :2]
    G = np.array([two_link_gravity(x[:2], p) for x in X])
    r = Q * np.sum(q[:-1] ** 2, axis=1) + R * np.sum(U**2, axis=1)
    rb = Q * np.sum(q[:-1] ** 2, axis=1) + R * np.sum((U - G[:-1]) ** 2, axis=1)
    k = settle_index(np.rad2deg(q), cfg.settle_band_deg)
    tail = np.cumsum((Q * np.sum(q**2, axis=1))[::-1])[::-1]
    return {"settling_time_s": None if k is None else k * cfg.dt, "final_error_deg": float(np.rad2deg(np.max(np.abs(q[-1])))),
            "cost": discounted_cost(r, gamma), "cost_beyond_gravity": float(np.sum(rb) + Q * np.sum(q[-1] ** 2)),
            "tail": tail}


def model_learning_config(cfg: Config) -> aml.ArmModelLearningConfig:
    """The configuration of our model-learning critic from the experiment's settings."""
    ml, s = cfg.model_learning, cfg.state_feedback
    p = TwoLinkParams().as_array()
    q0 = np.full(2, np.deg2rad(cfg.q0_deg))
    g = ml.input_gain_factor * np.linalg.inv(two_link_mass(q0, p))  # the guess: a factor off the true M(q0)^-1
    return aml.ArmModelLearningConfig(dt=cfg.dt, u_max=cfg.torque_bound, Q=s.Q, R=s.R, settle_time=ml.settle_time_s,
                                      hold_weight=ml.hold_weight, input_gain_guess=tuple(float(v) for v in g.ravel()),
                                      rls_p0=ml.rls_p0, forgetting=ml.forgetting, model_tol=ml.model_tol,
                                      observer_gain=ml.observer_gain, critic_on=ml.critic_on)


def lqr_gain_of(cfg: Config) -> np.ndarray:
    """The LQR gain of the ``lqr`` baseline (used with the gravity feed-forward G(q))."""
    p = TwoLinkParams().as_array()
    s = cfg.state_feedback
    M0 = two_link_mass(np.zeros(2), p)
    h = 1e-6
    dG = np.column_stack([(two_link_gravity(np.eye(2)[i] * h, p) - two_link_gravity(-np.eye(2)[i] * h, p)) / (2 * h)
                          for i in range(2)])
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ dG, np.zeros((2, 2))]])
    B = np.vstack([np.zeros((2, 2)), Minv])
    # The gravity feed-forward G(q) removes the dG term; LQR on the remaining double integrator.
    A[2:, :2] = 0.0
    return lqr_gain(A, B, cfg.dt, np.diag([s.Q, s.Q, 0.0, 0.0]), s.R * np.eye(2))


def _run(name: str, cfg: Config, *, seed: int, progress=None) -> tuple[list[dict], dict]:
    par = TwoLinkParams()
    p = par.as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    u_max = np.full(2, cfg.torque_bound)
    s = cfg.state_feedback
    if name == "lqr":
        K = lqr_gain_of(cfg)
    mlc = model_learning_config(cfg)
    bar = progress.bar(cfg.trials, f"{NAME}:{name}") if progress else None

    def one(i, drng, wrng):
        dist = UniformNoise(bound=cfg.disturbance_bound).sample(drng, n, 2, cfg.dt)
        common = dict(dyn=two_link_dynamics, p=p, x0=x0, dt=cfg.dt, substeps=cfg.substeps, n_steps=n, dist=dist,
                      dist_mode=1, u_max=u_max)
        if name == "pd_gravity":
            res = run_linear_trial(K=pd_gain(cfg.pd_kp, cfg.pd_kd, 2), wrap=False,
                                   uref_fn=two_link_gravity_of_state, **common)
        elif name == "lqr":
            res = run_linear_trial(K=K, wrap=False, uref_fn=two_link_gravity_of_state, **common)
        elif name in ("state_feedback", "output_feedback"):
            res = aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=n, dist=dist, substeps=cfg.substeps,
                                output_feedback=name == "output_feedback")
        else:
            printed = name.endswith("as_printed")  # else the previous working variant, "*_tracking"
            crit = cfg.state_feedback_as_printed if printed else cfg.state_feedback
            obs = (cfg.observer_as_printed if printed else cfg.observer) if name.startswith("output") else None
            res = run_critic_trial(wrap=False, critic=crit, observer=obs, weight_rng=wrng, **common)
        return _metrics(res, cfg, p, s.gamma, s.Q, s.R), (res if i == 0 else None)

    res_all = map_trials(one, seed, cfg.trials, workers=cfg.workers, bar=bar)
    if bar is not None:
        bar.close()
    out = [m for m, _ in res_all]
    kept = res_all[0][1]
    return out, kept


def _row(met: list[dict]) -> dict[str, Any]:
    st = [m["settling_time_s"] for m in met if m["settling_time_s"] is not None]
    fe = [m["final_error_deg"] for m in met if m["final_error_deg"] is not None]
    c = summarize_costs([m["cost"] for m in met])
    cb = summarize_costs([m["cost_beyond_gravity"] for m in met])
    return {"trials": len(met), "settled": len(st), "settling_time_s": float(np.mean(st)) if st else None,
            "settling_time_s_worst": float(np.max(st)) if len(st) == len(met) else None,
            "final_error_deg": float(np.mean(fe)) if fe else None, "final_error_deg_worst": float(np.max(fe)) if fe else None,
            "cost": c["mean"], "cost_beyond_gravity": cb["mean"], "diverged": c["n_diverged"]}


NEAR_OPTIMAL_RATIO = 1.5  # the claims' threshold (ours) on the ratio to the band optimum
#: Why Theorems 1-2 of paper 5 say nothing about our design (summary["gain_conditions"]["state_feedback"]).
THEOREMS_DO_NOT_APPLY = ("the model-learning critic has no action NN tuned by Eq. (28) and no critic tuned by "
                         "Eq. (24): Theorems 1-2 of paper 5 (conditions (32)-(35), (53)-(54)) say nothing about it; "
                         "its critic is the Riccati recursion through a model learned by recursive least squares")
OBSERVER_TOL = 0.05  # 'the observer estimates the state' (ours): RMS velocity error below this fraction of the peak


def _conds_text(conds: list[dict]) -> str:
    bad = [f"{c['equation']}: {c['condition']} = {c['value']:.3g} not in ({c['lower']:.3g}, {c['upper']:.3g})"
           for c in conds if not c["holds"]]
    return "; ".join(bad) if bad else "all hold"


def _claims(cfg: Config, rows: dict, gains: dict, ablation: dict | None = None,
            observer: dict | None = None) -> list[dict]:
    """Claims of paper 5 on the arm, each verdict and explanation computed from this run's numbers."""
    sf, of = rows["state_feedback"], rows["output_feedback"]
    sft, oft = rows["state_feedback_tracking"], rows["output_feedback_tracking"]
    sfp, ofp = rows["state_feedback_as_printed"], rows["output_feedback_as_printed"]
    band = cfg.settle_band_deg
    w = cfg.state_feedback
    ml = cfg.model_learning

    def fe(row):
        return "n/a" if row["final_error_deg"] is None else f"{row['final_error_deg']:.3g} deg"

    def st(row):
        return "" if row.get("settling_time_s") is None else f", mean settling time {row['settling_time_s']:.3g} s"

    def how(row):
        if row["settled"] == row["trials"]:
            return f"all {row['trials']} settled"
        return (f"{row['trials'] - row['settled']} of {row['trials']} not within {band} deg at the end "
                f"({row['diverged']} diverged); mean final error {fe(row)}")

    def ratio(row):
        r = row.get("cost_ratio_to_optimum")
        return "n/a" if r is None else f"{r:.3g}"

    o = rows.get("optimum")
    t1 = gains["state_feedback_as_printed"]["theorem1"]
    claims = [
        claim("State feedback brings the arm back to zero (Fig. 6): the scheme as printed (Table 2)", "accomplished",
              f"{sfp['settled']}/{sfp['trials']} within {band} deg; final error {fe(sfp)}",
              sfp["settled"] == sfp["trials"],
              f"{how(sfp)}. Table 2's alpha_a = {cfg.state_feedback_as_printed.alpha_a:g}."),
        claim("State feedback brings the arm back to zero (Fig. 6): our working design", "accomplished",
              f"{sf['settled']}/{sf['trials']} within {band} deg in {cfg.duration_s:g} s{st(sf)}; final error {fe(sf)}",
              sf["settled"] == sf["trials"],
              f"{how(sf)}. Online model-learning critic (ours): RLS model with learned gravity, Riccati critic "
              f"with the goal of holding the band from {ml.settle_time_s:g} s (hold weight {ml.hold_weight:g}), input "
              f"gain guessed a factor {ml.input_gain_factor:g} of the true one."),
        claim("State feedback brings the arm back to zero (Fig. 6): the previous working variant", "accomplished",
              f"{sft['settled']}/{sft['trials']} within {band} deg{st(sft)}; final error {fe(sft)}",
              sft["settled"] == sft["trials"],
              f"{how(sft)}. Fixed -kv e_n term (kv = {w.kv:g}), filtered error with lambda = {w.lam:g} s, "
              f"alpha_a = {w.alpha_a:g}, critic rule {w.critic_rule}, J-bar weight {w.jbar_weight:g}."),
        claim("Output feedback brings the arm back to zero (Fig. 7): the scheme as printed", "accomplished",
              f"{ofp['settled']}/{ofp['trials']}; final error {fe(ofp)}", ofp["settled"] == ofp["trials"],
              f"{how(ofp)}."),
        claim("Output feedback brings the arm back to zero (Fig. 7): our working design", "accomplished",
              f"{of['settled']}/{of['trials']}{st(of)}; final error {fe(of)}", of["settled"] == of["trials"],
              f"{how(of)}. Angles measured only; the learned model predicts, the angles correct the velocity "
              f"(L = {ml.observer_gain:g}); the model learns from second differences of the measured angles."),
        claim("Output feedback brings the arm back to zero (Fig. 7): the previous working variant", "accomplished",
              f"{oft['settled']}/{oft['trials']}{st(oft)}; final error {fe(oft)}", oft["settled"] == oft["trials"],
              f"{how(oft)}. Residual NN observer, b0 = {cfg.observer.b0:g}."),
    ]
    rs, ro = sf.get("cost_ratio_to_optimum"), of.get("cost_ratio_to_optimum")
    over = [nm for nm, r in (("state feedback", rs), ("output feedback", ro)) if r is not None and r > NEAR_OPTIMAL_RATIO]
    claims.append(claim(
        "Both designs reach the target with low cost (near optimal): our working designs", "lowest cost",
        f"cost beyond gravity, ratio to the optimum that holds the {band} deg band from "
        + (f"{o['band']['settle_by_s']:.3g} s" if o else "-")
        + f": state feedback {ratio(sf)}, output feedback {ratio(of)}; previous variant {ratio(sft)} / {ratio(oft)}; "
        f"PD+gravity {ratio(rows['pd_gravity'])}, LQR {ratio(rows['lqr'])}",
        None if rs is None or ro is None else not over,
        ("No verdict: the band optimum did not converge or did not hold the band, or a design did not settle. "
         if rs is None or ro is None else "")
        + (f"Over the threshold: {', '.join(over)}. " if over else "")
        + f"Near = within {NEAR_OPTIMAL_RATIO:g} of the known-model optimum of the same undiscounted cost that "
        "enters and holds the band by the later of the two working designs' settling times (our threshold). The "
        f"free optimum (no band) ends {rows['optimum_free']['final_error_deg']:.3g} deg off zero."))
    rt = [r for r in (sft.get("cost_ratio_to_optimum"), oft.get("cost_ratio_to_optimum"))]
    claims.append(claim(
        "The scheme of paper 5 (previous working variant) is near optimal", "lowest cost",
        f"ratio to the band optimum: state feedback {ratio(sft)}, output feedback {ratio(oft)}",
        None if None in rt else bool(max(rt) <= NEAR_OPTIMAL_RATIO),
        "The previous variant holds the arm with the fixed feedback kv = "
        f"{w.kv:g} while its action NN learns gravity; ratio to the optimum at the same band time as ours."
        if None not in rt else "No verdict: no converged band optimum or a design did not settle."))
    w0, off = (ablation or {}).get("working"), (ablation or {}).get("critic_off")
    if w0 and off and w0.get("cost_band") is not None:
        inc = None if off.get("cost_band") is None else off["cost_band"] / w0["cost_band"] - 1.0
        side = {nm: f"{r['settled']}/{r['trials']} settled" for nm, r in (("working", w0), ("critic_off", off))}
        off_cost = "diverged or no cost" if inc is None else f"{off['cost_band']:.4g} ({100 * inc:+.3g} %)"
        claims.append(claim(
            "The critic improves the control (the action is shaped by the critic's cost-to-go, Sec. III.D): ours",
            "critic shapes the action",
            f"working: {side['working']}, band-penalised cost {w0['cost_band']:.4g}; "
            f"critic_off: {side['critic_off']}, {off_cost}", bool(inc is None or inc >= 0.05),
            "critic_off: the action minimises R |v|^2 + Q_(k+1) |q(k+1)|^2 of the learned model's next state instead "
            "of R |v|^2 + V_(k+1)(next state), everything else equal. Band-penalised cost = the objective the band "
            "optimum minimises (cost beyond gravity plus the error weight "
            f"{o['band']['weight']:.3g} on Q |q|^2 from {o['band']['settle_by_s']:.3g} s); "
            "'improves' = at least 5 % cheaper (our threshold)." if o else "critic_off: no band optimum."))
    ob = (observer or {}).get("output_feedback", {})
    if ob.get("velocity_error_relative") is not None:
        obt = (observer or {}).get("output_feedback_tracking", {})
        claims.append(claim(
            "The observer estimates the unmeasured states (Sec. IV, paper 5): ours", "estimates converge",
            f"joint-velocity estimate error after 0.1 s (trial 0): {ob['velocity_error_rms_rad_s']:.3g} rad/s RMS "
            f"({100 * ob['velocity_error_relative']:.3g} % of the peak velocity)"
            + (f"; previous variant's NN observer {obt['velocity_error_rms_rad_s']:.3g} rad/s "
               f"({100 * obt['velocity_error_relative']:.3g} %)" if obt.get("velocity_error_relative") is not None else ""),
            bool(ob["velocity_error_relative"] < OBSERVER_TOL),
            f"'Estimates' = RMS error after 0.1 s below {100 * OBSERVER_TOL:g} % of the peak velocity (our threshold)."))
    claims.append(claim(
        "Theorem 1 conditions hold for Table 2", "implied", {c["equation"]: c["holds"] for c in t1},
        all(c["holds"] for c in t1), _conds_text(t1) + "; g(x) = T^2 M^-1 is not diagonal (Assumption 1)."))
    return claims


def _g3(v: float | None) -> str | None:
    """A ratio to 3 significant digits for the tables (None stays None)."""
    return None if v is None else f"{v:.3g}"


def _velocity_error(res: dict, dt: float) -> dict[str, Any]:
    """RMS of the velocity estimate's error after the first 0.1 s (trial 0), absolute and over the peak |q'|."""
    if res["diverged"] or "Xhat" not in res:
        return {"velocity_error_rms_rad_s": None, "velocity_error_relative": None}
    k0 = min(int(round(0.1 / dt)), res["Xhat"].shape[0] - 1)
    e = res["Xhat"][k0:, 2:] - res["X"][k0:-1, 2:]
    rms = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    peak = float(np.max(np.abs(res["X"][:, 2:])))
    return {"velocity_error_rms_rad_s": rms, "velocity_error_relative": rms / peak if peak > 0 else None}


def _band_optimum(cfg: Config, t_s: float, guesses: list[np.ndarray]):
    """The optimum of the cost charged that enters and holds the band from ``t_s`` on (penalty continuation)."""
    p = TwoLinkParams().as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    s = cfg.state_feedback
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    common = dict(dt=cfg.dt, substeps=cfg.substeps, n_steps=n, Q=s.Q, R=s.R, u_max=np.full(2, cfg.torque_bound),
                  uref_fn=two_link_gravity_of_state, max_iter=cfg.optimum_max_iter)
    k_s = int(round(t_s / cfg.dt))
    info: dict[str, Any] = {"settle_by_s": t_s, "weights_tried": []}

    def solve(wgt: float, start):
        """The optimum with the error weight ``wgt`` from ``k_s`` on, recorded in ``info``; (it, max error)."""
        qw = np.ones(n + 1)
        qw[k_s:] = wgt
        cand = ilqr(two_link_dynamics, p, x0, initial_guesses=start, q_weights=qw, **common)
        held = float(np.rad2deg(np.max(np.abs(cand.X[k_s:, :2]))))
        info["weights_tried"].append({"weight": wgt, "max_error_after_deg": held, "converged": cand.converged,
                                      "iterations": cand.iterations})
        return cand, held

    opt, start = None, guesses or None
    for wgt in cfg.band_weights:
        cand, held = solve(wgt, start)
        opt, info["weight"] = cand, wgt
        start = [cand.U]  # continuation: the next, heavier weight starts from this solution
        if held < cfg.settle_band_deg:
            break
    info["band_held"] = bool(info["weights_tried"][-1]["max_error_after_deg"] < cfg.settle_band_deg)
    tried = info["weights_tried"]
    if info["band_held"] and len(tried) > 1:
        # bisection on log(weight) between the last weight that missed the band and the first that held it:
        # the cheapest optimum that holds the band (a heavier weight than needed costs more torque)
        lo, hi = np.log(tried[-2]["weight"]), np.log(tried[-1]["weight"])
        for _ in range(cfg.band_bisections):
            wgt = float(np.exp(0.5 * (lo + hi)))
            cand, held = solve(wgt, [opt.U])
            if held < cfg.settle_band_deg and cand.converged:
                opt, info["weight"], hi = cand, wgt, np.log(wgt)
            else:
                lo = np.log(wgt)
    return opt, info


def _step_times(cfg: Config, n: int, seed: int) -> dict[str, Any]:
    """Compute time of our design per sample: one trial alone, and the worst step (the first: critic from scratch)."""
    p = TwoLinkParams().as_array()
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    dist = UniformNoise(bound=cfg.disturbance_bound).sample(np.random.default_rng(seed), n, 2, cfg.dt)
    mlc = model_learning_config(cfg)
    out = {}
    for name in ("state_feedback", "output_feedback"):
        kw = dict(substeps=cfg.substeps, output_feedback=name == "output_feedback")
        aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=2, dist=dist[:2], **kw)  # compiled before timing
        t0 = time.perf_counter()
        r = aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=n, dist=dist, **kw)
        el = time.perf_counter() - t0
        el1 = np.inf
        for _ in range(5):  # the first sample computes the critic from scratch: the slowest; best of 5
            t0 = time.perf_counter()
            aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=1, dist=dist[:1], **kw)
            el1 = min(el1, time.perf_counter() - t0)
        out[name] = {"step_time_ms_mean": 1e3 * el / max(r["n_done"], 1), "step_time_ms_first": 1e3 * el1}
    return out


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the controllers and baselines on the same trials; write data and figures; return the summary."""
    from nanoctl.experiments.plotting import new_figure, save_figure

    names = ["state_feedback", "output_feedback", "state_feedback_tracking", "output_feedback_tracking",
             "state_feedback_as_printed", "output_feedback_as_printed", "pd_gravity", "lqr"]
    rows, kept, tails = {}, {}, {}
    for nm in names:
        met, kp = _run(nm, cfg, seed=seed, progress=progress)
        rows[nm], kept[nm], tails[nm] = _row(met), kp, [m["tail"] for m in met]
    # Ablation of our design: its critic removed (same trials as the working rows).
    c_off = validate(Config, {**cfg.model_dump(mode="json"),
                              "model_learning": {**cfg.model_learning.model_dump(), "critic_on": False}})
    met_off, kept_off = _run("state_feedback", c_off, seed=seed, progress=progress)
    ablation_rows = {"working": rows["state_feedback"], "critic_off": _row(met_off)}
    ablation_tails = {"working": tails["state_feedback"], "critic_off": [m["tail"] for m in met_off]}
    p = TwoLinkParams().as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    s = cfg.state_feedback
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    progress.log(f"[{NAME}] iLQR optima over {n} steps ...")
    guesses = [kept[k]["U"] for k in ("state_feedback", "output_feedback", "pd_gravity", "state_feedback_tracking")
               if kept[k]["U"].shape[0] == n]
    common = dict(dt=cfg.dt, substeps=cfg.substeps, n_steps=n, Q=s.Q, R=s.R, u_max=np.full(2, cfg.torque_bound),
                  uref_fn=two_link_gravity_of_state, max_iter=cfg.optimum_max_iter)
    # The optimum of the cost charged, constrained to enter and hold the settling band by the working designs'
    # settling time (the later of the two: the cheaper optimum, so the stricter ratio).
    ts = [rows[k]["settling_time_s"] for k in ("state_feedback", "output_feedback")]
    t_s = max(ts) if None not in ts else None
    band_info: dict[str, Any] = {"settle_by_s": t_s, "weights_tried": [], "band_held": False}
    opt = None
    if t_s is not None:
        opt, band_info = _band_optimum(cfg, t_s, guesses)
    if opt is not None:
        kept["optimum"] = {"t": np.arange(n + 1) * cfg.dt, "X": opt.X, "U": opt.U, "diverged": False}
        rows["optimum"] = {**_row([_metrics(kept["optimum"], cfg, p, s.gamma, s.Q, s.R)]),
                           "iterations": opt.iterations, "cost_band": float(opt.cost),
                           "converged": bool(opt.converged and band_info["band_held"]), "band": band_info}
    # The unconstrained optimum of the same cost (free to stay off zero), for comparison.
    optf = ilqr(two_link_dynamics, p, x0, initial_guesses=guesses or None, **common)
    kept["optimum_free"] = {"t": np.arange(n + 1) * cfg.dt, "X": optf.X, "U": optf.U, "diverged": False}
    rows["optimum_free"] = {**_row([_metrics(kept["optimum_free"], cfg, p, s.gamma, s.Q, s.R)]),
                            "iterations": optf.iterations, "converged": optf.converged}
    ref = rows.get("optimum")
    ok_ref = ref is not None and ref["converged"]

    def band_cost(row, tl):
        """Mean over trials of the objective the band optimum minimises (None without a band optimum)."""
        if ref is None or any(t is None for t in tl):
            return None
        k_s, wgt = int(round(band_info["settle_by_s"] / cfg.dt)), band_info["weight"]
        return float(row["cost_beyond_gravity"] + (wgt - 1.0) * np.mean([t[k_s] for t in tl]))

    for nm, row in rows.items():
        cb = row["cost_beyond_gravity"]
        # an unconverged optimum (or one that does not hold the band) feeds no ratio
        row["cost_ratio_to_optimum"] = cb / ref["cost_beyond_gravity"] if (cb is not None and ok_ref) else None
        row["cost_ratio_to_free_optimum"] = (cb / rows["optimum_free"]["cost_beyond_gravity"]
                                             if cb is not None and rows["optimum_free"]["converged"] else None)
        if nm in tails:
            row["cost_band"] = band_cost(row, tails[nm])
    ablation = {}
    for label, change in ABLATION_MODEL_LEARNING:
        r = ablation_rows[label]
        cb = r["cost_beyond_gravity"]
        ablation[label] = {"change": change, "trials": r["trials"], "settled": r["settled"],
                           "settling_time_s": r["settling_time_s"], "diverged": r["diverged"],
                           "final_error_deg": r["final_error_deg"], "cost_beyond_gravity": cb,
                           "cost_band": band_cost(r, ablation_tails[label]),
                           "cost_ratio_to_optimum": cb / ref["cost_beyond_gravity"] if (cb is not None and ok_ref) else None}
    # Gain conditions along trial 0 (paper 5's scheme only: Theorems 1-2 say nothing about our design)
    gains: dict[str, Any] = {"state_feedback": {"applies": False, "reason": THEOREMS_DO_NOT_APPLY}}
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as wl:
        warnings.simplefilter("always")
        for nm, key in (("state_feedback_tracking", "state_feedback"),
                        ("state_feedback_as_printed", "state_feedback_as_printed")):
            c = getattr(cfg, key)
            X = kept[nm]["X"]
            X = X[np.all(np.isfinite(X), axis=1)][::100]
            gmin, gmax = input_gain_range(two_link_dynamics, p, X, dt=cfg.dt, substeps=cfg.substeps, mapping=c.mapping, lam=c.lam)
            cc = dict(alpha_a=c.alpha_a, alpha_c=c.alpha_c, gamma=c.gamma, l1=c.l1, n_a=c.n_a, n_c=c.n_c,
                      g_min=gmin, g_max=gmax)
            o = cfg.observer_as_printed if nm.endswith("as_printed") else cfg.observer
            gains[nm] = {"applies": True, "g_min": gmin, "g_max": gmax, "theorem1": check_theorem1(where=nm, **cc),
                         "theorem2": check_theorem2(alpha_o=o.alpha_o, n_o=o.n_o, where=nm.replace("state", "output"), **cc)}
        caught = [str(w.message) for w in wl]
    timing = _step_times(cfg, n, seed)
    # What our design learned on trial 0: its gravity estimate and the model's one-step error.
    learned = {}
    for nm in ("state_feedback", "output_feedback"):
        r = kept[nm]
        G = np.array([two_link_gravity(x[:2], p) for x in r["Xhat"]])
        err = np.max(np.abs(r["G_hat"] - G), axis=1)
        k10 = min(10, err.shape[0] - 1)
        learned[nm] = {"gravity_error_N_m_at_10_ms": float(err[k10]),
                       "gravity_error_N_m_max_after_10_ms": float(np.max(err[k10:])),
                       "gravity_error_N_m_final": float(err[-1]),
                       "critic_recomputations": int(np.sum(r["replans"]))}
    observer = {nm: _velocity_error(kept[nm], cfg.dt) for nm in ("output_feedback", "output_feedback_tracking")}
    kept["state_feedback_critic_off"] = kept_off
    for nm, res in kept.items():
        k = res["U"].shape[0]
        Trajectory(t=res["t"][:k], signals={"q": res["X"][:k, :2], "dq": res["X"][:k, 2:], "tau": res["U"]},
                   units={"q": "rad", "dq": "rad/s", "tau": "N m"}, seed=seed).to_netcdf(out / f"trial0_{nm}.nc")
    figs = []
    for nm, fname, num in [("state_feedback", "fig6_state_feedback.png", 6), ("output_feedback", "fig7_output_feedback.png", 7)]:
        fig, ax = new_figure(2, 1)
        for key, style in [(nm, "-"), (f"{nm}_tracking", "-."), (f"{nm}_as_printed", "--"), ("optimum", ":")]:
            if key not in kept:
                continue
            r = kept[key]
            ax[0, 0].plot(r["t"], np.rad2deg(r["X"][:, 0]), style, label=f"q1 {key}")
            ax[0, 0].plot(r["t"], np.rad2deg(r["X"][:, 1]), style, label=f"q2 {key}")
            ax[1, 0].plot(r["t"][:-1], r["U"][:, 0], style, label=f"tau1 {key}")
            ax[1, 0].plot(r["t"][:-1], r["U"][:, 1], style, label=f"tau2 {key}")
        ax[0, 0].axhline(0.0, color="k", lw=0.8, ls="--", label="desired")
        ax[0, 0].set_ylabel("q [deg] (symlog)")
        ax[0, 0].set_yscale("symlog", linthresh=1.0)  # the as-printed arm falls to ~170 deg, ours stays within 10
        ax[1, 0].set_ylabel("tau [N m]")
        ax[1, 0].set_xlabel("t [s]")
        ax[0, 0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax[1, 0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        save_figure(fig, out / fname)
        figs.append({"file": fname, "caption": f"Paper 5 Fig. {num} analogue: joint angles and torques, trial 0 "
                     "(our working design solid, previous variant dash-dot, as printed dashed, optimum dotted)."})
    # Our design's learned gravity against the true G(q) (trial 0, first 50 ms).
    fig, ax = new_figure(1, 1)
    k50 = min(50, kept["state_feedback"]["U"].shape[0])
    for nm, style in (("state_feedback", "-"), ("output_feedback", "--")):
        r = kept[nm]
        G = np.array([two_link_gravity(x[:2], p) for x in r["Xhat"][:k50]])
        for j in range(2):
            ax[0, 0].plot(1e3 * r["t"][:k50], r["G_hat"][:k50, j], style, label=f"G_hat{j + 1} {nm}")
            ax[0, 0].plot(1e3 * r["t"][:k50], r["U"][:k50, j], style, lw=0.6, label=f"tau{j + 1} {nm}")
        if nm == "state_feedback":
            for j in range(2):
                ax[0, 0].plot(1e3 * r["t"][:k50], G[:, j], "k:", label=f"G{j + 1}(q) true")
    ax[0, 0].set_xlabel("t [ms]")
    ax[0, 0].set_ylabel("torque [N m]")
    ax[0, 0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "gravity_learned.png")
    figs.append({"file": "gravity_learned.png", "caption": "Our design's learned gravity G_hat(q) = -B^-1 (c + A_q q) "
                 "and applied torque against the true G(q), trial 0, first 50 ms."})
    claims = _claims(cfg, rows, gains, ablation, observer)
    tables = [{"title": "Per controller (same trials, same disturbance)",
               "columns": ["controller", "settled", "settling time [s]", "final error [deg]", "cost (2)",
                           "cost beyond gravity", "ratio to optimum", "ratio to free optimum"],
               "rows": [[k, f"{v['settled']}/{v['trials']}", v["settling_time_s"], v["final_error_deg"], v["cost"],
                         v["cost_beyond_gravity"], _g3(v["cost_ratio_to_optimum"]), _g3(v["cost_ratio_to_free_optimum"])]
                        for k, v in rows.items()]},
              {"title": f"Ablation of our design ({cfg.trials} trials each, the same trials)",
               "columns": ["variant", "settled", "settling time [s]", "cost beyond gravity", "band-penalised cost",
                           "ratio to optimum"],
               "rows": [[k, f"{v['settled']}/{v['trials']}", v["settling_time_s"], v["cost_beyond_gravity"],
                         v["cost_band"], _g3(v["cost_ratio_to_optimum"])] for k, v in ablation.items()]}]
    o = rows.get("optimum")
    notes = [(f"Optimum (band by {o['band']['settle_by_s']:.4g} s): iLQR, {o['iterations']} iterations at the last "
              f"weight, converged and band held = {o['converged']}; weights tried {o['band']['weights_tried']}.")
             if o else "No band optimum: a working design did not settle.",
             f"Free optimum: {rows['optimum_free']['iterations']} iterations, converged = "
             f"{rows['optimum_free']['converged']}, final error {rows['optimum_free']['final_error_deg']:.3g} deg.",
             "Our design's compute time per sample (one trial alone): "
             + "; ".join(f"{k} {v['step_time_ms_mean']:.3g} ms mean, first sample {v['step_time_ms_first']:.3g} ms, "
                         f"{learned[k]['critic_recomputations']} critic recomputations (trial 0)"
                         for k, v in timing.items())
             + f" (sample time {1e3 * cfg.dt:g} ms).",
             "Gain-condition warnings: " + ("; ".join(caught) if caught else "none")]
    return {"controllers": rows, "ablation": ablation, "learned_model": learned, "observer": observer,
            "gain_conditions": gains,
            "gain_warnings": caught, "timing": timing, "claims": claims, "tables": tables, "figures": figs,
            "notes": notes}
