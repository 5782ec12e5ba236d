"""The online model-learning critic (nanoctl.control.model_learning_critic)."""

import numpy as np
import pytest

from nanoctl._jit import pure
from nanoctl.control import model_learning_critic as mlc
from nanoctl.control.optimum import rollout
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics

P = PendulumParams().as_array()
X0 = np.array([np.pi, 0.0])


def _trial(cfg, n=400, seed=0, output_feedback=False, noise=0.02):
    d = np.random.default_rng(seed).uniform(-noise, noise, n)
    return mlc.run_trial(pendulum_dynamics, P, cfg, x0=X0, n_steps=n, dist=d, substeps=2,
                         output_feedback=output_feedback)


def _charged(res):
    th = (res["X"][:, 0] + np.pi) % (2 * np.pi) - np.pi
    return float(0.1 * np.sum(th[:-1] ** 2) + 0.1 * th[-1] ** 2 + 0.1 * np.sum(res["U"] ** 2))


def _true_map_fit():
    """Least-squares fit of the features to the true sample map (RK4, 2 substeps) on random states: the truth."""
    rng = np.random.default_rng(1)
    S, Y = [], []
    for _ in range(600):
        th, om, u = rng.uniform(-np.pi, np.pi), rng.uniform(-5, 5), rng.uniform(-5, 5)
        x1 = rollout(pendulum_dynamics, P, np.array([th, om]), 0.05, 2, np.array([[u]]))[1]
        S.append([np.sin(th), om * np.cos(th), u])
        Y.append([x1[0] - th - 0.05 * om, x1[1] - om])
    return np.linalg.lstsq(np.array(S), np.array(Y), rcond=None)[0]


@pytest.fixture(scope="module")
def sf_run():
    return _trial(mlc.ModelLearningCriticConfig())


def test_learns_the_sample_map_online(sf_run):
    W = sf_run["W"]
    Wt = _true_map_fit()
    # velocity row: T b m g l = 0.05 * 4.9 on sin(theta), T b = 0.05 on u; learned within 3 %
    assert Wt[0, 1] == pytest.approx(0.05 * 4.9, rel=0.01) and Wt[2, 1] == pytest.approx(0.05, rel=0.01)
    assert W[0, 1] == pytest.approx(Wt[0, 1], rel=0.03)
    assert W[2, 1] == pytest.approx(Wt[2, 1], rel=0.03)  # from the prior guess 0.025 (a factor 2 low)
    assert np.median(sf_run["model_error"][100:]) < 0.02  # one-step omega prediction error [rad/s]


def test_swings_up_near_the_optimum_and_balances(sf_run):
    th = (sf_run["X"][:, 0] + np.pi) % (2 * np.pi) - np.pi
    assert not sf_run["diverged"] and np.max(np.abs(th[-40:])) < 0.05
    assert np.max(np.abs(sf_run["U"])) <= 5.0 + 1e-12
    # the optimum of this cost is 58.689 (tests/control/test_optimum_nlp.py); a single trial within 25 %
    assert 58.6 < _charged(sf_run) < 1.25 * 58.689


def test_critic_off_cannot_swing_up():
    res = _trial(mlc.ModelLearningCriticConfig(critic_on=False))
    th = (res["X"][:, 0] + np.pi) % (2 * np.pi) - np.pi
    # the myopic action (next stage cost only) never gets above the horizontal with 5 N m
    assert np.min(np.abs(th)) > np.pi / 2 and res["sweeps"].sum() == 0


def test_output_feedback_estimates_the_velocity():
    res = _trial(mlc.ModelLearningCriticConfig(), output_feedback=True)
    err = res["Xhat"][20:, 1] - res["X"][20:-1, 1]
    assert np.sqrt(np.mean(err**2)) < 0.05 * np.max(np.abs(res["X"][:, 1]))


