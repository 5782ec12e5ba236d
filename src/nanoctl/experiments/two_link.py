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
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from nanoctl.config import StrictModel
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
    state_feedback: CriticSettings = CriticSettings(**WORKING)  # working adaptive critic (state feedback)
    state_feedback_as_printed: CriticSettings = CriticSettings(**PRINTED)  # the scheme of paper 5 exactly as printed
    observer: ObserverSettings = ObserverSettings(kind="residual", alpha_o=0.01, b0=0.0, n_o=5)  # working NN observer (output feedback)
    observer_as_printed: ObserverSettings = ObserverSettings(alpha_o=0.01, n_o=5, l2=0.5)  # Table 2, paper 5
    pd_kp: float = Field(300.0, ge=0)  # [N m/rad]
    pd_kd: float = Field(60.0, ge=0)  # [N m s/rad]
    optimum_max_iter: int = Field(200, ge=1, le=100000)  # [-], iteration cap of each iLQR optimum (the cost baseline)
    band_weights: list[float] = [1e4, 1e5, 1e6]  # [-], error-weight factors after the settling time, tried in turn
    workers: int = Field(2, ge=1, le=64)  # worker processes for independent trials (results do not depend on it)


QUICK = {"trials": 3, "duration_s": 1.5, "optimum_max_iter": 60}


def _metrics(res: dict, cfg: Config, p: np.ndarray, gamma: float, Q: float, R: float) -> dict[str, Any]:
    if res["diverged"]:
        return {"settling_time_s": None, "final_error_deg": None, "cost": np.inf, "cost_beyond_gravity": np.inf}
    X, U = res["X"], res["U"]
    q = X[:, :2]
    G = np.array([two_link_gravity(x[:2], p) for x in X])
    r = Q * np.sum(q[:-1] ** 2, axis=1) + R * np.sum(U**2, axis=1)
    rb = Q * np.sum(q[:-1] ** 2, axis=1) + R * np.sum((U - G[:-1]) ** 2, axis=1)
    k = settle_index(np.rad2deg(q), cfg.settle_band_deg)
    return {"settling_time_s": None if k is None else k * cfg.dt, "final_error_deg": float(np.rad2deg(np.max(np.abs(q[-1])))),
            "cost": discounted_cost(r, gamma), "cost_beyond_gravity": float(np.sum(rb) + Q * np.sum(q[-1] ** 2))}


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
        else:
            printed = name.endswith("as_printed")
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


def _conds_text(conds: list[dict]) -> str:
    bad = [f"{c['equation']}: {c['condition']} = {c['value']:.3g} not in ({c['lower']:.3g}, {c['upper']:.3g})"
           for c in conds if not c["holds"]]
    return "; ".join(bad) if bad else "all hold"


