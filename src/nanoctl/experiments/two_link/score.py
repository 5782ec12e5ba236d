"""Scoring of ``two_link`` trials: settling, final error and the costs (2)-(3), paper 5, of a trial, their means over
the trials, the observer's velocity error, the gain conditions of Theorems 1-2, paper 5, and what our design learned.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from nanoctl.experiments._paper5 import settle_index, summarize_costs, theorem_conditions
from nanoctl.experiments.two_link.config import Config
from nanoctl.plants.two_link import TwoLinkParams, two_link_dynamics, two_link_gravity
from nanoctl.sim.cost import discounted_cost


def trial_metrics(res: dict, cfg: Config, p: np.ndarray, gamma: float, Q: float, R: float) -> dict[str, Any]:
    """Settling, final error, costs; ``tail[j]`` = sum over k >= j of Q |q_k|^2 (for the band-penalised cost)."""
    if res["diverged"]:
        return {"settling_time_s": None, "final_error_deg": None, "cost": np.inf, "cost_beyond_gravity": np.inf,
                "tail": None}
    X, U = res["X"], res["U"]
    q = X[:, :2]
    G = np.array([two_link_gravity(x[:2], p) for x in X])
    r = Q * np.sum(q[:-1] ** 2, axis=1) + R * np.sum(U**2, axis=1)
    rb = Q * np.sum(q[:-1] ** 2, axis=1) + R * np.sum((U - G[:-1]) ** 2, axis=1)
    k = settle_index(np.rad2deg(q), cfg.settle_band_deg)
    tail = np.cumsum((Q * np.sum(q**2, axis=1))[::-1])[::-1]
    return {"settling_time_s": None if k is None else k * cfg.dt, "final_error_deg": float(np.rad2deg(np.max(np.abs(q[-1])))),
            "cost": discounted_cost(r, gamma), "cost_beyond_gravity": float(np.sum(rb) + Q * np.sum(q[-1] ** 2)),
            "tail": tail}


def summarize_trials(met: list[dict]) -> dict[str, Any]:
    st = [m["settling_time_s"] for m in met if m["settling_time_s"] is not None]
    fe = [m["final_error_deg"] for m in met if m["final_error_deg"] is not None]
    c = summarize_costs([m["cost"] for m in met])
    cb = summarize_costs([m["cost_beyond_gravity"] for m in met])
    return {"trials": len(met), "settled": len(st), "settling_time_s": float(np.mean(st)) if st else None,
            "settling_time_s_worst": float(np.max(st)) if len(st) == len(met) else None,
            "final_error_deg": float(np.mean(fe)) if fe else None, "final_error_deg_worst": float(np.max(fe)) if fe else None,
            "cost": c["mean"], "cost_beyond_gravity": cb["mean"], "diverged": c["n_diverged"]}
#: Why Theorems 1-2 of paper 5 say nothing about our design (summary["gain_conditions"]["state_feedback"]).
THEOREMS_DO_NOT_APPLY = ("the model-learning critic has no action NN tuned by Eq. (28) and no critic tuned by "
                         "Eq. (24): Theorems 1-2 of paper 5 (conditions (32)-(35), (53)-(54)) say nothing about it; "
                         "its critic is the Riccati recursion through a model learned by recursive least squares")


def velocity_error(res: dict, dt: float) -> dict[str, Any]:
    """RMS of the velocity estimate's error after the first 0.1 s (trial 0), absolute and over the peak |q'|."""
    if res["diverged"] or "Xhat" not in res:
        return {"velocity_error_rms_rad_s": None, "velocity_error_relative": None}
    k0 = min(int(round(0.1 / dt)), res["Xhat"].shape[0] - 1)
    e = res["Xhat"][k0:, 2:] - res["X"][k0:-1, 2:]
    rms = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    peak = float(np.max(np.abs(res["X"][:, 2:])))
    return {"velocity_error_rms_rad_s": rms, "velocity_error_relative": rms / peak if peak > 0 else None}


def gain_conditions(cfg: Config, kept: dict) -> tuple[dict[str, Any], list[str]]:
    """Conditions (32)-(35), (53)-(54) of Theorems 1-2, paper 5, along trial 0 of paper 5's scheme, and the warnings
    they raised (our design: why they do not apply)."""
    p = TwoLinkParams().as_array()
    # Gain conditions along trial 0 (paper 5's scheme only: Theorems 1-2 say nothing about our design)
    gains: dict[str, Any] = {"state_feedback": {"applies": False, "reason": THEOREMS_DO_NOT_APPLY}}
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as wl:
        warnings.simplefilter("always")
        for nm, key in (("state_feedback_tracking", "state_feedback"),
                        ("state_feedback_as_printed", "state_feedback_as_printed")):
            X = kept[nm]["X"]
            gains[nm] = theorem_conditions(two_link_dynamics, p, X[np.all(np.isfinite(X), axis=1)][::100], cfg, nm, key)
        caught = [str(w.message) for w in wl]
    return gains, caught


def learned_model(kept: dict) -> dict[str, Any]:
    """What our design learned on trial 0: the error of its gravity estimate, and how often its critic was recomputed."""
    p = TwoLinkParams().as_array()
    learned = {}
    for nm in ("state_feedback", "output_feedback"):
        r = kept[nm]
        G = np.array([two_link_gravity(x[:2], p) for x in r["Xhat"]])
        err = np.max(np.abs(r["G_hat"] - G), axis=1)
        k10 = min(10, err.shape[0] - 1)
        learned[nm] = {"gravity_error_N_m_at_10_ms": float(err[k10]),
                       "gravity_error_N_m_max_after_10_ms": float(np.max(err[k10:])),
                       "gravity_error_N_m_final": float(err[-1]),
                       "critic_recomputations": int(np.sum(r["replans"]))}
    return learned
