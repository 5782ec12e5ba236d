"""The arm's online model-learning critic (nanoctl.control.arm_model_learning)."""

import numba
import numpy as np
import pytest
import scipy.linalg

from nanoctl.control import arm_model_learning as aml
from nanoctl.plants.two_link import (
    TwoLinkParams,
    two_link_dynamics,
    two_link_gravity,
    two_link_mass,
)

P_ARM = TwoLinkParams().as_array()
X0 = np.array([np.deg2rad(10.0), np.deg2rad(10.0), 0.0, 0.0])
# A plant that is exactly affine in the model's features: q'' = Bm (tau - g0 - Kq q), constants below.
BM = np.array([[1.2, -2.4], [-2.4, 5.2]])  # [rad/s^2 per N m], like M(q0)^-1 of the arm
G0 = np.array([40.0, 15.0])  # [N m]
KQ = np.array([[-12.0, -6.0], [-6.0, -6.0]])  # [N m / rad]


@numba.njit(cache=False)
def _affine_plant(t, x, u, p):
    """``q'' = Bm (tau - g0 - Kq q)`` with Bm, g0, Kq packed in p = [Bm (4), g0 (2), Kq (4)]."""
    r0 = u[0] - p[4] - p[6] * x[0] - p[7] * x[1]
    r1 = u[1] - p[5] - p[8] * x[0] - p[9] * x[1]
    out = np.empty(4)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = p[0] * r0 + p[1] * r1
    out[3] = p[2] * r0 + p[3] * r1
    return out


P_AFF = np.concatenate([BM.ravel(), G0, KQ.ravel()])


def _cfg(**kw):
    g = 0.5 * np.linalg.inv(two_link_mass(X0[:2], P_ARM))  # the guess: a factor 2 low
    return aml.ArmModelLearningConfig(input_gain_guess=tuple(g.ravel()), **kw)


def _trial(dyn, p, cfg, n=1500, seed=0, output_feedback=False, bound=0.1):
    d = np.random.default_rng(seed).uniform(-bound, bound, (n, 2))
    return aml.run_trial(dyn, p, cfg, x0=X0, n_steps=n, dist=d, substeps=1, output_feedback=output_feedback)


@pytest.mark.parametrize("output_feedback", [False, True], ids=["state", "output"])
def test_learned_model_converges_to_the_true_map_on_an_affine_plant(output_feedback):
    # constructed truth: the plant is affine in [1, q, tau], so the learned input gain must approach the
    # discrete map's T Bm and the learned gravity the torque g0 + Kq q that holds the plant still
    cfg = _cfg(settle_time=0.5)
    r = _trial(_affine_plant, P_AFF, cfg, n=1500, output_feedback=output_feedback, bound=0.1)
    assert not r["diverged"]
    W = r["W"]
    B = W[3:5].T / cfg.u_max
    # the RK4 map over 1 ms adds O(T^3) terms (relative 1e-5 here); the rest is what closed-loop data pin
    # down: the input gain within 10 % entry by entry (the guess was 50 % off; the hold excites it little) ...
    np.testing.assert_allclose(B, 1e-3 * BM, rtol=0.10)
    q = r["Xhat"][-1, :2]
    # ... the gravity within 0.15 N m of 40 N m (the +-2 N m disturbance over the ~1000-sample memory of the
    # forgetting leaves ~0.05 N m of noise) ...
    np.testing.assert_allclose(r["G_hat"][-1], G0 + KQ @ q, atol=0.15)
    # ... and the one-step prediction of q' over the last 0.5 s within 0.1 % of the increment gravity alone
    # would cause, |T Bm g0| = 0.018 rad/s (measured: 0.05 %)
    X, U = r["X"], r["U"]
    k = np.arange(1000, 1500)
    acc = (BM @ (U[k] - G0 - X[k, :2] @ KQ.T).T).T  # q'' under the held torque at the start of each sample
    phi = np.column_stack([np.ones(k.size), X[k, :2], U[k] / cfg.u_max])
    pred = phi @ W
    true = 1e-3 * acc  # the noise-free increment T q'' (the change of q'' within 1 ms adds ~1e-6 rad/s)
    assert np.max(np.abs(pred - true)) < 1e-3 * np.max(np.abs(1e-3 * BM @ G0))
    # and it did its job: within the 0.2 deg band after the settling goal
    assert np.rad2deg(np.max(np.abs(r["X"][1200:, :2]))) < 0.2  # (the goal 0.5 s is met late, as on the arm)


