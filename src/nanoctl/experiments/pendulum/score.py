"""Scoring of ``pendulum`` trials: success, settling and the costs (2)-(3), paper 5, of a trial, their means over
the trials, the observer's velocity error and the gain conditions of Theorems 1-2, paper 5.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from nanoctl.experiments._paper5 import settle_index, summarize_costs, theorem_conditions
from nanoctl.experiments.pendulum.config import Config
from nanoctl.experiments.pendulum.setup import wrap_to_pi
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics
from nanoctl.sim.cost import discounted_cost


def trial_metrics(res: dict, cfg: Config, n_steps: int, Q: float, R: float, gamma: float) -> dict[str, Any]:
    th = wrap_to_pi(res["X"][:, 0])
    U = res["U"][:, 0]
    if res["diverged"]:
        return {"success": False, "settle_time_s": None, "cost": math.inf, "cost_total": math.inf, "diverged": True}
    r = Q * th[:-1] ** 2 + R * U**2
    k = settle_index(th, cfg.success_tol_rad)
    hold = int(round(cfg.hold_s / cfg.dt))
    ok = k is not None and k <= n_steps - hold
    return {"success": bool(ok), "settle_time_s": (k * cfg.dt if ok else None), "cost": discounted_cost(r, gamma),
            "cost_total": float(np.sum(r) + Q * th[-1] ** 2), "diverged": False}


def summarize_trials(name: str, metrics: list[dict]) -> dict[str, Any]:
    c = summarize_costs([m["cost"] for m in metrics])
    ct = summarize_costs([m["cost_total"] for m in metrics])
    st = [m["settle_time_s"] for m in metrics if m["settle_time_s"] is not None]
    return {"trials": len(metrics), "successes": int(sum(m["success"] for m in metrics)),
            "diverged": int(sum(m["diverged"] for m in metrics)),
            "cost": c["mean"], "cost_worst": c["worst"], "cost_total": ct["mean"], "cost_total_std": ct["std"],
            "settle_time_s_mean": float(np.mean(st)) if st else None}


def velocity_error(res: dict, dt: float, skip_s: float = 1.0) -> tuple[float | None, float | None]:
    """RMS of the velocity estimate's error after ``skip_s`` and that RMS relative to the peak |velocity|."""
    if "Xhat" not in res or res["diverged"]:
        return None, None
    n = res["U"].shape[0]
    k0 = min(int(round(skip_s / dt)), n - 1)
    err = res["Xhat"][k0:n, 1] - res["X"][k0:n, 1]
    rms = float(np.sqrt(np.mean(err**2)))
    return rms, rms / max(float(np.max(np.abs(res["X"][:n, 1]))), 1e-12)


def gain_conditions(cfg: Config, kept: dict[str, dict]) -> tuple[dict[str, Any], list[str]]:
    """Conditions of Theorems 1 and 2, paper 5, for paper 5's scheme along trial 0, and the warnings they raised."""
    p = PendulumParams(m=cfg.m, l=cfg.l)
    gains: dict[str, Any] = {"state_feedback": {
        "applies": False,
        "reason": "the model-learning critic has no action NN tuned by Eq. (28) and no critic tuned by Eq. (24): "
                  "Theorems 1-2 of paper 5 (conditions (32)-(35), (53)-(54)) say nothing about it; its critic is "
                  "trained by Bellman sweeps through a model learned by recursive least squares"}}
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as wlist:
        warnings.simplefilter("always")
        for name, key in (("state_feedback_tracking", "state_feedback"),
                          ("state_feedback_as_printed", "state_feedback_as_printed")):
            X = kept[name]["X"][: max(2, kept[name]["X"].shape[0] - 1)]
            X = X[np.all(np.isfinite(X), axis=1) & (np.max(np.abs(X), axis=1) < 1e3)]
            gains[name] = theorem_conditions(pendulum_dynamics, p.as_array(), X[::5] if X.shape[0] > 5 else X, cfg,
                                             name, key)
        caught = [str(w.message) for w in wlist]
    return gains, caught
