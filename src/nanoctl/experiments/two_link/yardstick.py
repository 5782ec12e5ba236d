"""The yardstick of the ``two_link`` experiment: the known-model iLQR optimum that enters and holds the settling band,
the free optimum, and each controller's cost ratio to them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nanoctl.control.optimum import ilqr
from nanoctl.experiments.two_link.config import ABLATION_MODEL_LEARNING, NAME, Config
from nanoctl.experiments.two_link.score import summarize_trials, trial_metrics
from nanoctl.plants.two_link import TwoLinkParams, two_link_dynamics, two_link_gravity_of_state


def band_optimum(cfg: Config, t_s: float, guesses: list[np.ndarray]):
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


def compare_with_optimum(cfg: Config, rows: dict, kept: dict, tails: dict, ablation_rows: dict,
                          ablation_tails: dict, *, progress) -> dict[str, Any]:
    """Add the band optimum and the free optimum to ``rows`` and ``kept`` (trial 0), each row's cost ratios to them
    and its band-penalised cost; return the ablation table of our design with the same figures."""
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
        opt, band_info = band_optimum(cfg, t_s, guesses)
    if opt is not None:
        kept["optimum"] = {"t": np.arange(n + 1) * cfg.dt, "X": opt.X, "U": opt.U, "diverged": False}
        rows["optimum"] = {**summarize_trials([trial_metrics(kept["optimum"], cfg, p, s.gamma, s.Q, s.R)]),
                           "iterations": opt.iterations, "cost_band": float(opt.cost),
                           "converged": bool(opt.converged and band_info["band_held"]), "band": band_info}
    # The unconstrained optimum of the same cost (free to stay off zero), for comparison.
    optf = ilqr(two_link_dynamics, p, x0, initial_guesses=guesses or None, **common)
    kept["optimum_free"] = {"t": np.arange(n + 1) * cfg.dt, "X": optf.X, "U": optf.U, "diverged": False}
    rows["optimum_free"] = {**summarize_trials([trial_metrics(kept["optimum_free"], cfg, p, s.gamma, s.Q, s.R)]),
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
    return ablation