def test_gravity_is_learned_in_two_samples_on_the_arm():
    r = _trial(two_link_dynamics, P_ARM, _cfg(), n=50)
    G = np.array([two_link_gravity(x[:2], P_ARM) for x in r["Xhat"]])
    err = np.max(np.abs(r["G_hat"] - G), axis=1)
    assert err[0] == pytest.approx(np.max(G[0]))  # nothing known before the first sample
    # after one sample the drift is known but the input gain is still the guess (a factor 2 low): G_hat = 2 G
    np.testing.assert_allclose(r["G_hat"][1], 2 * G[1], rtol=0.02)
    # the second sample fixes the gain along G: within 3 % of the 51 N m from then on, 1.4 % after 6 ms
    assert np.max(err[2:]) < 1.5 and np.max(err[6:]) < 0.7
    assert np.all(r["U"][0] == 0.0)


def test_critic_solves_the_riccati_equation():
    # the stationary critic P_hold against scipy's DARE on the same learned linear map
    B = 1e-3 * np.linalg.inv(two_link_mass(X0[:2], P_ARM))
    A = np.zeros((4, 4))
    Bv = np.zeros((4, 2))
    aml._system(B, 1e-3, A, Bv)
    Qh = np.diag([1e4, 1e4, 0.0, 0.0])
    want = scipy.linalg.solve_discrete_are(A, Bv, Qh, 2.0 * np.eye(2))
    got = aml._dare(A, Bv, 1e4, 2.0, 60)
    np.testing.assert_allclose(got, want, rtol=1e-7)
    # the greedy gain through it is the LQR gain (R + B^T P B)^-1 B^T P A
    K = np.zeros((2, 4))
    aml._gain(got, A, Bv, 2.0, K, np.zeros((4, 4)), np.zeros((4, 2)))
    np.testing.assert_allclose(K, np.linalg.solve(2.0 * np.eye(2) + Bv.T @ want @ Bv, Bv.T @ want @ A), rtol=1e-6)
    # one backward step equals the textbook recursion
    P = want.copy()
    aml._riccati_step(P, 1.0, A, Bv, 2.0, K, np.zeros((4, 4)), np.zeros((4, 2)), np.zeros((4, 4)))
    Kt = np.linalg.solve(2.0 * np.eye(2) + Bv.T @ want @ Bv, Bv.T @ want @ A)
    np.testing.assert_allclose(P, np.diag([1.0, 1.0, 0, 0]) + A.T @ want @ A - A.T @ want @ Bv @ Kt, rtol=1e-9)


def test_settles_by_the_goal_and_the_critic_matters():
    on = _trial(two_link_dynamics, P_ARM, _cfg(), n=1500)
    off = _trial(two_link_dynamics, P_ARM, _cfg(critic_on=False), n=1500)
    q_on = np.rad2deg(np.max(np.abs(on["X"][:, :2]), axis=1))
    q_off = np.rad2deg(np.max(np.abs(off["X"][:, :2]), axis=1))
    assert np.all(q_on[1200:] < 0.2) and q_on[900] > 0.2  # the goal is 1 s: in the band soon after, not long before
    assert q_off[-1] > 5.0  # without the critic's cost-to-go the next-stage cost hardly moves the arm


def test_same_inputs_same_result():
    a = _trial(two_link_dynamics, P_ARM, _cfg(), n=200, output_feedback=True)
    b = _trial(two_link_dynamics, P_ARM, _cfg(), n=200, output_feedback=True)
    c = _trial(two_link_dynamics, P_ARM, _cfg(), n=200, output_feedback=True, seed=1)
    assert np.array_equal(a["X"], b["X"]) and not np.array_equal(a["X"], c["X"])


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="observer_gain"):
        aml.ArmModelLearningConfig(observer_gain=2.5)
    with pytest.raises(ValueError, match="input_gain_guess"):
        aml.ArmModelLearningConfig(input_gain_guess=(1.0, 2.0))
