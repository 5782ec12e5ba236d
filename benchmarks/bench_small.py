"""Speed of the small-matrix loops (nanoctl.numerics.small) where they carry the work: the iLQR backward pass
and the arm critic's DARE, against references run beside them.

Run: ``make bench`` (pytest-benchmark). References: the backward pass's own source uncompiled
(``nanoctl._jit.pure``), and scipy's ``solve_discrete_are`` for the DARE (the tool a user would reach for; it
solves the same equation by a Schur method). The figures measured are recorded in docs/architecture.md
("Cold and warm runs", sixth pass).
"""

import numpy as np
import pytest
import scipy.linalg as sl

from nanoctl._jit import pure
from nanoctl.control.arm_model_learning import _dare
from nanoctl.control.optimum import _backward_pass


def _pass_args(N=240, n=2, m=1):  # the pendulum's sizes
    rng = np.random.default_rng(0)
    return (rng.standard_normal((N + 1, n)), rng.standard_normal((N, m)), rng.standard_normal((N, m)),
            rng.standard_normal((N, n, n)) * 0.1 + np.eye(n), rng.standard_normal((N, n, m)),
            rng.standard_normal((N, m, n)) * 0.1, np.ones(N + 1), 0.1, 1e-3, np.full(m, 5.0),
            np.empty((N, m)), np.empty((N, m, n)))


@pytest.mark.benchmark(group="ilqr-backward-pass")
@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "pure_reference"])
def test_backward_pass(benchmark, compiled):
    args = _pass_args()
    f = _backward_pass if compiled else pure(_backward_pass)
    f(*args)  # compile outside the timing
    assert benchmark(f, *args)
    assert np.all(np.isfinite(args[-1]))


def _arm_system():
    rng = np.random.default_rng(11)
    dt = 0.01
    B = rng.standard_normal((2, 2)) * 0.05
    A = np.eye(4)
    A[0, 2] = A[1, 3] = dt
    return A, np.vstack([0.5 * dt * B, B])


@pytest.mark.benchmark(group="arm-critic-dare")
def test_dare_doubling_loops(benchmark):
    A, Bv = _arm_system()
    _dare(A, Bv, 3.0, 0.1, 60)
    P = benchmark(_dare, A, Bv, 3.0, 0.1, 60)
    want = sl.solve_discrete_are(A, Bv, np.diag([3.0, 3.0, 0.0, 0.0]), 0.1 * np.eye(2))
    assert np.max(np.abs(P - want)) <= 1e-12 * np.max(np.abs(want))


@pytest.mark.benchmark(group="arm-critic-dare")
def test_dare_scipy_reference(benchmark):
    A, Bv = _arm_system()
    benchmark(sl.solve_discrete_are, A, Bv, np.diag([3.0, 3.0, 0.0, 0.0]), 0.1 * np.eye(2))
