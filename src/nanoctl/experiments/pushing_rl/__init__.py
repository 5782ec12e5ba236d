"""Experiment ``pushing_rl``: the online adaptive-critic controller on the AFM pushing system, paper 4.

Sec. VI, paper 4: the pushing system (4) in the filtered-tracking-error form (5)-(7), sampled at
``T = 1e-5 s``; a particle of radius 15 nm pushed at 1000 nm/s, 30 deg from the y axis, over
``z_sub = sin(0.1 x + 0.1 y)`` nm; the online controller of Sec. IV with the Table 1 parameters, the
"traditional NN controller" (the paper-3 controller discretized) and a 5-nm drift with and without
compensation (Figs. 5-7).

Cases (every one on the same plant, the same disturbance sequence and the same drift):

- ``online_rl``: the online adaptive critic, working variant (each departure is a ``Deviation:`` in
  :mod:`nanoctl.control.adaptive_critic` or below), drift compensated (Fig. 5);
- ``online_rl_as_printed``: Table 1 and (13), (19), (20), (29), (33), paper 4, exactly as printed,
  drift compensated;
- ``traditional_nn``: the NN force controller (5.13)/(5.15) of paper 3, discretized at T, configured as
  the ``pushing`` experiment's ``nn_rough`` case (its "band" gain rule), drift compensated (Fig. 6);
- ``online_rl_no_drift_comp``: ``online_rl`` without drift compensation (Fig. 7);
- ``traditional_nn_no_drift_comp``: the same for the traditional controller (for symmetry).

The closed loops are compiled kernels (:mod:`nanoctl.sim.pushing_rl_loop`) that call the paper-5
controller kernels and the paper-3 plant and controller kernels.

Choices where the paper is silent (all in ``Config``):

- "30 deg from the y axis" is the direction 60 deg from the x axis (``gamma = 60 deg`` of the plant,
  whose ``gamma`` is measured from x). Deviation: Eq. (4), paper 4 puts ``cos(theta) f_ps`` on x with
  theta from y, which would put the larger friction share on the axis with the smaller motion; the
  plant resolves the friction along the pushing direction.
- ``F = 0.1`` of Table 1 is read as the state weight of the immediate cost (3) (``Q`` there is taken
  by the stage quality factor); ``R = 0.1`` its control weight.
- Push: 1000 nm (1 s) from A, after a ``pre_s = 0.1 s`` hold at A with no particle in reach (every
  controller starts from zero weights and learns to hold the stage there first).
- ``z_d = -z_sub`` at the planned particle position (Sec. V, paper 3: the tip follows the surface so
  that the pushing angle (4.8), ``h_set - z_s - z_sub``, stays constant); we plot ``z_s - z_d`` (the
  paper's ``z_s - z_sub`` in its sign convention) and there is no other z target (Fig. 5 note).
- Drift: ``s_c(t) = v_c (t + t_age)`` with ``|v_c| = 0.1 nm/s`` (the upper end of Sec. III, paper 4)
  along 45 deg and ``t_age`` such that ``|s_c(0)| = 5 nm`` (Fig. 7: "the drift is only 5 nm"). A and B
  are planned on the reference image taken ``t_age`` before the push; the compensator
  (:class:`~nanoctl.drift.compensator.DriftCompensator`) is built from the drift measured at that image
  (0) and at ``t = 0`` (truth plus Gaussian noise of 0.3 nm); compensation shifts ``s_d`` by its
  ``x_c, y_c`` and their rates (Sec. III, paper 4).
- The cost compared (``cost``): the same for every controller,
  ``cost = T sum_k [F |e_n(k)|^2 + R |u(k)|^2]`` over the push (k from the push start to the end),
  with ``e_n = e_s + e_s' / Lambda`` the filtered tracking error (the state of the affine form (7)
  divided by ``Lambda``) and ``u`` the stage drive ``tau``, both in nm: unit nm^2 s. ``cost_tracking``
  and ``cost_control`` are its two parts. The paper gives no unit or definition of its 377.75 and
  468.02; only ratios are compared.
- ``z_force_variation``: the coefficient of variation ``std / mean`` of the tip-particle normal force
  F_tp over the push after ``settle_s`` while in contact (the paper's "more stable force").
- ``tracking_rmse_m``: rms of the x-y stage error after ``settle_s`` into the push.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from nanoctl.errors import ConfigError
from nanoctl.experiments.pushing_rl.cases import monte_carlo, run_case
from nanoctl.experiments.pushing_rl.claims import check_claims, notes
from nanoctl.experiments.pushing_rl.config import (ABLATION, CASES, NAME, PAPER_COST, QUICK, WORKING, Config, DriftCfg,
                                                   MonteCarloCfg, OnlineCfg, PlantCfg, SimCfg, SurfaceCfg,
                                                   TraditionalCfg)
from nanoctl.experiments.pushing_rl.figures import FIG_OF, case_figure, monte_carlo_figure
from nanoctl.experiments.pushing_rl.score import gain_conditions, score_case
from nanoctl.experiments.pushing_rl.setup import (ac_config, ac_refs, build_plant, drift_compensator, drift_truth,
                                                  reference, streams)
from nanoctl.experiments.registry import describe
from nanoctl.sim.trajectory import Trajectory

TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

__all__ = ["NAME", "TITLE", "PAPER", "PLANTS", "CONTROLLERS", "monte_carlo", "run_case", "check_claims", "notes",
           "ABLATION", "CASES", "PAPER_COST", "QUICK", "WORKING", "Config", "DriftCfg", "MonteCarloCfg", "OnlineCfg",
           "PlantCfg", "SimCfg", "SurfaceCfg", "TraditionalCfg", "FIG_OF", "case_figure", "monte_carlo_figure",
           "gain_conditions", "score_case", "ac_config", "ac_refs", "build_plant", "drift_compensator", "drift_truth",
           "reference", "streams", "run"]


def _g(v: Any) -> str:
    """A progress-line number: 4 significant digits, n/a for a missing one."""
    return "n/a" if v is None else f"{v:.4g}"


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the cases, the Monte Carlo and the gain checks; write figures, trajectories and the summary."""
    out = Path(out)
    for c in cfg.cases:
        if c not in CASES:
            raise ConfigError(f"pushing_rl: unknown case {c!r}; known: {', '.join(CASES)}.")
    t0 = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    figures = []
    k = cfg.sim.record_every
    with progress.bar(len(cfg.cases), f"{NAME} cases") as bar:
        for name in cfg.cases:
            res = run_case(cfg, name, seed=seed)
            results[name] = res
            s = res["series"]
            figures.append({"file": case_figure(out, name, s, k),
                            "caption": f"{name} ({FIG_OF.get(name, 'no paper figure')} analogue): desired (dashed) "
                                       "and actual x_s, y_s; z_s - z_d; tip-particle force F_tp."})
            units = {"s": "m", "s_d": "m", "e_xy": "m", "F_tp": "N", "gap": "m", "contact": "1", "z_sub": "m",
                     "particle": "m", "drift": "m", "u": "m", "e_n": "m"}
            Trajectory(t=s["t"][::k], signals={kk: s[kk][::k] for kk in units}, units=units, seed=seed).to_netcdf(
                out / f"{name}.nc")
            sm = res["summary"]
            progress.log(f"{name}: cost {_g(sm['cost'])}, rmse {_g(sm['tracking_rmse_m'])} m, "
                         f"zvar {_g(sm['z_force_variation'])}")
            bar.update(1)
    cases = {n: r["summary"] for n, r in results.items()}
    gains = {n: gain_conditions(cfg, results[n], n) for n in ("online_rl", "online_rl_as_printed") if n in results}
    mc = monte_carlo(cfg, seed=seed, progress=progress) if cfg.monte_carlo.seeds > 0 else None
    ablation = None
    if cfg.ablation:
        ablation = {}
        for label, change in ABLATION.items():
            o = OnlineCfg(**{**cfg.online.model_dump(), **change})
            sm = run_case(cfg, "online_rl", seed=seed, online=o)["summary"]
            ablation[label] = {"changes": change, **{k: sm[k] for k in (
                "tracking_rmse_m", "z_rmse_m", "z_force_variation", "contact_lost", "diverged", "cost_tracking",
                "cost", "final_particle_error_m")}}
    if mc:
        figures.append({"file": monte_carlo_figure(out, mc), "caption": "Monte Carlo: cost ratio online / traditional per "
                        "trial (and its tracking part), and the force variation of both controllers."})
    rows = [[n, s["cost"], s["paper_cost"], s["cost_tracking"], s["tracking_rmse_m"], s["z_rmse_m"],
             s["z_force_variation"], s["contact_lost"], s["final_particle_error_m"]] for n, s in cases.items()]
    tables = [{"title": "Pushing with the online adaptive critic vs the traditional NN (cost in nm^2 s)",
               "columns": ["case", "cost", "paper cost", "cost_tracking", "tracking_rmse_m", "z_rmse_m",
                           "z_force_variation", "contact_lost", "final_particle_error_m"], "rows": rows}]
    for n, g in gains.items():
        tables.append({"title": f"Theorem 1 conditions (37)-(40), paper 4: {n}",
                       "columns": ["equation", "condition", "worst case |phi|^2 = n", "holds", "in run", "holds"],
                       "rows": [[r["equation"], r.get("condition"), r.get("value_worst_case"),
                                 r.get("holds_worst_case"), r.get("value_in_run"), r.get("holds_in_run")]
                                for r in g if "condition" in r]})
    if ablation:
        tables.append({"title": "Ablation: the working online controller with one setting as printed (seed of the run)",
                       "columns": ["variant", "tracking_rmse_m", "z_rmse_m", "z_force_variation", "contact_lost",
                                   "cost_tracking"],
                       "rows": [[k, v["tracking_rmse_m"], v["z_rmse_m"], v["z_force_variation"], v["contact_lost"],
                                 v["cost_tracking"]] for k, v in ablation.items()]})
    return {"cases": cases, "gain_conditions": gains, "monte_carlo": mc, "ablation": ablation,
            "paper_costs": PAPER_COST, "paper_cost_ratio": PAPER_COST["online_rl"] / PAPER_COST["traditional_nn"],
            "elapsed_s": time.perf_counter() - t0,
            "claims": check_claims(cfg, cases, mc, gains), "tables": tables, "figures": figures, "notes": notes(cfg)}
