"""Experiment ``pendulum``: swing-up and balance with the online adaptive critic, Sec. V.A, paper 5.

Eq. (55), m = 1/3, l = 3/2, ZOH step 0.05 s, start at theta = pi, bounded
uniform disturbance on [-0.02, 0.02] (rad/s added to omega each step: the
d(k) of Eq. (1) on the last state), Table 1 parameters. 100 trials with
different seeds per controller.

Choices where the paper is silent (all configurable):

- torque bound |F| <= 5 N m (a real actuator has one; 5 N m just exceeds the
  peak gravity torque m g l = 4.9 N m, so a tracking design can lift the
  pendulum in one go; the sweep reports 2, 5, 10 N m and none);
- run length 20 s; success: the wrapped angle stays below 0.05 rad from some
  step on to the end, with at least 2 s of hold, and the run did not diverge;
- the cost of every row is the same: r(k) = Q theta(k)^2 + R F(k)^2
  (Eq. (3), paper 5, Q = R = 0.1, theta wrapped, F the applied torque);
  ``cost`` is its discounted sum (2) with gamma = 0.5, ``cost_total`` the
  undiscounted sum over the run (plus Q theta_N^2), and
  ``cost_ratio_to_optimum`` = mean cost_total / the iLQR optimum of that same
  undiscounted cost for the noise-free model from theta = pi under the same bound.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nanoctl.config import validate
from nanoctl.experiments.pendulum.claims import NEAR_OPTIMAL_RATIO, OBSERVER_TOL, _claims
from nanoctl.experiments.pendulum.config import (ABLATION, ABLATION_MODEL_LEARNING, NAME, QUICK, WORKING, Config,
                                                 ModelLearningSettings, SimConfig)
from nanoctl.experiments.pendulum.figures import notes, tables, trajectory_of, write_figures
from nanoctl.experiments.pendulum.score import gain_conditions, summarize_trials, trial_metrics, velocity_error
from nanoctl.experiments.pendulum.setup import lqr_gain_of, model_learning_config, torque_limit, wrap_to_pi
from nanoctl.experiments.pendulum.sweeps import ablations, torque_sweep
from nanoctl.experiments.pendulum.trials import _run_controller, run_model_learning_trial, step_times
from nanoctl.experiments.pendulum.yardstick import SWING_STARTS, compare_with_optimum, optimum
from nanoctl.experiments.pendulum.yardstick import _swing_guesses  # noqa: F401  (tests/control import it from here)
from nanoctl.experiments.registry import describe

TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

__all__ = ["NAME", "TITLE", "PAPER", "PLANTS", "CONTROLLERS", "NEAR_OPTIMAL_RATIO", "OBSERVER_TOL", "ABLATION",
           "ABLATION_MODEL_LEARNING", "QUICK", "WORKING", "Config", "ModelLearningSettings", "SimConfig", "notes",
           "tables", "trajectory_of", "write_figures", "gain_conditions", "summarize_trials", "trial_metrics",
           "velocity_error", "lqr_gain_of", "model_learning_config", "torque_limit", "wrap_to_pi", "ablations",
           "torque_sweep", "run_model_learning_trial", "step_times", "SWING_STARTS", "compare_with_optimum", "optimum",
           "run", "simulate_one"]


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run every controller on the same trials; write data, figures; return the summary."""
    import time

    names = ["state_feedback", "output_feedback", "state_feedback_tracking", "output_feedback_tracking",
             "state_feedback_as_printed", "output_feedback_as_printed", "lqr", "zero_control"]
    rows, kept, walls, mets = {}, {}, {}, {}
    for name in names:
        t0 = time.perf_counter()
        met, kp = _run_controller(name, cfg, trials=cfg.trials, seed=seed, torque_bound=cfg.torque_bound,
                                  progress=progress)
        walls[name] = time.perf_counter() - t0
        rows[name] = summarize_trials(name, met)
        kept[name] = kp[0]
        mets[name] = met
    opt = compare_with_optimum(cfg, rows, progress=progress)
    n = int(round(cfg.duration_s / cfg.dt))
    timing = step_times(cfg, n, seed)
    # Observer: how well the output-feedback designs estimate the unmeasured velocity (trial 0).
    observer = {}
    for name in ("output_feedback", "output_feedback_tracking"):
        rms, rel = velocity_error(kept[name], cfg.dt)
        observer[name] = {"omega_error_rms_rad_s": rms, "omega_error_relative": rel}
    sweep = torque_sweep(cfg, mets, seed)
    ablation, ablation_tracking = ablations(cfg, mets, seed, opt)
    gains, caught = gain_conditions(cfg, kept)
    # Data and figures
    for name, res in kept.items():
        trajectory_of(res, seed).to_netcdf(out / f"trial0_{name}.nc")
    figs = write_figures(out, kept, opt, cfg, sweep)
    claims = _claims(cfg, rows, ablation, ablation_tracking, gains, observer, opt)
    summary_notes = notes(cfg, opt, timing, gains, caught)
    return {"controllers": rows, "torque_bound_N_m": cfg.torque_bound, "ablation": ablation,
            "ablation_tracking": ablation_tracking, "torque_sweep": {str(k): v for k, v in sweep.items()},
            "gain_conditions": gains, "gain_warnings": caught, "timing": timing, "wall_s": walls,
            "observer": observer, "claims": claims,
            "tables": tables(cfg, rows, sweep, ablation, ablation_tracking, gains), "figures": figs,
            "notes": summary_notes,
            "success_definition": summary_notes[0]}


def simulate_one(data: dict, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run one configured closed loop; write ``trajectory.nc`` and ``trajectory.png``."""
    from nanoctl.errors import ConfigError

    sc = validate(SimConfig, data)
    if sc.controller not in CONTROLLERS or sc.controller == "optimum":
        raise ConfigError(f"configuration key 'controller' = {sc.controller!r}: must be one of "
                          f"{', '.join(k for k in CONTROLLERS if k != 'optimum')}.")
    met, kept = _run_controller(sc.controller, sc, trials=1, seed=seed, torque_bound=sc.torque_bound)
    traj = trajectory_of(kept[0], seed)
    traj.to_netcdf(out / "trajectory.nc")
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(2, 1)
    ax[0, 0].plot(traj.t, wrap_to_pi(traj["theta"]))
    ax[0, 0].set_ylabel("theta [rad]")
    ax[1, 0].plot(traj.t, traj["F"])
    ax[1, 0].set_ylabel("F [N m]")
    ax[1, 0].set_xlabel("t [s]")
    save_figure(fig, out / "trajectory.png")
    return {"status": traj.status, "message": traj.message, "controller": sc.controller, **met[0]}
