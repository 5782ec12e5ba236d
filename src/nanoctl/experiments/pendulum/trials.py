"""Running the ``pendulum`` controllers: one controller over the trials (the same noise for all), one trial of our
model-learning critic, and its compute time per sample.
"""

from __future__ import annotations

import numpy as np

from nanoctl.control import model_learning_critic as mlc
from nanoctl.experiments._paper5 import map_trials, run_critic_trial, run_linear_trial
from nanoctl.experiments.pendulum.config import NAME, Config
from nanoctl.experiments.pendulum.score import trial_metrics
from nanoctl.experiments.pendulum.setup import lqr_gain_of, model_learning_config, torque_limit
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics
from nanoctl.sim.noise import UniformNoise


# the model-learning critic's closed loop: its own compiled kernel, outside nanoctl.sim
def run_model_learning_trial(cfg: Config, dist: np.ndarray, n: int, torque_bound: float, *,
                             output_feedback: bool) -> dict:
    """One trial of :mod:`nanoctl.control.model_learning_critic` from theta = pi on the same plant and noise."""
    p = PendulumParams(m=cfg.m, l=cfg.l)
    return mlc.run_trial(pendulum_dynamics, p.as_array(), model_learning_config(cfg, torque_bound),
                         x0=np.array([np.pi, 0.0]), n_steps=n, dist=np.asarray(dist)[:, 0], substeps=cfg.substeps,
                         output_feedback=output_feedback)


def _run_controller(name: str, cfg: Config, *, trials: int, seed: int, torque_bound: float, keep: int = 1,
                    progress=None) -> tuple[list[dict], list[dict]]:
    p = PendulumParams(m=cfg.m, l=cfg.l)
    pa = p.as_array()
    n = int(round(cfg.duration_s / cfg.dt))
    x0 = np.array([np.pi, 0.0])
    u_max = torque_limit(torque_bound)
    Q, R, gamma = cfg.state_feedback.Q, cfg.state_feedback.R, cfg.state_feedback.gamma
    if name == "lqr":
        K = lqr_gain_of(cfg)
    bar = progress.bar(trials, f"{NAME}:{name}") if progress else None

    def one(i, drng, wrng):
        dist = UniformNoise(bound=cfg.noise_bound).sample(drng, n, 1, cfg.dt)
        common = dict(dyn=pendulum_dynamics, p=pa, x0=x0, dt=cfg.dt, substeps=cfg.substeps, n_steps=n, dist=dist,
                      dist_mode=0, u_max=u_max)
        if name == "zero_control":
            res = run_linear_trial(K=np.zeros((1, 2)), wrap=True, **common)
        elif name == "lqr":
            res = run_linear_trial(K=K, wrap=True, **common)
        elif name in ("state_feedback", "output_feedback"):
            res = run_model_learning_trial(cfg, dist, n, torque_bound, output_feedback=name == "output_feedback")
        else:
            printed = name.endswith("as_printed")  # else the previous working variant, "*_tracking"
            crit = cfg.state_feedback_as_printed if printed else cfg.state_feedback
            obs = None
            if name.startswith("output_feedback"):
                obs = cfg.observer_as_printed if printed else cfg.observer
            res = run_critic_trial(wrap=True, critic=crit, observer=obs, weight_rng=wrng, **common)
        return trial_metrics(res, cfg, n, Q, R, gamma), (res if i < keep else None)

    out = map_trials(one, seed, trials, workers=cfg.workers, bar=bar)
    if bar is not None:
        bar.close()
    metrics = [m for m, _ in out]
    kept = [r for _, r in out if r is not None]
    return metrics, kept


def step_times(cfg: Config, n: int, seed: int) -> dict[str, dict[str, float]]:
    """Compute time of the model-learning critic per sample: one trial alone (no other thread), and its first second."""
    import time

    dist0 = UniformNoise(bound=cfg.noise_bound).sample(np.random.default_rng(seed), n, 1, cfg.dt)
    timing = {}
    for name in ("state_feedback", "output_feedback"):
        t0 = time.perf_counter()
        r0 = run_model_learning_trial(cfg, dist0, n, cfg.torque_bound, output_feedback=name == "output_feedback")
        el = time.perf_counter() - t0
        n_first = min(20, n)
        t0 = time.perf_counter()
        run_model_learning_trial(cfg, dist0[:n_first], n_first, cfg.torque_bound,
                                 output_feedback=name == "output_feedback")
        el_first = time.perf_counter() - t0
        timing[name] = {"step_time_ms_mean": 1e3 * el / max(r0["n_done"], 1),
                        "step_time_ms_first_s": 1e3 * el_first / n_first,
                        "sweeps_per_step_max": float(np.max(r0["sweeps"])) if r0["sweeps"].size else 0.0,
                        "sample_time_ms": 1e3 * cfg.dt}
    return timing
