"""Scoring of a ``pushing_rl`` run: the cost (3), paper 4, tracking and force metrics, and the conditions of
Theorem 1, paper 4, along the run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nanoctl.control import adaptive_critic as ac
from nanoctl.control.gain_check import check_theorem1, input_gain_range
from nanoctl.experiments.pushing_rl.config import PAPER_COST, Config
from nanoctl.experiments.pushing_rl.setup import ac_refs
from nanoctl.nn.approximator import hidden
from nanoctl.numerics.integrators import rk4_zoh_of
from nanoctl.plants.pushing import detect_events, pushing_dynamics


def score_case(cfg, name, params, t, ref, s_c, X, PP, OUT, U, En, n_pre, n_done, diverged) -> dict[str, Any]:
    sc = cfg.sim
    o = cfg.online
    dt = sc.dt
    end = n_done  # last valid state index is n_done
    e = X[:, :3] - ref["pos"]
    e_xy = np.linalg.norm(e[:, :2], axis=1)
    ks = np.arange(n_pre, end)  # push samples with a control
    nm = 1e9
    # Eq. (3), paper 4 with x - x_d the filtered error e_n = s_f / Lambda and Q := F, summed over the push times T
    # (Deviation: the paper's (2) is discounted with gamma = 0.5, which at T = 1e-5 s sees only ~10 samples)
    cost_track = float(dt * np.sum(o.F * np.sum((En[ks] * nm) ** 2, axis=1)))
    cost_ctrl = float(dt * np.sum(o.R * np.sum((U[ks] * nm) ** 2, axis=1)))
    after = np.arange(n_pre + int(round(sc.settle_s / dt)), end + 1)
    after = after[after <= end]
    push = np.arange(n_pre, end + 1)
    rms = lambda a: float(np.sqrt(np.mean(a ** 2))) if a.size else None  # noqa: E731
    contact = OUT[after, 4] > 0.5
    F_tp = OUT[after, 1][contact]
    zvar = float(np.std(F_tp) / np.mean(F_tp)) if F_tp.size > 1 and np.mean(F_tp) > 0 else None
    ev = detect_events(t[push], OUT[push, 3], OUT[push, 1], PP[push], ref["goal"], params=params)
    summary = {
        "controller": "traditional_nn" if name.startswith("traditional") else
                      ("online_rl_as_printed" if name.endswith("as_printed") else "online_rl"),
        "drift_compensated": not name.endswith("no_drift_comp"),
        "cost": None if diverged else cost_track + cost_ctrl, "cost_unit": "nm^2 s",
        "cost_tracking": None if diverged else cost_track, "cost_control": None if diverged else cost_ctrl,
        "paper_cost": PAPER_COST.get(name),
        "tracking_rmse_m": rms(e_xy[after]), "z_rmse_m": rms(e[after, 2]),
        "z_force_variation": zvar, "F_tp_mean_N": float(np.mean(F_tp)) if F_tp.size else None,
        "F_tp_std_N": float(np.std(F_tp)) if F_tp.size else None,
        "contact_lost": bool(ev["contact_lost"]), "contact_fraction": ev["contact_fraction"],
        "contact_lost_time_s": ev["contact_lost_time_s"],
        "final_particle_error_m": float(np.linalg.norm(PP[end] - ref["goal"])),
        "max_abs_tau_m": float(np.max(np.abs(U[:end]))) if end else 0.0,
        "diverged": bool(diverged), "n_steps": int(X.shape[0] - 1), "n_done": int(n_done),
    }
    series = {"t": t, "s": X[:, :3], "v": X[:, 3:], "s_d": ref["pos"], "v_d": ref["vel"], "e_xy": e_xy,
              "F_tp": OUT[:, 1], "gap": OUT[:, 3],
              "contact": OUT[:, 4], "z_sub": OUT[:, 5], "particle": PP, "drift": s_c, "u": np.vstack([U, U[-1:]]),
              "e_n": np.vstack([En, En[-1:]])}
    return {"summary": summary, "series": series}


# ---------------------------------------------------------------- gain conditions (37)-(40)
def gain_conditions(cfg: Config, res: dict[str, Any], which: str) -> list[dict[str, Any]]:
    """Conditions (37)-(40) of Theorem 1, paper 4, for an online case.

    (37)-(40) are (32)-(35) of paper 5 except (38): ``0 < alpha_c |phi_c|^2 < 1`` has no ``gamma^2``
    (paper 5's (33) has). ``g_min, g_max`` from ``d e_n(k+1) / d u(k)`` of the ZOH map along the run;
    ``|phi|^2`` at the worst case ``n`` (Fact 1) and the largest seen in the run.
    """
    o = cfg.online_as_printed if which == "online_rl_as_printed" else cfg.online
    ex = res["extra"]
    p = res["params"].as_array()
    Xs = np.column_stack([res["series"]["s"], res["series"]["v"]])
    idx = np.linspace(0, Xs.shape[0] - 1, 25).astype(int)
    g_min, g_max = input_gain_range(pushing_dynamics, p, Xs[idx], dt=cfg.sim.dt, substeps=cfg.sim.substeps,
                                    mapping="filtered", lam=1.0 / o.Lambda,
                                    integrator=rk4_zoh_of(pushing_dynamics))  # the plant step's compiled copy
    acfg = ex["acfg"]
    unit, tu = ex["unit"], ex["time_unit"]
    refs = ac_refs(res["series"]["s_d"], res["series"]["v_d"], unit, tu)
    pa, pc = 0.0, 0.0
    for k in idx:
        s, xc, _, _ = ac.ac_features(acfg.map_params(), Xs[k, :3] / unit, Xs[k, 3:] * tu / unit, refs[k])
        fa = hidden(ex["Va"], s)
        fc = hidden(ex["Vc"], xc)
        pa, pc = max(pa, float(fa @ fa)), max(pc, float(fc @ fc))
    worst = check_theorem1(alpha_a=o.alpha_a, alpha_c=o.alpha_c, gamma=o.gamma, l1=o.l1, n_a=o.n_a, n_c=o.n_c,
                           g_min=g_min, g_max=g_max, warn=False)
    seen = check_theorem1(alpha_a=o.alpha_a, alpha_c=o.alpha_c, gamma=o.gamma, l1=o.l1, n_a=o.n_a, n_c=o.n_c,
                          g_min=g_min, g_max=g_max, phi_a_sq=pa, phi_c_sq=pc, warn=False)
    out = []
    names = {"Eq. (32)": "Eq. (37)", "Eq. (33)": "Eq. (38)", "Eq. (34)": "Eq. (39)", "Eq. (35)": "Eq. (40)"}
    for cw, cs in zip(worst, seen):
        row = {"equation": names[cw["equation"]] + ", paper 4", "paper5_equation": cw["equation"] + ", paper 5"}
        if cw["equation"] == "Eq. (33)":  # paper 4's (38) has no gamma^2
            vw, vs = o.alpha_c * o.n_c, o.alpha_c * pc
            row.update(condition="alpha_c |phi_c|^2", value_worst_case=vw, value_in_run=vs, lower=0.0, upper=1.0,
                       holds_worst_case=bool(0 < vw < 1), holds_in_run=bool(0 < vs < 1),
                       paper5_form_value=cw["value"], note="paper 4 prints (38) without the gamma^2 of paper 5's (33)")
        else:
            row.update(condition=cw["condition"], value_worst_case=cw["value"], value_in_run=cs["value"],
                       lower=cw["lower"], upper=cw["upper"], holds_worst_case=cw["holds"], holds_in_run=cs["holds"])
        out.append(row)
    out.append({"equation": "input gain", "g_min": g_min, "g_max": g_max, "phi_a_sq_max_in_run": pa,
                "phi_c_sq_max_in_run": pc})
    return out
