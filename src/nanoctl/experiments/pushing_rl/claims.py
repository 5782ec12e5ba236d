"""Claims of paper 4 checked by the ``pushing_rl`` experiment, and the notes of its report.
"""

from __future__ import annotations

from typing import Any

from nanoctl.experiments.pushing_rl.config import PAPER_COST, Config
from nanoctl.experiments.registry import claim


def check_claims(cfg: Config, cases: dict[str, dict[str, Any]], mc: dict[str, Any] | None,
                 gains: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    out = []
    g = cases.get
    paper_ratio = PAPER_COST["online_rl"] / PAPER_COST["traditional_nn"]
    a, b, p = g("online_rl"), g("traditional_nn"), g("online_rl_as_printed")
    if a and b and a["cost"] is not None and b["cost"] is not None:
        ratio = a["cost"] / b["cost"]
        tratio = a["cost_tracking"] / b["cost_tracking"]
        mc_txt = ""
        holds = ratio <= paper_ratio
        if mc and mc["cost_ratio"]["n"]:
            cr = mc["cost_ratio"]
            mc_txt = (f"; over {cr['n']} seeds the ratio is {cr['mean']:.4g} +- {cr['std']:.2g} "
                      f"(min {cr['min']:.4g}, max {cr['max']:.4g})")
            holds = cr["mean"] <= paper_ratio
        out.append(claim("The online controller's cost is lower than the traditional NN's: 377.75 vs 468.02 "
                         "(ratio 0.81), Sec. VI", paper_ratio,
                         {"ratio": ratio, "tracking_part_ratio": tratio, "online": a["cost"],
                          "traditional": b["cost"]}, bool(holds),
                         "working variant (online_rl); cost = T sum (F |e_n|^2 + R |tau|^2) in nm^2 s, the same for "
                         "both; the drive tau ~ s_d that holds the stage dominates it for every controller" + mc_txt))
    if a and b and a["z_force_variation"] is not None and b["z_force_variation"] is not None:
        out.append(claim("The online controller stabilizes the stage along z better (a more stable force on the "
                         "particle), Figs. 5-6", "steadier z",
                         {"z_force_variation_online": a["z_force_variation"],
                          "z_force_variation_traditional": b["z_force_variation"],
                          "z_rmse_online_m": a["z_rmse_m"], "z_rmse_traditional_m": b["z_rmse_m"]},
                         bool(a["z_force_variation"] < b["z_force_variation"] and a["z_rmse_m"] < b["z_rmse_m"]),
                         "std/mean of the tip-particle force while in contact and rms of z_s - z_d after settle_s; "
                         "the traditional controller closes a force loop on the measured deflection, the online "
                         "controller sees the stage state only"))
    if p:
        out.append(claim("The online controller with the Table 1 parameters (as printed) pushes the particle",
                         "works (Fig. 5)", {"tracking_rmse_m": p["tracking_rmse_m"], "contact_lost": p["contact_lost"],
                                            "diverged": p["diverged"],
                                            "final_particle_error_m": p["final_particle_error_m"]},
                         bool(not p["diverged"] and not p["contact_lost"] and p["tracking_rmse_m"] is not None
                              and p["tracking_rmse_m"] < 5e-9),
                         "alpha_a = 1e-8: the action update (33) changes u by alpha_a |phi_a|^2 e per step, an "
                         "integral gain of ~1e-3 1/s at T = 1e-5 s, so the action NN cannot build the drive u ~ s_d "
                         "within the push; in SI the NN inputs (metres) leave tanh(V^T s) constant"))
    nc = g("online_rl_no_drift_comp")
    if nc and a:
        worse = (nc["final_particle_error_m"] > 2 * a["final_particle_error_m"]) or (nc["contact_lost"]
                                                                                    and not a["contact_lost"])
        out.append(claim("Without drift compensation a 5 nm drift deteriorates the closed loop (Fig. 7)",
                         "deteriorates", {"final_particle_error_m": nc["final_particle_error_m"],
                                          "compensated_final_particle_error_m": a["final_particle_error_m"],
                                          "contact_lost": nc["contact_lost"],
                                          "tracking_rmse_m": nc["tracking_rmse_m"]}, bool(worse),
                         "'deteriorates' = the particle ends more than 2x farther from its goal (sample frame) "
                         "than with compensation, or contact lost only without it; here "
                         f"{nc['final_particle_error_m']:.3g} m vs {a['final_particle_error_m']:.3g} m, contact lost "
                         f"{nc['contact_lost']} (with compensation {a['contact_lost']})"))
        out.append(claim("Without drift compensation the closed loop goes towards instability (Fig. 7)",
                         "towards instability", {"diverged": nc["diverged"], "tracking_rmse_m": nc["tracking_rmse_m"],
                                                 "compensated_tracking_rmse_m": a["tracking_rmse_m"]},
                         bool(nc["diverged"]),
                         "'instability' = the run diverged (a state non-finite or beyond its bound); here "
                         + ("it diverged" if nc["diverged"] else
                            "it did not: the stage keeps tracking s_d (rmse "
                            + ("n/a" if nc["tracking_rmse_m"] is None else f"{nc['tracking_rmse_m']:.3g} m")
                            + "), only the particle is missed")))
    for n, rows in gains.items():
        bad = [r["equation"] for r in rows if "condition" in r and not r["holds_worst_case"]]
        out.append(claim(f"Theorem 1 conditions (37)-(40) hold for the configuration ({n})", "hold",
                         {r["equation"]: r.get("value_worst_case") for r in rows if "condition" in r},
                         not bad, ("violated: " + ", ".join(bad)) if bad else "all hold at |phi|^2 = n"))
    return out


def notes(cfg: Config) -> list[str]:
    return [
        "F = 0.1 of Table 1 is read as the state weight of the cost (3); Q = 20 is the stage quality factor.",
        "Table 1 gamma = 0.5 violates (40) gamma > 1/2 (strict), as in paper 5.",
        "The cost of the paper (377.75, 468.02) has no stated definition or unit: only the ratio is compared.",
        "Forces enter the stage divided by k_stage = 1 N/m (Eq. (4.7), paper 3 as printed; Deviation in piezo_stage).",
        f"Drift: {cfg.drift.magnitude:g} m at the push start, {cfg.drift.speed:g} m/s along "
        f"{cfg.drift.direction_deg:g} deg; the compensator measures it with {cfg.drift.measurement_noise:g} m noise.",
        "The traditional NN is the paper-3 controller as the pushing experiment configures it (band gain rule, "
        "force loop K_f on the measured deflection, feed-forward of the stage model Omega^-2 g(s)).",
    ]
