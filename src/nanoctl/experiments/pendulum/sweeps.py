"""The torque-bound sweep and the ablations of the ``pendulum`` experiment: the same seeds for every row, and the
main rows' own trials reused where a row would rerun exactly them.
"""

from __future__ import annotations

from typing import Any

from nanoctl.config import validate
from nanoctl.experiments.pendulum.config import ABLATION, ABLATION_MODEL_LEARNING, Config
from nanoctl.experiments.pendulum.score import summarize_trials
from nanoctl.experiments.pendulum.trials import _run_controller


def _same_trials(cfg: Config, mets: dict[str, list[dict]], name: str, c: Config, torque_bound: float,
                 trials: int) -> list[dict] | None:
    """The main rows' first ``trials`` trials when a sweep or ablation row would rerun exactly them.

    Trial i's generators depend on (seed, i) only (``map_trials``), so the first ``trials`` trials of a
    main row *are* that row's trials at the same seed, configuration and bound: not run twice.
    """
    if name in mets and c == cfg and torque_bound == cfg.torque_bound and trials <= cfg.trials:
        return mets[name][:trials]
    return None


def torque_sweep(cfg: Config, mets: dict[str, list[dict]], seed: int) -> dict[float, dict[str, int]]:
    """Successes of ``sweep_trials`` trials of each controller against the torque bound (``torque_sweep``)."""
    sweep: dict[float, dict[str, int]] = {}
    for b in cfg.torque_sweep:
        sweep[b] = {}
        for name in ("state_feedback", "output_feedback", "state_feedback_tracking", "state_feedback_as_printed",
                     "lqr"):
            c = cfg
            if name == "state_feedback_as_printed":
                c = validate(Config, {**cfg.model_dump(mode="json"),
                                      "state_feedback_as_printed": {**cfg.state_feedback_as_printed.model_dump(), "bounded": True}})
            met = _same_trials(cfg, mets, name, c, b, cfg.sweep_trials)
            if met is None:
                met, _ = _run_controller(name, c, trials=cfg.sweep_trials, seed=seed, torque_bound=b, keep=0)
            sweep[b][name] = int(sum(m["success"] for m in met))
    return sweep


def ablations(cfg: Config, mets: dict[str, list[dict]], seed: int, opt) -> tuple[dict, dict]:
    """The ablation of the working design (with its cost ratio to the optimum ``opt``) and of the previous variant."""
    def ablate(controller: str, section: str, changes) -> dict[str, dict[str, Any]]:
        """Each change of the settings ``section`` in turn, for ``controller`` (the same seeds for every row)."""
        rows = {}
        for label, change in changes:
            c = validate(Config, {**cfg.model_dump(mode="json"),
                                  section: {**getattr(cfg, section).model_dump(), **change}})
            met = _same_trials(cfg, mets, controller, c, cfg.torque_bound, cfg.sweep_trials)
            if met is None:
                met, _ = _run_controller(controller, c, trials=cfg.sweep_trials, seed=seed,
                                         torque_bound=cfg.torque_bound, keep=0)
            row = summarize_trials(controller, met)
            rows[label] = {"change": change, "successes": row["successes"], "diverged": row["diverged"],
                           "cost_total": row["cost_total"]}
        return rows

    # Ablation of the working (model-learning) design: its critic removed, its model learning removed.
    ablation = ablate("state_feedback", "model_learning", ABLATION_MODEL_LEARNING)
    for row in ablation.values():
        row["cost_ratio_to_optimum"] = (row["cost_total"] / opt.cost if row["cost_total"] is not None
                                        and opt.converged else None)
    # Ablation of the previous working variant: one departure from the paper undone at a time.
    ablation_tracking = ablate("state_feedback_tracking", "state_feedback", ABLATION)
    return ablation, ablation_tracking
