"""Tests of the pick-up controllers of paper 1 (PD, robust, critic NN, HGO) and our adaptive NN."""

import math

import numpy as np
import pytest

from nanoctl._jit import pure
from nanoctl.control import pickup_adaptive, pickup_critic, pickup_pd, pickup_robust
from nanoctl.observers.high_gain import HighGainObserver, observer_step

R_B = 50e-6
D0 = 0.4e-9


def _y(D1, D2, v_p, v_b):
    return np.array([D1 + 2 * R_B + D2, v_p, D1, v_b])


# ----------------------------------------------------------------- PD
def test_pd_hand_value():
    cfg = pickup_pd.PDConfig()  # k_v = 5, Lambda = 1e-3
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    _, v, sig = pickup_pd.step(cfg, pickup_pd.init(cfg), y, D0)
    # e = 10 um, D2_dot = -0.02 m/s, r = -0.02 + 1e-3 * 1e-5 = -0.01999999
    r = -0.02 + 1e-3 * 1e-5
    assert sig["r"] == pytest.approx(r, rel=1e-12)
    # v = -Lambda D2_dot - k_v r = 2e-5 + 0.09999995
    assert v == pytest.approx(-1e-3 * -0.02 - 5 * r, rel=1e-12)


def test_pd_config_validation():
    with pytest.raises(ValueError, match="sample_time"):
        pickup_pd.PDConfig(sample_time=0.0)
    with pytest.raises(ValueError, match="kv"):
        pickup_pd.PDConfig(kv=-1.0)


# ----------------------------------------------------------------- robust (5.15), (5.20)-(5.24)
def _robust(**kw):
    return pickup_robust.RobustConfig(**kw)


def test_fhat_forms_hand_values():
    A, R, m = 2.755e-20, 50e-6, 1e-7
    D1, D2 = D0, 10e-6
    k = A * R / (6 * m)  # 2.2958e-18 m^3/s^2
    # inverse_square: k (1/D1^2 - 1/D2^2) = 2.2958e-18 (6.25e18 - 1e10) = 14.35 m/s^2
    assert pickup_robust.f_hat_k(0, D1, D2, A, 0.0, R, m, D0) == pytest.approx(k * (1 / D1**2 - 1 / D2**2), rel=1e-12)
    assert pickup_robust.f_hat_k(0, D1, D2, A, 0.0, R, m, D0) == pytest.approx(14.35, rel=1e-3)
    # printed: k (1/D1 - 1/(6 D2)) = 2.2958e-18 * (2.5e9 - 1.667e4) = 5.74e-9 m/s^2
    assert pickup_robust.f_hat_k(1, D1, D2, A, 0.0, R, m, D0) == pytest.approx(k * (1 / D1 - 1 / (6 * D2)), rel=1e-12)
    # model: own Hamaker constants
    assert pickup_robust.f_hat_k(2, D1, D2, A, 2 * A, R, m, D0) == pytest.approx(k * (1 / D1**2 - 2 / D2**2), rel=1e-12)


def test_robust_step_outside_boundary_layer():
    cfg = _robust()
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    s0 = pickup_robust.init(cfg)
    s1, v, sig = pickup_robust.step(cfg, s0, y, D0)
    r = -0.02 + 1e-3 * 10e-6
    Fh = pickup_robust.f_hat_k(0, D0, 10e-6 + D0, cfg.hamaker_bs, cfg.hamaker_bp, R_B, 1e-7, D0)
    tau0 = -Fh - 1e-3 * -0.02 - 5 * r
    # e_u = r - 0 = -0.02 (|e_u| >= beta = 1e-7): v1 = -e_u F_M / |e_u| = +F_M, F_M = |F_hat| / 10
    assert sig["v1"] == pytest.approx(abs(Fh) / 10, rel=1e-12)
    assert v == pytest.approx(tau0 + abs(Fh) / 10, rel=1e-12)  # "proof" sign: tau = tau0 + v1
    assert s1.e_delta == 0.0  # unsaturated: Delta_u = 0
    _, v_printed, _ = pickup_robust.step(_robust(v1_sign="printed"), s0, y, D0)
    assert v_printed == pytest.approx(tau0 - abs(Fh) / 10, rel=1e-12)


