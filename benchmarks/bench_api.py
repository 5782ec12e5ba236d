"""Speed of ``nanoctl.simulate`` with an outside controller: a python-control StateSpace (compiled loop) against
the same control law as a plain Python callable (Python loop around the compiled plant step).

Run: ``make bench`` (pytest-benchmark). Figures are recorded in docs/api.md ("Speed").
"""

import control
import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import nanoctl

PLANT = nanoctl.make_plant("pendulum")
K = np.array([[9.37, 4.22]])
N = 20000
# a disturbance keeps the state away from subnormal numbers, whose arithmetic is several times slower
D = np.random.default_rng(0).uniform(-0.02, 0.02, (N, 1))


def _run(ctrl, n):
    return nanoctl.simulate(PLANT, ctrl, x0=np.array([0.3, 0.0]), n_steps=n, dt=0.05, substeps=2, disturbance=D[:n])


@pytest.mark.benchmark(group="api-pendulum-lqr")
def test_state_space_compiled(benchmark):
    ss = control.ss([], [], [], -K, 0.05)
    _run(ss, 10)  # compile outside the timing
    with threadpool_limits(1):
        tr = benchmark(_run, ss, N)
    benchmark.extra_info["steps"] = N
    assert tr.status == "ok"


@pytest.mark.benchmark(group="api-pendulum-lqr")
def test_callable_python_loop(benchmark):
    with threadpool_limits(1):
        tr = benchmark.pedantic(_run, args=(lambda t, y: -K @ y, 2000), rounds=3, iterations=1)
    benchmark.extra_info["steps"] = 2000
    assert tr.status == "ok"
