"""The pendulum optimum against an independent NLP solver (CasADi + IPOPT) on the same discretisation.

Oracle: a direct multiple-shooting transcription of the same problem, written here from Eq. (55), paper 5,
independently of ``nanoctl``: 400 samples of 0.05 s, 2 RK4 substeps per sample, theta(0) = pi, Q = R = 0.1,
|F| <= 5 N m, noise-free, cost ``sum_{k<N} Q wrap(theta_k)^2 + R F_k^2 + Q wrap(theta_N)^2``. The wrap is
handled exactly: for a fixed branch ``n_k`` per sample, ``(theta_k - 2 pi n_k)^2 >= wrap(theta_k)^2`` with
equality on the nearest branch, so the solve is repeated with ``n_k`` set to the nearest branch of the
solution until they agree (then the NLP's objective is the wrapped cost of its own trajectory).
"""

import numpy as np
import pytest

casadi = pytest.importorskip("casadi", reason="test-only dependency: pip install casadi")

M, L, G = 1.0 / 3.0, 1.5, 9.8  # Sec. V.A, paper 5
DT, SUB, N, Q, R, FMAX = 0.05, 2, 400, 0.1, 0.1, 5.0


def _f(x, u):
    return casadi.vertcat(x[1], 3.0 / (4.0 * M * L * L) * (u + M * G * L * casadi.sin(x[0])))  # Eq. (55), paper 5


def _step(x, u):
    h = DT / SUB
    for _ in range(SUB):
        k1 = _f(x, u)
        k2 = _f(x + h / 2 * k1, u)
        k3 = _f(x + h / 2 * k2, u)
        k4 = _f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _ipopt(X0, U0):
    """Local NLP optimum near (X0, U0) of the wrapped cost; returns (cost, X, U)."""
    branch = np.round(X0[:, 0] / (2 * np.pi))
    for _ in range(6):
        opti = casadi.Opti()
        X = opti.variable(2, N + 1)
        U = opti.variable(1, N)
        opti.subject_to(X[:, 0] == np.array([np.pi, 0.0]))
        J = 0
        for k in range(N):
            opti.subject_to(X[:, k + 1] == _step(X[:, k], U[k]))
            J += Q * (X[0, k] - 2 * np.pi * branch[k]) ** 2 + R * U[k] ** 2
        J += Q * (X[0, N] - 2 * np.pi * branch[N]) ** 2
        opti.subject_to(opti.bounded(-FMAX, U, FMAX))
        opti.minimize(J)
        opti.set_initial(X, X0.T)
        opti.set_initial(U, U0.reshape(1, -1))
        opti.solver("ipopt", {"print_time": 0}, {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 3000,
                                                 "warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
                                                 "warm_start_mult_bound_push": 1e-9, "mu_init": 1e-6})
        sol = opti.solve()
        Xs, Us = np.array(sol.value(X)).T, np.array(sol.value(U)).ravel()
        new = np.round(Xs[:, 0] / (2 * np.pi))
        tie = np.abs(np.abs(_wrap(Xs[:, 0])) - np.pi) < 1e-6  # exactly at +-pi both branches cost the same
        new[tie] = branch[tie]
        if np.array_equal(new, branch):
            cost = float(Q * np.sum(_wrap(Xs[:-1, 0]) ** 2) + Q * _wrap(Xs[-1, 0]) ** 2 + R * np.sum(Us ** 2))
            return float(sol.value(J)), cost, Xs, Us
        branch, X0, U0 = new, Xs, Us
    raise AssertionError("the branch assignment did not settle")


@pytest.fixture(scope="module")
def ours():
    from nanoctl.experiments.pendulum import Config, _swing_guesses, optimum

    cfg = Config()
    return cfg, optimum(cfg), _swing_guesses(cfg, N, cfg.torque_bound)


@pytest.mark.slow
def test_optimum_is_a_converged_swing_back(ours):
    cfg, opt, _ = ours
    assert opt.converged and opt.X.shape == (N + 1, 2) and np.max(np.abs(opt.U)) <= FMAX + 1e-12
    # it swings back before going up: the wrapped angle changes sign while the pendulum is still low
    th = _wrap(opt.X[:, 0])
    assert np.any(th[:40] > 2.0) and np.any(th[:40] < -2.0)
    assert abs(th[-1]) < 1e-3
    # cheaper than the direct-lift local optimum (63.70, the previous, unwrapped yardstick)
    assert opt.cost < 0.95 * 63.6958


@pytest.mark.slow
@pytest.mark.parametrize("start", ["our_optimum", "energy_pumping_guess"])
def test_optimum_matches_ipopt(ours, start):
    from nanoctl.control.optimum import rollout
    from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics

    cfg, opt, guesses = ours
    if start == "our_optimum":
        X0, U0 = opt.X, opt.U[:, 0]
    else:  # an independent start: IPOPT refines a raw energy-pumping swing-up by itself
        U0 = guesses[1][:, 0]
        X0 = rollout(pendulum_dynamics, PendulumParams().as_array(), np.array([np.pi, 0.0]), DT, SUB, guesses[1])
    J, cost, Xs, Us = _ipopt(X0, U0)
    assert cost == pytest.approx(J, rel=1e-9)  # the objective solved is the wrapped cost
    # within 0.05 % (the tolerance; in practice both agree to about 1e-7)
    assert opt.cost == pytest.approx(cost, rel=5e-4)
    # and IPOPT finds nothing cheaper near ours
    assert cost >= opt.cost * (1 - 5e-4)
