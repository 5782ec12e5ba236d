"""Experiment ``pickup``: paper 1's micro-sphere pick-up with PD, robust, critic NN and HGO controllers.

Reproduces Figures 6-13 (gaps ``D_1``, ``D_2 - D_0`` and the applied force of
each controller) and Table 1 (the cost (6.1) with ``Q = 1e4``, ``R = 1e6`` over
0-3.2 ms) of paper 1, over several seeds, adds our adaptive NN controller
(:mod:`nanoctl.control.pickup_adaptive`), and runs a sensitivity study over
the modelling choices the paper leaves open.

The closed loop (plant RHS, controller, RK4, events) runs as one numba kernel
(:func:`closed_loop`); the force noise is drawn before the run.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from nanoctl.config import validate
from nanoctl.control import pickup_critic
from nanoctl.experiments.pickup.claims import HGO_COST_FACTOR, OSCILLATION_INDEX, check_claims
from nanoctl.experiments.pickup.claims import _oscillation_and_noise_claims  # noqa: F401  (tests import it from here)
from nanoctl.experiments.pickup.config import (COST_UNITS, NAME, PAPER_TABLE1, QUICK, AdaptiveCfg, Config, CostCfg,
                                               CriticCfg, EnvCfg, EventCfg, HGOCfg, PDCfg, PlantCfg, RobustCfg,
                                               SensitivityCfg, SimCfg, SimulateConfig)
from nanoctl.experiments.pickup.figures import tables, write_figures
from nanoctl.experiments.pickup.score import cost, paper_ordering, summary_stats
from nanoctl.experiments.pickup.sensitivity_study import ONE_AT_A_TIME, sensitivity
from nanoctl.experiments.pickup.setup import controller, controller_config, draw_noise, plant_params
from nanoctl.experiments.pickup.simulation import closed_loop, run_controllers, simulate
from nanoctl.experiments.registry import describe

TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

__all__ = ["NAME", "TITLE", "PAPER", "PLANTS", "CONTROLLERS", "HGO_COST_FACTOR", "OSCILLATION_INDEX", "check_claims",
           "COST_UNITS", "PAPER_TABLE1", "QUICK", "AdaptiveCfg", "Config", "CostCfg", "CriticCfg", "EnvCfg",
           "EventCfg", "HGOCfg", "PDCfg", "PlantCfg", "RobustCfg", "SensitivityCfg", "SimCfg", "SimulateConfig",
           "tables", "write_figures", "cost", "paper_ordering", "summary_stats", "ONE_AT_A_TIME", "sensitivity",
           "controller", "controller_config", "draw_noise", "plant_params", "closed_loop", "run_controllers",
           "simulate", "simulate_one", "run"]


def simulate_one(data: dict, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run one configured closed loop; write ``trajectory.nc`` and ``trajectory.png``."""
    sc = validate(SimulateConfig, data)
    cfg = validate(Config, sc.model_dump(mode="json", exclude={"controller"}))
    traj, met = simulate(cfg, sc.controller, seed=seed)
    out = Path(out)
    traj.to_netcdf(out / "trajectory.nc")
    figs = write_figures({sc.controller: traj}, out, cfg.plant.D0)
    return {"status": traj.status, "message": traj.message, "controller": sc.controller, **met,
            "figures": figs}


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run all controllers over the seeds, the sensitivity study, and write figures and data."""
    out = Path(out)
    seeds = [seed + i for i in range(cfg.sim.seeds)]
    t0 = time.perf_counter()
    simulate(cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"duration": 10 * cfg.sim.sample_time})}),
             "pd", seed=seed)  # compile outside the timing
    t_compile = time.perf_counter() - t0
    progress.log(f"[pickup] compiled in {t_compile:.1f} s")
    t1 = time.perf_counter()
    per, trajs = run_controllers(cfg, cfg.controllers, seeds[:1])
    t_one = time.perf_counter() - t1
    per, trajs = run_controllers(cfg, cfg.controllers, seeds)
    for name, tr in trajs.items():
        tr.to_netcdf(out / f"trajectory_{name}.nc")
    figures = write_figures(trajs, out, cfg.plant.D0)
    sens = sensitivity(cfg, seeds[:cfg.sensitivity.seeds], progress) if cfg.sensitivity.enabled else None
    if sens is not None:
        (out / "sensitivity.json").write_text(json.dumps(sens, indent=1, default=float))

    u = cfg.cost.units
    claims = check_claims(cfg, per, sens)
    crit = pickup_critic.CriticConfig(kv=cfg.critic.kv, k1=cfg.critic.k1) if "critic" in per else None
    gains = pickup_critic.gain_conditions(crit, warn=False) if crit is not None else None
    notes = [
        f"J is computed in {COST_UNITS[u]} (cost_units); the other unit readings are in cost_all_units.",
        "Choices the paper leaves open (contact law, F_hat form, sign of v1, saturation test, noise sample time, "
        "J units, E as a field, v_max, materials) are configurable; see docs/pickup.md.",
        f"Compute: one run of all controllers {t_one:.2f} s after {t_compile:.1f} s compilation.",
    ]
    return {"controllers": per, "cost_units": COST_UNITS[u], "cost_units_key": u, "paper_table1": PAPER_TABLE1,
            "seeds": seeds, "sensitivity": sens, "critic_gain_conditions": gains, "timing": {"compile_s": t_compile, "one_run_all_controllers_s": t_one},
            "claims": claims, "tables": tables(cfg, per, sens, seeds), "figures": figures, "notes": notes}
