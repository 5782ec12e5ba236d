"""Gain conditions of Theorems 1-2 (paper 5), the iLQR optimum against Riccati, the LQR wrapper."""

import warnings

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from nanoctl._jit import kernel
from nanoctl.control.gain_check import GainConditionWarning, check_theorem1, check_theorem2
from nanoctl.control.linear import lqr_gain
from nanoctl.control.optimum import ilqr
from nanoctl.sim.discretize import zoh


def test_table1_gamma_violates_35_and_warns():
    with pytest.warns(GainConditionWarning, match=r"Eq\. \(35\).*gamma = 0.5"):
        conds = check_theorem1(alpha_a=0.1, alpha_c=0.01, gamma=0.5, l1=0.1, n_a=10, n_c=10, g_min=0.02, g_max=0.03)
    by = {c["equation"]: c["holds"] for c in conds}
    assert by == {"Eq. (32)": True, "Eq. (33)": True, "Eq. (34)": True, "Eq. (35)": False}


def test_table1_observer_gain_violates_53():
    # alpha_o |phi_o|^2 <= 0.8 * 5 = 4 > 1
    with pytest.warns(GainConditionWarning, match=r"Eq\. \(53\)"):
        conds = check_theorem2(alpha_o=0.8, n_o=5, gamma=0.6, alpha_a=0.1, alpha_c=0.01, l1=0.1, n_a=10, n_c=10,
                               g_min=0.02, g_max=0.03)
    c53 = next(c for c in conds if c["equation"] == "Eq. (53)")
    assert c53["value"] == pytest.approx(4.0) and not c53["holds"]


def test_compliant_configuration_is_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        conds = check_theorem1(alpha_a=0.01, alpha_c=0.01, gamma=0.8, l1=0.1, n_a=10, n_c=10, g_min=0.5, g_max=1.0)
    assert all(c["holds"] for c in conds)


@kernel
def _double_integrator(t, x, u, p):
    out = np.empty(2)
    out[0] = x[1]
    out[1] = u[0]
    return out


def test_ilqr_matches_finite_horizon_riccati():
    # Unconstrained LQ problem: the optimum cost is x0^T P_0 x0 from the backward Riccati recursion.
    dt, N, Q, R = 0.1, 60, 1.0, 0.5
    Ad, Bd = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), dt)
    Qx = np.diag([Q, 0.0])
    P = Qx.copy()
    for _ in range(N):
        K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
        P = Qx + Ad.T @ P @ (Ad - Bd @ K)
    x0 = np.array([1.0, 0.5])
    res = ilqr(_double_integrator, np.zeros(1), x0, dt=dt, substeps=4, n_steps=N, Q=Q, R=R, u_max=np.array([np.inf]))
    assert res.cost == pytest.approx(x0 @ P @ x0, rel=1e-6)  # RK4 is exact here up to rounding


def test_ilqr_respects_bound():
    res = ilqr(_double_integrator, np.zeros(1), np.array([5.0, 0.0]), dt=0.1, substeps=2, n_steps=80, Q=1.0, R=0.01,
               u_max=np.array([0.5]))
    assert np.max(np.abs(res.U)) <= 0.5 + 1e-12
    assert np.isclose(np.max(np.abs(res.U)), 0.5)  # the bound is active for a far start


def test_lqr_gain_matches_dare():
    A = np.array([[0.0, 1.0], [4.9, 0.0]])
    B = np.array([[0.0], [1.0]])
    K = lqr_gain(A, B, 0.05, np.diag([0.1, 0.0]), np.array([[0.1]]))
    Ad, Bd = zoh(A, B, 0.05)
    P = solve_discrete_are(Ad, Bd, np.diag([0.1, 0.0]), np.array([[0.1]]))
    K2 = np.linalg.solve(0.1 + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    np.testing.assert_allclose(K, K2, rtol=1e-8)
    assert np.all(np.abs(np.linalg.eigvals(Ad - Bd @ K)) < 1)


def test_input_gain_range_same_with_the_bound_integrator():
    # the experiments pass rk4_zoh_of(dyn) (the plant step's compiled copy) instead of rk4_zoh(dyn, ...): the
    # same RK4 arithmetic, so the range must agree to the last bit; and for the pendulum, Eq. (55), paper 5,
    # g = d(theta + lam omega)/dF ~ lam * dt * 3 / (4 m l^2) > 0 at small dt
    import numpy as np

    from nanoctl.control.gain_check import input_gain_range
    from nanoctl.numerics.integrators import rk4_zoh_of
    from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics

    p = PendulumParams().as_array()
    X = np.array([[0.1, 0.0], [2.0, -1.0], [np.pi, 0.5]])
    kw = dict(dt=0.05, substeps=2, mapping="filtered", lam=0.5)
    a = input_gain_range(pendulum_dynamics, p, X, **kw)
    b = input_gain_range(pendulum_dynamics, p, X, integrator=rk4_zoh_of(pendulum_dynamics), **kw)
    assert a == b
    assert 0 < a[0] <= a[1]
