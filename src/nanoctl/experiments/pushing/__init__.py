"""Experiment ``pushing``: AFM nanoparticle pushing with PD and NN force control and drift compensation, paper 3.

Pushes a particle of ``R_p = 30 nm`` from A to B at ``gamma = 30 deg`` and 1000 nm/s (Sec. VII, paper 3):

- ``pd_flat``: PD without roughness (Fig. 6); ``pd_rough``: PD with a 1-nm sinusoidal surface (Fig. 7);
- ``nn_flat`` (for comparison) and ``nn_rough``: NN force controller (Fig. 8);
- ``nn_drift_uncompensated``: NN with 0.1 nm/s drift per axis, no compensation (Fig. 9);
- ``nn_drift_truth``: the desired trajectory shifted by the true drift, ``s_d = [x_d + x_c, y_d + y_c, z_d]``
  (Sec. VI; the upper bound of what compensation can do);
- ``nn_drift_compensator``: the shift from :class:`nanoctl.drift.compensator.DriftCompensator` built from
  drift measurements at the imaging instants (noisy), with its prediction and sinc reconstruction;
- ``nn_drift_images``: the same, with the drift measured from simulated AFM scans by block phase correlation
  (:mod:`nanoctl.drift.simulate`, :mod:`nanoctl.drift.estimate`): the image-based loop end to end;
- ``nn_rough_decade``: the NN with paper 4's learning rate F = 0.1 and ``K_v`` one decade above Lambda;
- ``pd_flat_fast``, ``pd_rough_fast``: the PD with a 50 kHz r-loop at dt = 1 us (what a PD needs without a model).

Gains (paper 3 gives none): ``control.gain_rule = "band"`` designs F and K_v for a 1-nm ramp lag with a critically
damped adaptation loop (:func:`nanoctl.control.nn_force.band_gains`); the PD uses the same K_v.

The closed loop is the compiled force loop shared with ``pushing_rl``
(:func:`nanoctl.sim.pushing_rl_loop.run_pushing_force_loop`, through :func:`closed_loop`): the controller at the sample time
``dt`` (zero-order hold), the plant integrated by RK4 with ``substeps`` per sample, the particle
moved quasi-statically each sample (:mod:`nanoctl.plants.pushing`).

Drift model: ``s_c(t) = v_c (t + drift_age_s)``. A and B are planned on a reference image taken
``drift_age_s`` before the push starts (default one imaging interval, 256 s, Sec. II, paper 3:
"the drift between two images taken at 256 sec interval can be as much as 25.6 nm").

Summary fields per case: ``tracking_rmse_m`` (stage x-y error after ``settle_s``),
``convergence_time_s`` (first time after which the x-y error stays within ``band_m``),
``force_error_rmse`` (``k_z zeta_e`` after ``settle_s``, N), ``contact_lost``,
``final_position_error_m`` (particle centre vs its goal, sample frame), and more.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.experiments.pushing.cases import closed_loop, run_case
from nanoctl.experiments.pushing.claims import check_claims, notes
from nanoctl.experiments.pushing.config import (CASE_NAMES, QUICK, Config, ControlCfg, DriftCfg, PlantCfg,
                                                SimCfg, SurfaceCfg)
from nanoctl.experiments.pushing.figures import case_figure, comparison_figure
from nanoctl.experiments.pushing.score import plan_particle_path, score_case
from nanoctl.experiments.pushing.setup import case_spec, plan
from nanoctl.experiments.registry import describe
from nanoctl.sim.trajectory import Trajectory

NAME = "pushing"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

__all__ = ["NAME", "TITLE", "PAPER", "PLANTS", "CONTROLLERS", "CASE_NAMES", "Config", "QUICK", "SimCfg", "SurfaceCfg",
           "PlantCfg", "ControlCfg", "DriftCfg", "case_spec", "plan", "closed_loop", "run_case", "score_case",
           "plan_particle_path", "check_claims", "notes", "case_figure", "comparison_figure", "run"]


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the cases, write figures and decimated trajectories, return the summary with the claims."""
    out = Path(out)
    for c in cfg.cases:
        case_spec(c)
    results: dict[str, dict[str, Any]] = {}
    figures = []
    with progress.bar(len(cfg.cases), "pushing cases") as bar:
        for name in cfg.cases:
            res = run_case(cfg, name, seed=seed)
            s = res["series"]
            k = cfg.sim.record_every
            pp = plan_particle_path(cfg, res)
            res["goal_path"] = pp
            s["particle_error"] = np.linalg.norm(s["particle"] - pp, axis=1)
            dec = {key: (v[::k] if np.ndim(v) else v) for key, v in s.items()}
            res["series"], res["goal_path"] = dec, pp[::k]  # keep only the decimated series (memory)
            figures.append({"file": case_figure(out, name, dec, cfg),
                            "caption": f"{name}: desired (dashed) vs actual stage x, y, z, the deflection, and the "
                                       "particle's distance from its planned path (sample frame)."})
            units = {"s": "m", "s_d": "m", "zeta": "m", "F_tp": "N", "gap": "m", "z_sub": "m", "particle": "m",
                     "drift": "m", "norm_W": "m", "e_xy": "m"}
            Trajectory(t=dec["t"], signals={kk: dec[kk] for kk in units}, units=units, seed=seed).to_netcdf(
                out / f"{name}.nc")
            results[name] = res
            progress.log(f"{name}: rmse {res['summary']['tracking_rmse_m']:.3g} m, "
                         f"final error {res['summary']['final_position_error_m']:.3g} m")
            bar.update(1)
    figures.append({"file": comparison_figure(out, results),
                    "caption": "x-y tracking error and particle path error of every case."})
    cases = {n: r["summary"] for n, r in results.items()}
    spread = None
    if "nn_rough" in cases and cfg.sim.claim_seeds > 1:
        from nanoctl.experiments.executor import map_local

        spread = map_local(lambda k: {"seed": seed + k, **{key: run_case(cfg, "nn_rough", seed=seed + k)["summary"][key]
                                                           for key in ("convergence_time_s", "tracking_rmse_m",
                                                                       "max_tracking_error_after_settle_m")}},
                           range(cfg.sim.claim_seeds))  # seeds on local processes
    rows = [[n, s["tracking_rmse_m"], s["convergence_time_s"], s["force_error_rmse"], s["contact_lost"],
             s["final_position_error_m"], s["particle_path_error_rmse_m"]] for n, s in cases.items()]
    return {
        "cases": cases,
        "claims": check_claims(cfg, cases, spread),
        "nn_rough_seeds": spread,
        "tables": [{"title": "Pushing cases (metrics after settle_s; band for convergence)",
                    "columns": ["case", "tracking_rmse_m", "convergence_time_s", "force_error_rmse [N]",
                                "contact_lost", "final_position_error_m", "particle_path_error_rmse_m"],
                    "rows": rows}],
        "figures": figures,
        "notes": notes(cfg),
    }