def test_robust_boundary_layer_and_saturation():
    cfg = _robust(beta=1.0)  # |e_u| = 0.02 < beta: v1 = -e_u F_M / beta
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    _, _, sig = pickup_robust.step(cfg, pickup_robust.init(cfg), y, D0)
    r = -0.02 + 1e-3 * 10e-6
    assert sig["v1"] == pytest.approx(-r * abs(sig["F_hat"]) / 10 / 1.0, rel=1e-12)
    # saturated: tau0 = 14.35 + ... >> v_max = 1: v = -1 or +1, v1 = 0, e_Delta integrates Delta_u exactly
    cfg = _robust(v_max=1.0)
    s1, v, sig = pickup_robust.step(cfg, pickup_robust.init(cfg), y, D0)
    tau = -sig["F_hat"] - 1e-3 * -0.02 - 5 * r
    assert sig["v1"] == 0.0 and v == -1.0
    a = math.exp(-5 * 1e-6)
    assert s1.e_delta == pytest.approx((1 - a) / 5 * (v - tau), rel=1e-9)
    assert s1.tau_prev == pytest.approx(tau, rel=1e-12)


def test_robust_validation_and_pure():
    with pytest.raises(ValueError, match="fhat_form"):
        _robust(fhat_form="other")
    cfg = _robust(saturation_test="with_v1")
    c, s = cfg.gains(), pickup_robust.init(cfg).as_array()
    y = _y(2 * D0, 3e-9, -1e-3, 1e-4)
    a = pickup_robust.step_k(c, s, y, D0)
    b = pure(pickup_robust.step_k)(c, s, y, D0)
    for u, w in zip(a, b):
        np.testing.assert_allclose(u, w, rtol=1e-13)


# ----------------------------------------------------------------- critic NN (5.29)-(5.44)
def test_gain_conditions_warn():
    assert all(pickup_critic.gain_conditions(pickup_critic.CriticConfig(), warn=False).values())
    with pytest.warns(UserWarning, match=r"\(5\.43\)"):
        pickup_critic.CriticConfig(kv=0.4)
    with pytest.warns(UserWarning, match=r"\(5\.44\)"):
        pickup_critic.CriticConfig(k1=1.2)


def test_critic_first_step_hand_value():
    cfg = pickup_critic.CriticConfig()
    st = pickup_critic.init(cfg, np.random.default_rng(0))
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    s1, v, sig = pickup_critic.step(cfg, st, y, D0)
    r = -0.02 + 1e-3 * 10e-6
    assert v == pytest.approx(-1e-3 * -0.02 - 5 * r, rel=1e-12)  # zero weights: the PD
    phi = np.tanh(np.array([y[0], 10e-6 + D0]) @ st.V1[:2] + st.V1[2])
    sigma = np.tanh(0.0 * st.V2[0] + st.V2[1])
    np.testing.assert_allclose(s1.w1, 1e-6 * phi * r, rtol=1e-12)  # (5.41) with R = 0, Euler step dt = 1e-6
    np.testing.assert_allclose(s1.w2, -1e-6 * sigma * r, rtol=1e-12)  # (5.42)
    assert s1.z == pytest.approx(1e-6 * r * r, rel=1e-12)  # (5.37)


def test_critic_law_learns_r_not_F():
    # (5.41) with a negligible critic (k1 -> 0): held measurement, w1^T phi -> r (a velocity), whatever F is
    cfg = pickup_critic.CriticConfig(k1=1e-9, sample_time=1e-3)
    st = pickup_critic.init(cfg, np.random.default_rng(1))
    c, s = cfg.gains(), st.as_array()
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    for _ in range(20000):
        s, v, sig = pickup_critic.step_k(c, s, y, D0)
    r = -0.02 + 1e-3 * 10e-6
    assert sig[1] == pytest.approx(r, rel=1e-3)


