"""Speed of the paper-5 closed loop: compiled kernel vs the same source uncompiled, and the whole experiment.

Run: ``make bench`` (pytest-benchmark). The figures measured are recorded in docs/paper5.md.
"""

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from nanoctl.experiments._paper5 import CriticSettings, run_critic_trial, trial_streams
from nanoctl.experiments.pendulum import WORKING
from nanoctl.experiments.registry import Progress, run_experiment
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics
from nanoctl.sim.noise import UniformNoise

P = PendulumParams().as_array()


def _loop(n_steps, compiled):
    drng, wrng = trial_streams(0, 1)[0]
    dist = UniformNoise(bound=0.02).sample(drng, n_steps, 1, 0.05)
    return run_critic_trial(dyn=pendulum_dynamics, p=P, x0=np.array([np.pi, 0.0]), dt=0.05, substeps=2,
                            n_steps=n_steps, dist=dist, dist_mode=0, u_max=np.array([5.0]), wrap=True,
                            critic=CriticSettings(**WORKING), observer=None, weight_rng=wrng, compiled=compiled)


@pytest.mark.benchmark(group="pendulum-closed-loop")
def test_closed_loop_compiled(benchmark):
    _loop(10, True)  # compile outside the timing
    with threadpool_limits(1):
        res = benchmark(_loop, 20000, True)
    benchmark.extra_info["steps"] = 20000
    assert res["n_done"] == 20000


@pytest.mark.benchmark(group="pendulum-closed-loop")
def test_closed_loop_pure_python_reference(benchmark):
    with threadpool_limits(1):
        res = benchmark.pedantic(_loop, args=(2000, False), rounds=3, iterations=1)
    benchmark.extra_info["steps"] = 2000
    assert res["n_done"] == 2000


@pytest.mark.benchmark(group="pendulum-experiment")
def test_pendulum_experiment_100_trials(benchmark, tmp_path):
    with threadpool_limits(1):
        s = benchmark.pedantic(run_experiment, args=("pendulum", tmp_path),
                               kwargs={"quick": False, "seed": 0, "progress": Progress(quiet=True)}, rounds=1, iterations=1)
    assert s["status"] == "ok"


def _mlc_trial(n_steps, output_feedback):
    from nanoctl.control import model_learning_critic as mlc

    drng, _ = trial_streams(0, 1)[0]
    dist = UniformNoise(bound=0.02).sample(drng, n_steps, 1, 0.05)[:, 0]
    return mlc.run_trial(pendulum_dynamics, P, mlc.ModelLearningCriticConfig(), x0=np.array([np.pi, 0.0]),
                         n_steps=n_steps, dist=dist, substeps=2, output_feedback=output_feedback)


@pytest.mark.benchmark(group="pendulum-model-learning-critic")
@pytest.mark.parametrize("n_steps", [20, 400], ids=["first_second", "whole_trial"])
@pytest.mark.parametrize("output_feedback", [False, True], ids=["state", "output"])
def test_model_learning_critic_trial(benchmark, n_steps, output_feedback):
    """Per-step time = mean / n_steps; the first second holds the most Bellman sweeps per sample."""
    _mlc_trial(5, output_feedback)  # compile outside the timing
    res = benchmark.pedantic(_mlc_trial, args=(n_steps, output_feedback), rounds=3, iterations=1)
    benchmark.extra_info["steps"] = n_steps
    assert res["n_done"] == n_steps


@pytest.mark.benchmark(group="pendulum-model-learning-critic")
def test_model_learning_critic_bellman_sweep(benchmark):
    """One Bellman sweep (greedy action at every node: 7 candidates + parabola) of the 60 x 41 critic."""
    from nanoctl.control import model_learning_critic as mlc

    cfg = mlc.ModelLearningCriticConfig()
    G = mlc.critic_tables(cfg)
    W = np.array([[0.5 * 0.05**2 * 4.9, 0.05 * 4.9], [0.0, 0.0], [0.5 * 0.05**2, 0.05]])  # near the true map
    V, C = np.zeros((cfg.n_theta, cfg.n_omega)), np.zeros((cfg.n_theta, cfg.n_omega))
    ix, tw, ab = np.zeros(V.shape + (2,), dtype=np.int64), np.zeros(V.shape + (2,)), np.empty(4)
    args = (V, C, ix, tw, G, W, cfg.dt, cfg.u_max, cfg.Q, cfg.R, 1.0, cfg.n_u_sweep, ab)
    for _ in range(30):  # a trained critic, as in a trial
        mlc._sweep(*args)
        for _e in range(cfg.eval_sweeps):
            mlc._evaluate(V, C, ix, tw, 1.0)
    benchmark(mlc._sweep, *args)
    assert V.max() > 10.0