def test_same_seed_same_run_and_compiled_equals_pure():
    cfg = mlc.ModelLearningCriticConfig(n_theta=8, n_omega=5, max_sweeps=2, eval_sweeps=1)
    a, b = _trial(cfg, n=12), _trial(cfg, n=12)
    assert np.array_equal(a["X"], b["X"]) and np.array_equal(a["V"], b["V"])
    # the same source run by Python, on a tiny grid
    from nanoctl.plants.base import in_place_form

    W = np.zeros((3, 2))
    W[2] = [0.5 * 0.05**2 * 0.5, 0.05 * 0.5]
    G = mlc.critic_tables(cfg)
    outs = []
    for loop in (mlc.mlc_loop, pure(mlc.mlc_loop)):
        arrs = [W.copy(), np.eye(3) * cfg.rls_p0, np.zeros((8, 5)), np.zeros((13, 2)), np.zeros(12),
                np.zeros((12, 2)), np.zeros(12), np.zeros(12)]
        d = np.random.default_rng(0).uniform(-0.02, 0.02, 12)
        loop(pendulum_dynamics, in_place_form(pendulum_dynamics), P, X0.copy(), 2, d, cfg.hyper(), False,
             *arrs[:3], G, *arrs[3:])
        outs.append(arrs)
    for x, y in zip(*outs):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)


def test_grid_nodes_dense_at_the_upright():
    th, om = mlc.critic_grid(mlc.ModelLearningCriticConfig())
    assert th[0] == -np.pi and np.all(np.diff(th) > 0) and th[-1] < np.pi
    assert np.min(np.abs(np.diff(th))) < 0.01 < np.max(np.diff(th))
    assert om[0] == -8.0 and om[-1] == 8.0


@pytest.mark.parametrize("bad, match", [({"dt": 0.0}, "dt"), ({"u_max": np.inf}, "u_max"), ({"gamma": 0.0}, "gamma"),
                                        ({"n_theta": 2}, "n_theta")], ids=["dt", "u_max", "gamma", "grid"])
def test_config_rejects_bad_values(bad, match):
    with pytest.raises(ValueError, match=match):
        mlc.ModelLearningCriticConfig(**bad)


def test_critic_keeps_the_mirror_symmetry_of_the_odd_model(sf_run):
    # node (i, j) mirrors to ((n_theta - i) mod n_theta, n_omega - 1 - j): theta -> -theta, omega -> -omega
    V = sf_run["V"]
    assert np.abs(V).max() > 10.0  # a trained critic, not the zero start
    np.testing.assert_array_equal(V, np.roll(V[::-1, ::-1], 1, axis=0))


def test_half_grid_sweeps_reach_the_bellman_equation_at_every_node():
    """Sweeps over half the grid (mirror copies) converge to V = min_u Q theta^2 + R u^2 + V(x') at ALL nodes."""
    cfg = mlc.ModelLearningCriticConfig(n_theta=20, n_omega=15)
    G = mlc.critic_tables(cfg)
    W = _true_map_fit()
    V, C = np.zeros((20, 15)), np.zeros((20, 15))
    ix, tw, ab = np.zeros((20, 15, 2), dtype=np.int64), np.zeros((20, 15, 2)), np.empty(4)
    for _ in range(400):
        span = mlc._sweep(V, C, ix, tw, G, W, cfg.dt, cfg.u_max, cfg.Q, cfg.R, 1.0, cfg.n_u_sweep, ab)
        for _e in range(8):
            mlc._evaluate(V, C, ix, tw, 1.0)
        if span < 1e-9:
            break
    assert span < 1e-9
    thn, omn = G[0], G[2]
    res = np.zeros_like(V)
    for i, th in enumerate(thn):  # the Bellman equation checked node by node over the full grid
        for j, om in enumerate(omn):
            a = np.array([th + cfg.dt * om + W[0, 0] * np.sin(th) + W[1, 0] * om * np.cos(th),
                          om + W[0, 1] * np.sin(th) + W[1, 1] * om * np.cos(th), W[2, 0], W[2, 1]])
            c = mlc._best_action(V, G, a, cfg.u_max, cfg.R, cfg.Q, 1.0, cfg.n_u_sweep, True)[1]
            res[i, j] = V[i, j] - (cfg.Q * th**2 + c)
    # the value ranges over tens (swing-up costs); the residual is rounding: same minimiser either side
    assert V.max() > 10.0 and np.abs(res).max() < 1e-8
