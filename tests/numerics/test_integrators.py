"""RK4 order, the ZOH map against scipy's cont2discrete, and rk4_zoh on a linear system."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from nanoctl._jit import kernel, pure
from nanoctl.numerics.discretize import zoh
from nanoctl.numerics.integrators import rk4_step, rk4_zoh


@kernel
def _oscillator(t, x, u, p):
    # x'' = -w^2 x + u; exact solution with u = 0: x = cos(w t), x' = -w sin(w t)
    out = np.empty(2)
    out[0] = x[1]
    out[1] = -p[0] ** 2 * x[0] + u[0]
    return out


@kernel
def _linear(t, x, u, p):
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([0.0, 1.5])
    return A @ x + B * u[0]


def _error(dt):
    x = np.array([1.0, 0.0])
    p = np.array([2.0])
    n = int(round(2.0 / dt))
    for k in range(n):
        x = rk4_step(_oscillator, k * dt, x, np.zeros(1), p, dt)
    return abs(x[0] - np.cos(2.0 * 2.0))


def test_rk4_is_fourth_order():
    dts = np.array([0.1, 0.05, 0.025, 0.0125])
    errs = np.array([_error(dt) for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.15)  # classical RK4: global error O(dt^4)


def test_zoh_matches_cont2discrete():
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.5]])
    Ad, Bd = zoh(A, B, 0.05)
    Ad2, Bd2, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), 0.05, method="zoh")
    np.testing.assert_allclose(Ad, Ad2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, Bd2, rtol=1e-12, atol=1e-14)


def test_rk4_zoh_converges_to_exact_zoh_map():
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.5]])
    Ad, Bd = zoh(A, B, 0.05)
    x0, u = np.array([0.7, -0.2]), np.array([0.4])
    exact = Ad @ x0 + Bd @ u
    e1 = np.abs(rk4_zoh(_linear, 0.0, x0, u, np.zeros(1), 0.05, 1) - exact).max()
    e5 = np.abs(rk4_zoh(_linear, 0.0, x0, u, np.zeros(1), 0.05, 5) - exact).max()
    assert e1 < 1e-6
    assert e5 < e1 / 100  # 5 substeps: error down by about 5^4 = 625


def test_pure_reference_equals_compiled():
    x0, u = np.array([0.7, -0.2]), np.array([0.4])
    a = rk4_zoh(_linear, 0.0, x0, u, np.zeros(1), 0.05, 3)
    b = pure(rk4_zoh)(pure(_linear), 0.0, x0, u, np.zeros(1), 0.05, 3)
    assert not hasattr(pure(rk4_zoh), "py_func")  # a plain Python function
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