def test_high_gain_observer_converges_on_constructed_truth():
    # no model terms (A = 0), v = 0: the observer is exact for y1 = a + b t; error poles -1/eps (double)
    obs = HighGainObserver(hamaker_bp=0.0, hamaker_bs=0.0, eps1=1e-3, eps2=1e-3)
    q = obs.as_array()
    a, b = 1.5e-4, -0.02
    xh = obs.initial_estimate(a, D0)
    dt = 1e-6
    for k in range(40000):  # 40 ms = 40 eps
        xh = observer_step(xh, a + b * k * dt, D0, 0.0, q, dt)
    t = 40000 * dt
    # the transient has decayed (41 e^-40); what is left is the lag of the held (ZOH) measurement, ~b dt
    assert xh[1] == pytest.approx(b, rel=1e-5)
    assert xh[0] == pytest.approx(a + b * t, abs=10 * abs(b) * dt)
    assert abs(xh[3]) < 1e-15


def test_output_feedback_reads_positions_only():
    cfg = pickup_critic.CriticConfig(output_feedback=True)
    st = pickup_critic.init(cfg, np.random.default_rng(0))
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    y2 = y.copy()
    y2[[1, 3]] = [5.0, -7.0]
    s_a, v_a, _ = pickup_critic.step(cfg, st, y, D0)
    s_b, v_b, _ = pickup_critic.step(cfg, st, y2, D0)
    assert v_a == v_b and v_a == pytest.approx(-5 * 1e-3 * 10e-6, rel=1e-9)  # x2 = x4 = 0 at start
    np.testing.assert_array_equal(s_a.xh, s_b.xh)


def test_critic_compiled_matches_pure():
    cfg = pickup_critic.CriticConfig(output_feedback=True)
    c = cfg.gains()
    s = pickup_critic.init(cfg, np.random.default_rng(3)).as_array()
    y = _y(D0, 10e-6 + D0, -0.02, 0.0)
    for _ in range(3):
        a = pickup_critic.step_k(c, s, y, D0)
        b = pure(pickup_critic.step_k)(c, s, y, D0)
        for u, w in zip(a, b):
            np.testing.assert_allclose(u, w, rtol=1e-12, atol=1e-30)
        s = a[0]


# ----------------------------------------------------------------- ours: adaptive NN (e-modification)
def test_adaptive_first_step_hand_value():
    cfg = pickup_adaptive.AdaptiveConfig()
    st = pickup_adaptive.init(cfg, np.random.default_rng(0))
    y = _y(D0, 1e-6 + D0, -1e-3, 0.0)
    s1, v, sig = pickup_adaptive.step(cfg, st, y, D0)
    r = -1e-3 + 5000 * 1e-6  # 4e-3 m/s
    assert v == pytest.approx(-5000 * -1e-3 - 20000 * r, rel=1e-12)  # 5 - 80 = -75 m/s^2, unsaturated
    phi = np.tanh(np.array([y[0], 1e-6 + D0]) / 100e-6 @ st.V[:2] + st.V[2])
    np.testing.assert_allclose(s1.w, 1e-6 * 2e7 * phi * r, rtol=1e-12)  # Gamma phi e_u dt, e_u = r


def test_adaptive_learns_a_constant_F():
    # constructed: e_u' = -k_v e_u + F - F_hat with F = -9.81 (gravity); the law drives F_hat -> F
    cfg = pickup_adaptive.AdaptiveConfig(e_modification=0.0)
    st = pickup_adaptive.init(cfg, np.random.default_rng(2))
    c, s = cfg.gains(), st.as_array()
    dt, F = 1e-6, -9.81
    x = np.array([D0 + 2 * R_B + 10e-6, 0.0, D0, 0.0])  # hold X fixed, integrate the r dynamics exactly
    rr = 0.0
    for _ in range(5000):  # 5 ms, about 15 time constants of the learning loop
        # choose the probe velocity so the filtered error equals rr
        x[1] = rr - 5000 * 10e-6
        s, v, sig = pickup_adaptive.step_k(c, s, x, D0)
        # r' = F + Lambda D2_dot + v (5.14)
        rr += dt * (F + 5000 * x[1] + v)
    assert sig[1] == pytest.approx(F, rel=1e-3)
