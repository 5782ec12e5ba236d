"""Running the ``two_link`` controllers: one controller over the trials (the same disturbance for all), and the
compute time of our design per sample.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from nanoctl.control import arm_model_learning as aml
from nanoctl.control.linear import pd_gain
from nanoctl.experiments._paper5 import map_trials, run_critic_trial, run_linear_trial
from nanoctl.experiments.two_link.config import NAME, Config
from nanoctl.experiments.two_link.score import trial_metrics
from nanoctl.experiments.two_link.setup import lqr_gain_of, model_learning_config
from nanoctl.plants.two_link import TwoLinkParams, two_link_dynamics, two_link_gravity_of_state
from nanoctl.sim.noise import UniformNoise


def _run(name: str, cfg: Config, *, seed: int, progress=None) -> tuple[list[dict], dict]:
    par = TwoLinkParams()
    p = par.as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    u_max = np.full(2, cfg.torque_bound)
    s = cfg.state_feedback
    if name == "lqr":
        K = lqr_gain_of(cfg)
    mlc = model_learning_config(cfg)
    bar = progress.bar(cfg.trials, f"{NAME}:{name}") if progress else None

    def one(i, drng, wrng):
        dist = UniformNoise(bound=cfg.disturbance_bound).sample(drng, n, 2, cfg.dt)
        common = dict(dyn=two_link_dynamics, p=p, x0=x0, dt=cfg.dt, substeps=cfg.substeps, n_steps=n, dist=dist,
                      dist_mode=1, u_max=u_max)
        if name == "pd_gravity":
            res = run_linear_trial(K=pd_gain(cfg.pd_kp, cfg.pd_kd, 2), wrap=False,
                                   uref_fn=two_link_gravity_of_state, **common)
        elif name == "lqr":
            res = run_linear_trial(K=K, wrap=False, uref_fn=two_link_gravity_of_state, **common)
        elif name in ("state_feedback", "output_feedback"):
            res = aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=n, dist=dist, substeps=cfg.substeps,
                                output_feedback=name == "output_feedback")
        else:
            printed = name.endswith("as_printed")  # else the previous working variant, "*_tracking"
            crit = cfg.state_feedback_as_printed if printed else cfg.state_feedback
            obs = (cfg.observer_as_printed if printed else cfg.observer) if name.startswith("output") else None
            res = run_critic_trial(wrap=False, critic=crit, observer=obs, weight_rng=wrng, **common)
        return trial_metrics(res, cfg, p, s.gamma, s.Q, s.R), (res if i == 0 else None)

    res_all = map_trials(one, seed, cfg.trials, workers=cfg.workers, bar=bar)
    if bar is not None:
        bar.close()
    out = [m for m, _ in res_all]
    kept = res_all[0][1]
    return out, kept


def step_times(cfg: Config, n: int, seed: int) -> dict[str, Any]:
    """Compute time of our design per sample: one trial alone, and the worst step (the first: critic from scratch)."""
    p = TwoLinkParams().as_array()
    x0 = np.array([np.deg2rad(cfg.q0_deg), np.deg2rad(cfg.q0_deg), 0.0, 0.0])
    dist = UniformNoise(bound=cfg.disturbance_bound).sample(np.random.default_rng(seed), n, 2, cfg.dt)
    mlc = model_learning_config(cfg)
    out = {}
    for name in ("state_feedback", "output_feedback"):
        kw = dict(substeps=cfg.substeps, output_feedback=name == "output_feedback")
        aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=2, dist=dist[:2], **kw)  # compiled before timing
        t0 = time.perf_counter()
        r = aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=n, dist=dist, **kw)
        el = time.perf_counter() - t0
        el1 = np.inf
        for _ in range(5):  # the first sample computes the critic from scratch: the slowest; best of 5
            t0 = time.perf_counter()
            aml.run_trial(two_link_dynamics, p, mlc, x0=x0, n_steps=1, dist=dist[:1], **kw)
            el1 = min(el1, time.perf_counter() - t0)
        out[name] = {"step_time_ms_mean": 1e3 * el / max(r["n_done"], 1), "step_time_ms_first": 1e3 * el1}
    return out
