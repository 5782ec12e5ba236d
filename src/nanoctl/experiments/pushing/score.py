"""Scoring of a ``pushing`` case: tracking, convergence, force and particle-path metrics of a run.

One job: turn the recorded run of a case into its summary fields (the fields are listed in the package
docstring, :mod:`nanoctl.experiments.pushing`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nanoctl.experiments.pushing.config import Config
from nanoctl.plants.pushing import detect_events


def score_case(cfg, name, params, pln, t, X, PP, OUT, TAU, NW, s_c, dt, spec) -> dict[str, Any]:
    sc = cfg.sim
    n = TAU.shape[0]
    ref = pln["ref"]
    ref_full = np.vstack([ref, ref[-1:]])
    e = X[:, :3] - ref_full[:, :3]
    e_xy = np.linalg.norm(e[:, :2], axis=1)
    zeta = OUT[:, 0]
    zeta_e = zeta - cfg.control.zeta_d
    T_push = sc.push_length / sc.speed
    during = t <= T_push + 1e-12
    mask = (t >= sc.settle_s) & during  # metrics over the push, after the settling window
    outside = np.flatnonzero((e_xy > sc.band_m) & during)
    last = int(np.flatnonzero(during)[-1])
    if outside.size == 0:
        conv = 0.0
    elif outside[-1] == last:
        conv = None
    else:
        conv = float(t[outside[-1] + 1])
    planned_particle = np.vstack([pln["planned_particle"], pln["planned_particle"][-1:]])
    part_err = np.linalg.norm(PP - planned_particle, axis=1)
    ev = detect_events(t[during], OUT[during, 3], OUT[during, 1], PP[during], pln["goal"], params=params)
    ev_all = detect_events(t, OUT[:, 3], OUT[:, 1], PP, pln["goal"], params=params)
    ev["contact_lost_after_settle"] = bool(np.any(OUT[mask, 3] > params.gap_tolerance))
    ev["reached_B"], ev["reached_B_time_s"] = ev_all["reached_B"], ev_all["reached_B_time_s"]
    rms = lambda a: float(np.sqrt(np.mean(a[mask] ** 2))) if mask.any() else None  # noqa: E731
    summary = {
        "controller": spec["controller"], "roughness": spec["rough"], "drift": spec["drift"],
        "tracking_rmse_m": rms(e_xy), "z_tracking_rmse_m": rms(e[:, 2]),
        "convergence_time_s": conv, "convergence_band_m": sc.band_m,
        "force_error_rmse": rms(zeta_e * params.contact.k_z), "force_error_unit": "N",
        "deflection_error_rmse_m": rms(zeta_e), "particle_path_error_rmse_m": rms(part_err),
        "contact_lost": ev["contact_lost"], "final_position_error_m": float(np.linalg.norm(PP[-1] - pln["goal"])),
        "events": ev, "h_set_m": params.h_set, "adhesion_N": params.adhesion,
        "max_abs_tau_m": float(np.max(np.abs(TAU))), "final_norm_W": float(NW[-1]),
        "dt_s": dt, "n_steps": n, "gain_rule": spec["gain_rule"], "learning_rate": spec["learning_rate"],
        "k_v_s": spec["k_v"], "drift_measured_m": spec["drift_measured"],
        "drift_true_at_images_m": spec["drift_true_at_images"],
        "max_tracking_error_after_settle_m": float(np.max(e_xy[mask])) if mask.any() else None,
    }
    series = {"t": t, "s": X[:, :3], "s_d": ref_full[:, :3], "zeta": zeta, "F_tp": OUT[:, 1], "gap": OUT[:, 3],
              "z_sub": OUT[:, 5], "particle": PP, "drift": s_c, "norm_W": NW, "e_xy": e_xy}
    return {"summary": summary, "series": series}


def plan_particle_path(cfg: Config, res: dict[str, Any]) -> np.ndarray:
    """The planned particle centre at the recorded instants (sample frame)."""
    sc = cfg.sim
    t = res["series"]["t"]
    gamma = math.radians(sc.gamma_deg)
    u = np.array([math.cos(gamma), math.sin(gamma)])
    along = np.minimum(sc.speed * t, sc.push_length)
    goal = np.asarray(res["series"]["particle"][0])  # P0 = c0 u
    return goal[None, :] + along[:, None] * u[None, :]
