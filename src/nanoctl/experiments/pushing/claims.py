"""Claims of paper 3 checked by the ``pushing`` experiment, and the notes of its report.
"""

from __future__ import annotations

from typing import Any

from nanoctl.experiments.pushing.config import Config
from nanoctl.experiments.registry import claim


def check_claims(cfg: Config, cases: dict[str, dict[str, Any]],
                 spread: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    band = cfg.sim.band_m
    out = []
    g = cases.get
    if spread:
        ts = [r["convergence_time_s"] for r in spread]
        n_ok = sum(t is not None and t < 0.4 for t in ts)
        out.append(claim(f"NN converges in less than 0.4 s with roughness, over {len(ts)} seeds (random V)",
                         "< 0.4 s", {"convergence_time_s": ts, "fraction_below_0.4s": n_ok / len(ts)},
                         bool(n_ok == len(ts)),
                         f"the band gains put the ramp lag at the {band:g} m band itself, so whether the error "
                         "stays inside it depends on the drawn V; the x-y rmse stays at "
                         f"{min(r['tracking_rmse_m'] for r in spread):.2g}-{max(r['tracking_rmse_m'] for r in spread):.2g} m"))
    if g("nn_rough"):
        c = g("nn_rough")
        t = c["convergence_time_s"]
        one = bool(t is not None and t < 0.4)
        many = None
        if spread:
            ts_ = [r["convergence_time_s"] for r in spread]
            many = sum(x is not None and x < 0.4 for x in ts_)
        margin = c.get("tracking_rmse_m")
        out.append(claim("NN controller: tracking errors converge in less than 0.4 s with roughness (Fig. 8)",
                         "< 0.4 s", t, one if many is None else bool(one and many == len(spread)),
                         f"first time after which the x-y error stays within {band:g} m until B "
                         f"(gains from the {c['gain_rule']} rule); "
                         + ("never converged" if t is None else f"converged at {t:.3g} s")
                         + (f"; x-y rmse {margin:.3g} m against the {band:g} m band" if margin is not None else "")
                         + ("" if many is None else f"; judged over seeds: {many} of {len(spread)} converge "
                            "in < 0.4 s (one seed alone does not decide a claim this close to its band)")))
    if g("nn_rough_decade"):
        c = g("nn_rough_decade")
        t = c["convergence_time_s"]
        out.append(claim("NN converges in < 0.4 s, with F = 0.1 of paper 4 and K_v one decade above Lambda",
                         "< 0.4 s", t, bool(t is not None and t < 0.4),
                         f"ramp lag v / (F |phi|^2 Lambda): x-y rmse {c['tracking_rmse_m']:.2g} m, "
                         + ("above" if c["tracking_rmse_m"] > band else "within") + f" the {band:g} m band; "
                         + ("never converged" if t is None else f"converged at {t:.3g} s")))
    for suffix, label in (("", "as designed (same K_v as the NN)"), ("_fast", "fast gains (r-loop pole 50 kHz)")):
        fl, ro = g("pd_flat" + suffix), g("pd_rough" + suffix)
        if fl:
            ok = fl["tracking_rmse_m"] <= band and not fl["events"]["contact_lost_after_settle"]
            out.append(claim(f"PD: satisfactory without roughness (Fig. 6), {label}", "satisfactory",
                             fl["tracking_rmse_m"], bool(ok),
                             f"x-y rmse after settling vs the {band:g} m band; the unmodelled friction load "
                             "f_ps cos(gamma)/k_stage is met only by the PD stiffness K_v Lambda"))
        if fl and ro:
            ratio = ro["tracking_rmse_m"] / fl["tracking_rmse_m"]
            out.append(claim(f"PD: fails with roughness (Fig. 7 vs 6), {label}", "fails with roughness",
                             {"rough_rmse_m": ro["tracking_rmse_m"], "flat_rmse_m": fl["tracking_rmse_m"],
                              "ratio": ratio}, bool(ratio > 2.0 or ro["events"]["contact_lost_after_settle"]),
                             "'fails' = rough rmse > 2x flat rmse, or contact lost; with z_d = -z_sub_hat and "
                             "the force loop the roughness barely changes the x-y loads in our model"))
    if g("pd_rough") and g("nn_rough"):
        p, nn_ = g("pd_rough"), g("nn_rough")
        out.append(claim("On the rough surface the NN outperforms the PD (Figs. 7-8)", "NN better",
                         {"pd_rmse_m": p["tracking_rmse_m"], "nn_rmse_m": nn_["tracking_rmse_m"]},
                         bool(nn_["tracking_rmse_m"] < 0.5 * p["tracking_rmse_m"]), "x-y rmse, same gains"))
        out.append(claim("NN: the force converges to the desired value and is not disturbed much by roughness",
                         "small force error", nn_["force_error_rmse"],
                         bool(nn_["force_error_rmse"] < 0.1 * cfg.control.zeta_d * cfg.plant.k_z),
                         "rmse of k_z zeta_e after settling below 10 % of the desired force k_z zeta_d"))
    if g("nn_drift_uncompensated"):
        c = g("nn_drift_uncompensated")
        ref = g("nn_rough")
        moved = c["final_position_error_m"] > 10 * max(ref["final_position_error_m"] if ref else 0.0, band)
        out.append(claim("Without drift compensation the particle moves away and contact is eventually lost (Fig. 9)",
                         "moves away; contact lost", {"final_position_error_m": c["final_position_error_m"],
                                                      "contact_lost": c["contact_lost"],
                                                      "contact_lost_time_s": c["events"]["contact_lost_time_s"]},
                         bool(moved and c["contact_lost"]),
                         f"drift {cfg.drift.velocity} m/s accumulated over {cfg.drift.drift_age_s:g} s since the "
                         "reference image; 'moves away' = final error > 10x the no-drift case (or the band)"))
    for k in ("nn_drift_truth", "nn_drift_compensator", "nn_drift_images"):
        if g(k) and g("nn_rough"):
            c, r0 = g(k), g("nn_rough")
            ok = (c["final_position_error_m"] <= max(2 * r0["final_position_error_m"], band)
                  and not c["events"]["contact_lost_after_settle"])
            out.append(claim(f"With compensation ({k.split('_')[-1]}) pushing proceeds as if drift did not exist",
                             "as without drift", {"final_position_error_m": c["final_position_error_m"],
                                                  "no_drift_final_error_m": r0["final_position_error_m"],
                                                  "contact_lost_at_start": c["contact_lost"]},
                             bool(ok), "final particle error within 2x the no-drift case or the band, and contact "
                             "kept after the settling window"))
    return out


def notes(cfg: Config) -> list[str]:
    return [
        "Forces enter the stage equation divided by k_stage; k_stage = 1 N/m is Eq. (4.7) as printed "
        f"(this run: {cfg.plant.k_stage} N/m). A real piezo stage is 1e4-1e6 N/m stiff.",
        "Paper 3 gives no stage, gain or material values: stage and NN values from paper 4, Table 1; "
        "materials from the literature (nanoctl.physics.contact); gains by a stated pole rule.",
        "nn_drift_images: the drift is measured from simulated AFM scans (nanoctl.drift.simulate, a particle "
        "sample, 1 nm pixels) by block phase correlation (nanoctl.drift.estimate) and fed to the DriftCompensator; "
        "the scanned sample is the drift module's, not the pushing substrate.",
        f"Convergence band {cfg.sim.band_m:g} m; metrics after {cfg.sim.settle_s:g} s.",
    ]