def _claims(cfg: Config, rows: dict, gains: dict) -> list[dict]:
    """Claims of paper 5 on the arm, each verdict and explanation computed from this run's numbers."""
    sf, of, sfp = rows["state_feedback"], rows["output_feedback"], rows["state_feedback_as_printed"]
    ofp = rows["output_feedback_as_printed"]
    band = cfg.settle_band_deg
    w = cfg.state_feedback

    def fe(row):
        return "n/a" if row["final_error_deg"] is None else f"{row['final_error_deg']:.3g} deg"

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
        claim("State feedback brings the arm back to zero (Fig. 6): our working variant", "accomplished",
              f"{sf['settled']}/{sf['trials']} within {band} deg in {cfg.duration_s:g} s; final error {fe(sf)}",
              sf["settled"] == sf["trials"],
              f"{how(sf)}. Fixed -kv e_n term (kv = {w.kv:g}), filtered error with lambda = {w.lam:g} s, "
              f"alpha_a = {w.alpha_a:g}, critic rule {w.critic_rule}, J-bar weight {w.jbar_weight:g}."),
        claim("Output feedback brings the arm back to zero (Fig. 7): the scheme as printed", "accomplished",
              f"{ofp['settled']}/{ofp['trials']}; final error {fe(ofp)}", ofp["settled"] == ofp["trials"],
              f"{how(ofp)}."),
        claim("Output feedback brings the arm back to zero (Fig. 7): our working variant", "accomplished",
              f"{of['settled']}/{of['trials']}; final error {fe(of)}", of["settled"] == of["trials"],
              f"{how(of)}. Residual NN observer, b0 = {cfg.observer.b0:g}."),
    ]
    rs, ro = sf.get("cost_ratio_to_optimum"), of.get("cost_ratio_to_optimum")
    claims.append(claim(
        "Both designs reach the target with low cost (near optimal)", "lowest cost",
        f"cost beyond gravity, ratio to the optimum that holds the {band} deg band from "
        + (f"{o['band']['settle_by_s']:.3g} s" if o else "-")
        + f": state feedback {ratio(sf)}, output feedback {ratio(of)}, PD+gravity {ratio(rows['pd_gravity'])}, "
        f"LQR {ratio(rows['lqr'])}",
        None if rs is None or ro is None else bool(rs <= NEAR_OPTIMAL_RATIO and ro <= NEAR_OPTIMAL_RATIO),
        ("No verdict: the band optimum did not converge or did not hold the band. " if rs is None else "")
        + f"Near = within {NEAR_OPTIMAL_RATIO:g} of the known-model optimum of the same undiscounted cost that "
        "enters and holds the band by the working controller's settling time (our threshold). The free optimum "
        f"(no band) ends {rows['optimum_free']['final_error_deg']:.3g} deg off zero."))
    claims.append(claim(
        "Theorem 1 conditions hold for Table 2", "implied", {c["equation"]: c["holds"] for c in t1},
        all(c["holds"] for c in t1), _conds_text(t1) + "; g(x) = T^2 M^-1 is not diagonal (Assumption 1)."))
    return claims


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the controllers and baselines on the same trials; write data and figures; return the summary."""
    from nanoctl.experiments.plotting import new_figure, save_figure

    names = ["state_feedback", "output_feedback", "state_feedback_as_printed", "output_feedback_as_printed",
             "pd_gravity", "lqr"]
    rows, kept = {}, {}
    for nm in names:
        met, kp = _run(nm, cfg, seed=seed, progress=progress)
        rows[nm], kept[nm] = _row(met), kp
    p = TwoLinkParams().as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    s = cfg.state_feedback
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    progress.log(f"[{NAME}] iLQR optima over {n} steps ...")
    guesses = [kept[k]["U"] for k in ("pd_gravity", "state_feedback", "output_feedback", "lqr")
               if kept[k]["U"].shape[0] == n]
    common = dict(dt=cfg.dt, substeps=cfg.substeps, n_steps=n, Q=s.Q, R=s.R, u_max=np.full(2, cfg.torque_bound),
                  uref_fn=two_link_gravity_of_state, max_iter=cfg.optimum_max_iter)
    # The optimum of the cost charged, constrained to enter and hold the settling band by the working
    # controller's settling time (penalty form: a heavy error weight from then on, raised until the band holds).
    t_s = rows["state_feedback"]["settling_time_s"]
    band_info: dict[str, Any] = {"settle_by_s": t_s, "weights_tried": []}
    opt = None
    if t_s is not None:
        k_s = int(round(t_s / cfg.dt))
        for wgt in cfg.band_weights:
            qw = np.ones(n + 1)
            qw[k_s:] = wgt
            cand = ilqr(two_link_dynamics, p, x0, initial_guesses=guesses or None, q_weights=qw, **common)
            held = float(np.rad2deg(np.max(np.abs(cand.X[k_s:, :2]))))
            band_info["weights_tried"].append({"weight": wgt, "max_error_after_deg": held,
                                               "converged": cand.converged, "iterations": cand.iterations})
            opt = cand
            if held < cfg.settle_band_deg:
                break
        band_info["band_held"] = bool(band_info["weights_tried"][-1]["max_error_after_deg"] < cfg.settle_band_deg)
    else:
        band_info["band_held"] = False
    if opt is not None:
        kept["optimum"] = {"t": np.arange(n + 1) * cfg.dt, "X": opt.X, "U": opt.U, "diverged": False}
        rows["optimum"] = {**_row([_metrics(kept["optimum"], cfg, p, s.gamma, s.Q, s.R)]),
                           "iterations": opt.iterations,
                           "converged": bool(opt.converged and band_info["band_held"]), "band": band_info}
    # The unconstrained optimum of the same cost (free to stay off zero), for comparison.
    optf = ilqr(two_link_dynamics, p, x0, initial_guesses=guesses or None, **common)
    kept["optimum_free"] = {"t": np.arange(n + 1) * cfg.dt, "X": optf.X, "U": optf.U, "diverged": False}
    rows["optimum_free"] = {**_row([_metrics(kept["optimum_free"], cfg, p, s.gamma, s.Q, s.R)]),
                            "iterations": optf.iterations, "converged": optf.converged}
    ref = rows.get("optimum")
    ok_ref = ref is not None and ref["converged"]
    for row in rows.values():
        cb = row["cost_beyond_gravity"]
        # an unconverged optimum (or one that does not hold the band) feeds no ratio
        row["cost_ratio_to_optimum"] = cb / ref["cost_beyond_gravity"] if (cb is not None and ok_ref) else None
        row["cost_ratio_to_free_optimum"] = (cb / rows["optimum_free"]["cost_beyond_gravity"]
                                             if cb is not None and rows["optimum_free"]["converged"] else None)
    # Gain conditions along trial 0
    gains, caught = {}, []
    with warnings.catch_warnings(record=True) as wl:
        warnings.simplefilter("always")
        for nm in ("state_feedback", "state_feedback_as_printed"):
            c = getattr(cfg, nm)
            X = kept[nm]["X"]
            X = X[np.all(np.isfinite(X), axis=1)][::100]
            gmin, gmax = input_gain_range(two_link_dynamics, p, X, dt=cfg.dt, substeps=cfg.substeps, mapping=c.mapping, lam=c.lam)
            common = dict(alpha_a=c.alpha_a, alpha_c=c.alpha_c, gamma=c.gamma, l1=c.l1, n_a=c.n_a, n_c=c.n_c,
                          g_min=gmin, g_max=gmax)
            o = cfg.observer_as_printed if nm.endswith("as_printed") else cfg.observer
            gains[nm] = {"g_min": gmin, "g_max": gmax, "theorem1": check_theorem1(where=nm, **common),
                         "theorem2": check_theorem2(alpha_o=o.alpha_o, n_o=o.n_o, where=nm.replace("state", "output"), **common)}
        caught = [str(w.message) for w in wl]
    for nm, res in kept.items():
        k = res["U"].shape[0]
        Trajectory(t=res["t"][:k], signals={"q": res["X"][:k, :2], "dq": res["X"][:k, 2:], "tau": res["U"]},
                   units={"q": "rad", "dq": "rad/s", "tau": "N m"}, seed=seed).to_netcdf(out / f"trial0_{nm}.nc")
    figs = []
    for nm, fname, num in [("state_feedback", "fig6_state_feedback.png", 6), ("output_feedback", "fig7_output_feedback.png", 7)]:
        fig, ax = new_figure(2, 1)
        for key, style in [(nm, "-"), (f"{nm}_as_printed", "--"), ("optimum", ":")]:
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
                     "(working controller solid, as printed dashed, optimum dotted)."})
    sf, of, sfp = rows["state_feedback"], rows["output_feedback"], rows["state_feedback_as_printed"]
    ofp = rows["output_feedback_as_printed"]
    band = cfg.settle_band_deg
    claims = _claims(cfg, rows, gains)
    tables = [{"title": "Per controller (same trials, same disturbance)",
               "columns": ["controller", "settled", "settling time [s]", "final error [deg]", "cost (2)",
                           "cost beyond gravity", "ratio to optimum", "ratio to free optimum"],
               "rows": [[k, f"{v['settled']}/{v['trials']}", v["settling_time_s"], v["final_error_deg"], v["cost"],
                         v["cost_beyond_gravity"], v["cost_ratio_to_optimum"], v["cost_ratio_to_free_optimum"]]
                        for k, v in rows.items()]}]
    o = rows.get("optimum")
    notes = [(f"Optimum (band by {o['band']['settle_by_s']:.3g} s): iLQR, {o['iterations']} iterations, "
              f"converged and band held = {o['converged']}; weights tried {o['band']['weights_tried']}.")
             if o else "No band optimum: the working controller did not settle.",
             f"Free optimum: {rows['optimum_free']['iterations']} iterations, converged = "
             f"{rows['optimum_free']['converged']}, final error {rows['optimum_free']['final_error_deg']:.3g} deg.",
             "Gain-condition warnings: " + ("; ".join(caught) if caught else "none")]
    del sf, of, sfp, ofp, band
    return {"controllers": rows, "gain_conditions": gains, "gain_warnings": caught, "claims": claims,
            "tables": tables, "figures": figs, "notes": notes}
