"""The arm's band-constrained optimum (iLQR, ``nanoctl.control.optimum``) against CasADi + IPOPT.

Oracle: a direct multiple-shooting transcription written here from Eq. (56), paper 5 (point masses,
Table 2), independently of ``nanoctl``, on the discretisation the two_link experiment uses (1 ms samples, one
RK4 step each, zero-order hold) but a shorter horizon so the NLP stays small: 0.3 s from q1 = q2 = 10 deg,
|tau_i| <= 100 N m, cost ``sum_{k<N} Q w_k |q_k|^2 + R |tau_k - G(q_k)|^2 + Q w_N |q_N|^2`` with Q = 1, R = 2
(Table 2) and the penalty form of the settling band: ``w_k = 1e4`` from 0.2 s on, 1 before.
"""

import numpy as np
import pytest

casadi = pytest.importorskip("casadi", reason="test-only dependency: pip install casadi")

M1, M2, A1, A2, GRAV = 0.8, 2.3, 1.0, 1.0, 9.8  # Table 2, paper 5
DT, N, Q, R, TMAX = 1e-3, 300, 1.0, 2.0, 100.0
K_S, W_BAND = 200, 1e4
X0 = np.array([np.deg2rad(10.0), np.deg2rad(10.0), 0.0, 0.0])


def _gravity(q1, q2):
    al, et = (M1 + M2) * A1 * A1, M2 * A1 * A2
    return casadi.vertcat(al * GRAV / A1 * casadi.cos(q1) + et * GRAV / A1 * casadi.cos(q1 + q2),
                          et * GRAV / A1 * casadi.cos(q1 + q2))  # Eq. (56), paper 5


def _f(x, u):
    al, be, et = (M1 + M2) * A1 * A1, M2 * A2 * A2, M2 * A1 * A2
    c2, s2 = casadi.cos(x[1]), casadi.sin(x[1])
    Mq = casadi.vertcat(casadi.horzcat(al + be + 2 * et * c2, be + et * c2), casadi.horzcat(be + et * c2, be))
    V = casadi.vertcat(-et * (2 * x[2] * x[3] + x[3] ** 2) * s2, et * x[2] ** 2 * s2)
    ddq = casadi.solve(Mq, u - V - _gravity(x[0], x[1]))  # Eq. (56): M q'' + V + G = tau
    return casadi.vertcat(x[2], x[3], ddq)


def _step(x, u):
    k1 = _f(x, u)
    k2 = _f(x + DT / 2 * k1, u)
    k3 = _f(x + DT / 2 * k2, u)
    k4 = _f(x + DT * k3, u)
    return x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _weights():
    w = np.ones(N + 1)
    w[K_S:] = W_BAND
    return w


def _ipopt(X0s, U0s):
    w = _weights()
    opti = casadi.Opti()
    X = opti.variable(4, N + 1)
    U = opti.variable(2, N)
    opti.subject_to(X[:, 0] == X0)
    J = 0
    for k in range(N):
        opti.subject_to(X[:, k + 1] == _step(X[:, k], U[:, k]))
        J += Q * w[k] * casadi.sumsqr(X[0:2, k]) + R * casadi.sumsqr(U[:, k] - _gravity(X[0, k], X[1, k]))
    J += Q * w[N] * casadi.sumsqr(X[0:2, N])
    opti.subject_to(opti.bounded(-TMAX, U, TMAX))
    opti.minimize(J)
    opti.set_initial(X, X0s.T)
    opti.set_initial(U, U0s.T)
    opti.solver("ipopt", {"print_time": 0}, {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 500})
    sol = opti.solve()
    return float(sol.value(J)), np.array(sol.value(X)).T


@pytest.mark.slow
def test_band_optimum_matches_ipopt():
    from nanoctl.control.optimum import ilqr, rollout
    from nanoctl.plants.two_link import TwoLinkParams, two_link_dynamics, two_link_gravity_of_state

    p = TwoLinkParams().as_array()
    U0 = np.tile(two_link_gravity_of_state(X0, p), (N, 1))  # hold the start against gravity
    opt = ilqr(two_link_dynamics, p, X0, dt=DT, substeps=1, n_steps=N, Q=Q, R=R, u_max=np.full(2, TMAX),
               uref_fn=two_link_gravity_of_state, initial_guesses=[U0], q_weights=_weights(), max_iter=200)
    assert opt.converged
    # IPOPT from an independent start (the gravity-holding rollout, not our optimum)
    J, Xs = _ipopt(rollout(two_link_dynamics, p, X0, DT, 1, U0), U0)
    # measured: 53613.2650058 both, relative difference 1e-14, trajectories 1e-8 rad apart
    assert opt.cost == pytest.approx(J, rel=1e-6)  # the same optimum of the same cost
    assert J >= opt.cost * (1 - 1e-6)  # and IPOPT finds nothing cheaper
    assert np.max(np.abs(opt.X[:, :2] - Xs[:, :2])) < 1e-5  # [rad], the same trajectory
