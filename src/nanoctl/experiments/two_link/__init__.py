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

Controllers: ``state_feedback`` / ``output_feedback`` are **our** design, the
online model-learning critic of :mod:`nanoctl.control.arm_model_learning`
(the arm counterpart of the pendulum's working design, under the same rules:
one trial, no model, no offline phase; known are the control-affine form, T,
the torque bound, Q, R and an input-gain guess a factor 2 low). Paper 5's
scheme runs beside it as printed (``*_as_printed``) and as the previous
working variant (``*_tracking``: filtered error, kv = 300 feedback, residual
gradient critic). The yardstick ``optimum`` is the known-model iLQR optimum
of ``cost_beyond_gravity`` that enters and holds the band by the later of the
two working designs' mean settling times (penalty continuation: the error
weight after that time raised by half decades, each solve warm-started from
the last, until the band holds).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nanoctl.config import validate
from nanoctl.experiments.registry import describe
from nanoctl.experiments.two_link.claims import NEAR_OPTIMAL_RATIO, OBSERVER_TOL, _claims
from nanoctl.experiments.two_link.config import (ABLATION_MODEL_LEARNING, NAME, PRINTED, QUICK, WORKING,
                                                 ArmModelLearningSettings, Config)
from nanoctl.experiments.two_link.figures import notes, tables, write_outputs
from nanoctl.experiments.two_link.yardstick import band_optimum, compare_with_optimum
from nanoctl.experiments.two_link.score import (THEOREMS_DO_NOT_APPLY, gain_conditions, learned_model,
                                                summarize_trials, trial_metrics, velocity_error)
from nanoctl.experiments.two_link.setup import lqr_gain_of, model_learning_config
from nanoctl.experiments.two_link.trials import _run, step_times

TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

__all__ = ["NAME", "TITLE", "PAPER", "PLANTS", "CONTROLLERS", "NEAR_OPTIMAL_RATIO", "OBSERVER_TOL",
           "ABLATION_MODEL_LEARNING", "PRINTED", "QUICK", "WORKING", "ArmModelLearningSettings", "Config", "notes",
           "tables", "write_outputs", "band_optimum", "compare_with_optimum", "THEOREMS_DO_NOT_APPLY",
           "gain_conditions", "learned_model", "summarize_trials", "trial_metrics", "velocity_error", "lqr_gain_of",
           "model_learning_config", "step_times", "run"]


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the controllers and baselines on the same trials; write data and figures; return the summary."""
    names = ["state_feedback", "output_feedback", "state_feedback_tracking", "output_feedback_tracking",
             "state_feedback_as_printed", "output_feedback_as_printed", "pd_gravity", "lqr"]
    rows, kept, tails = {}, {}, {}
    for nm in names:
        met, kp = _run(nm, cfg, seed=seed, progress=progress)
        rows[nm], kept[nm], tails[nm] = summarize_trials(met), kp, [m["tail"] for m in met]
    # Ablation of our design: its critic removed (same trials as the working rows).
    c_off = validate(Config, {**cfg.model_dump(mode="json"),
                              "model_learning": {**cfg.model_learning.model_dump(), "critic_on": False}})
    met_off, kept_off = _run("state_feedback", c_off, seed=seed, progress=progress)
    ablation_rows = {"working": rows["state_feedback"], "critic_off": summarize_trials(met_off)}
    ablation_tails = {"working": tails["state_feedback"], "critic_off": [m["tail"] for m in met_off]}
    ablation = compare_with_optimum(cfg, rows, kept, tails, ablation_rows, ablation_tails, progress=progress)
    gains, caught = gain_conditions(cfg, kept)
    n = int(round(cfg.duration_s / cfg.dt))
    timing = step_times(cfg, n, seed)
    learned = learned_model(kept)
    observer = {nm: velocity_error(kept[nm], cfg.dt) for nm in ("output_feedback", "output_feedback_tracking")}
    kept["state_feedback_critic_off"] = kept_off
    figs = write_outputs(out, kept, seed=seed)
    claims = _claims(cfg, rows, gains, ablation, observer)
    return {"controllers": rows, "ablation": ablation, "learned_model": learned, "observer": observer,
            "gain_conditions": gains,
            "gain_warnings": caught, "timing": timing, "claims": claims, "tables": tables(cfg, rows, ablation),
            "figures": figs, "notes": notes(cfg, rows, timing, learned, caught)}
