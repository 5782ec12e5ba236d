"""Speed of the arm's model-learning critic (nanoctl.control.arm_model_learning): per sample against the 1 ms T.

Run: ``make bench`` (pytest-benchmark). Per-step time = mean / n_steps; the first sample is the slowest (the
critic computed from scratch: the stationary Riccati solution and the recursion back from the settling step).
The figures measured are recorded in docs/two_link.md.
"""

import numpy as np
import pytest

from nanoctl.experiments._paper5 import trial_streams
from nanoctl.experiments.two_link import Config, model_learning_config
from nanoctl.plants.two_link import TwoLinkParams, two_link_dynamics
from nanoctl.sim.noise import UniformNoise

P = TwoLinkParams().as_array()
X0 = np.array([np.deg2rad(10.0), np.deg2rad(10.0), 0.0, 0.0])


def _trial(n_steps, output_feedback):
    from nanoctl.control import arm_model_learning as aml

    drng, _ = trial_streams(0, 1)[0]
    dist = UniformNoise(bound=0.1).sample(drng, n_steps, 2, 1e-3)
    return aml.run_trial(two_link_dynamics, P, model_learning_config(Config()), x0=X0, n_steps=n_steps, dist=dist,
                         substeps=1, output_feedback=output_feedback)


CASES = [(n, of) for of in (False, True) for n in (1, 3000)]


@pytest.mark.benchmark(group="arm-model-learning-critic")
@pytest.mark.parametrize(("n_steps", "output_feedback"), CASES,
                         ids=[f"{'output' if of else 'state'}-{'first_sample' if n == 1 else 'whole_trial'}"
                              for n, of in CASES])
def test_arm_model_learning_trial(benchmark, n_steps, output_feedback):
    """Per-step time = mean / n_steps (the first sample alone: the slowest)."""
    _trial(2, output_feedback)  # compile outside the timing
    res = benchmark.pedantic(_trial, args=(n_steps, output_feedback), rounds=5, iterations=1)
    assert res["n_done"] == n_steps
