"""Tests of the compiled pushing loops of paper 4 (nanoctl.sim.pushing_rl_loop)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanoctl._jit import pure
from nanoctl.control import adaptive_critic as ac
from nanoctl.control.nn_force import NNForceConfig
from nanoctl.control.nn_force import init as nn_init
from nanoctl.physics.contact import ContactParams
from nanoctl.plants.pushing import make_pushing_params, pushing_step_k
from nanoctl.plants.substrate import Substrate
from nanoctl.sim.pushing_rl_loop import run_pushing_nn_loop, run_pushing_rl_loop

DT = 1e-5
LAMBDA = 100.0
UNIT, TUNIT = 1e-6, 0.01


@pytest.fixture(scope="module")
def setup():
    """15-nm particle touching the tip at A, push along 60 deg from x at 1000 nm/s over sin(0.1 x + 0.1 y) nm."""
    sub = Substrate.sinusoid_2d()
    params = make_pushing_params(contact=ContactParams(radius_particle=15e-9), gamma=math.radians(60.0),
                                 roughness=sub.peak_to_peak)
    n = 400
    t = np.arange(n + 3) * DT
    u = params.direction
    pos = np.zeros((n + 3, 3))
    vel = np.zeros((n + 3, 3))
    pos[:, :2] = 1e-6 * t[:, None] * u[None, :]
    vel[:, :2] = 1e-6 * u[None, :]
    c0 = params.contact_distance(params.nominal_beta())
    return {"params": params, "sub": sub, "n": n, "pos": pos, "vel": vel, "P0": c0 * u,
            "dist": np.random.default_rng(3).uniform(-1e-10, 1e-10, size=(n, 3)), "sc": np.zeros((n + 1, 2))}


def _acfg(**kw):
    base = dict(m=3, dt=DT, n_a=20, n_c=20, alpha_a=1e-3, alpha_c=1e-3, gamma=0.5, l1=0.1, Q=0.1, R=0.1,
                mapping="filtered", lam=1.0 / LAMBDA / TUNIT, critic_rule="residual_gradient", jbar_weight=0.0, kv=3.0)
    base.update(kw)
    return ac.AdaptiveCriticConfig(**base)


def _refs(S, n):
    pos, vel = S["pos"], S["vel"]
    return np.hstack([pos[:n], vel[:n] * TUNIT, pos[1:n + 1], pos[2:n + 2]]) / UNIT


def _run_rl(S, cfg, *, n=None, loop=run_pushing_rl_loop, x_bound=1e-3, seed=0):
    n = S["n"] if n is None else n
    st = ac.init(cfg, np.random.default_rng(seed))
    Wa, Wc = st.Wa.copy(), st.Wc.copy()
    mem = [np.zeros(cfg.n_a), np.zeros(cfg.n_c), np.zeros(3), np.zeros(3), np.zeros(2)]
    out = dict(X=np.zeros((n + 1, 6)), PP=np.zeros((n + 1, 2)), OUT=np.zeros((n + 1, 8)), U=np.zeros((n, 3)),
               J=np.zeros(n), R=np.zeros(n), Ec=np.zeros(n), En=np.zeros((n, 3)), No=np.zeros((n, 2)))
    p = S["params"]
    k = loop(np.zeros(6), S["P0"], p.indentation0, p.as_array(), S["sub"].modes, DT, 1, _refs(S, n), UNIT, TUNIT,
             S["dist"][:n], S["sc"][:n + 1], x_bound, cfg.map_params(), cfg.hyper(), cfg.u_bound(), st.Va, st.Vc,
             Wa, Wc, *mem, *out.values())
    return k, out, Wa, Wc, st


def test_rl_loop_compiled_matches_pure(setup):
    """The compiled loop and its uncompiled source agree sample by sample (same floating-point operations)."""
    cfg = _acfg()
    n = 150
    k1, a, Wa1, Wc1, _ = _run_rl(setup, cfg, n=n)
    k2, b, Wa2, Wc2, _ = _run_rl(setup, cfg, n=n, loop=pure(run_pushing_rl_loop))
    assert k1 == k2 == n
    # rtol 1e-9: numba may fuse multiply-adds differently from CPython; anything larger is a real difference
    for key in ("X", "U", "J", "En", "OUT"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-22, err_msg=key)
    np.testing.assert_allclose(Wa1, Wa2, rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(Wc1, Wc2, rtol=1e-9, atol=1e-18)
    assert np.any(a["OUT"][1:, 4] > 0.5), "the run must include contact for the comparison to mean something"


def test_rl_loop_is_the_paper5_controller_step(setup):
    """Each sample's control equals ``adaptive_critic.step`` fed the same measurement (same code, same state)."""
    cfg = _acfg()
    n = 40
    S = setup
    k, out, _, _, st = _run_rl(S, cfg, n=n)
    refs = _refs(S, n)
    p = S["params"]
    q = p.as_array()
    state = st
    x, P = np.zeros(6), S["P0"].copy()
    for j in range(n):
        y = np.concatenate([x[:3] / UNIT, x[3:] * TUNIT / UNIT])
        state, u, sig = ac.step(cfg, state, y, refs[j])
        np.testing.assert_allclose(u * UNIT, out["U"][j], rtol=1e-12, atol=1e-24)
        assert sig["J_hat"] == pytest.approx(out["J"][j], rel=1e-12, abs=1e-30)
        x, P, o, d = pushing_step_k(x, P, u * UNIT - S["dist"][j], q, DT, 1, S["sub"].modes, S["sc"][j + 1].copy())
        q = q._replace(d=d)  # the indentation is the plant's state from sample to sample
    np.testing.assert_allclose(x, out["X"][n], rtol=1e-12, atol=1e-24)


def test_filtered_error_is_e_plus_edot_over_lambda(setup):
    """Eq. (5)-(6), paper 4: the recorded e_n(k) is (s - s_d) + (s' - s_d') / Lambda, built from the states."""
    n = 200
    k, out, *_ = _run_rl(setup, _acfg(), n=n)
    X = out["X"][:n]
    expect = (X[:, :3] - setup["pos"][:n]) + (X[:, 3:] - setup["vel"][:n]) / LAMBDA
    np.testing.assert_allclose(out["En"], expect, rtol=1e-9, atol=1e-20)


def test_rl_loop_continues_across_calls(setup):
    """Two calls with the memory arrays carried over give exactly the run of one call."""
    cfg = _acfg()
    n = 120
    S = setup
    k, one, Wa1, _, _ = _run_rl(S, cfg, n=n)
    st = ac.init(cfg, np.random.default_rng(0))
    Wa, Wc = st.Wa.copy(), st.Wc.copy()
    mem = [np.zeros(cfg.n_a), np.zeros(cfg.n_c), np.zeros(3), np.zeros(3), np.zeros(2)]
    X = np.zeros((n + 1, 6)); PP = np.zeros((n + 1, 2)); OUT = np.zeros((n + 1, 8)); U = np.zeros((n, 3))
    J = np.zeros(n); R = np.zeros(n); Ec = np.zeros(n); En = np.zeros((n, 3)); No = np.zeros((n, 2))
    p = S["params"]
    refs = _refs(S, n)
    h = 50
    common = (cfg.map_params(), cfg.hyper(), cfg.u_bound(), st.Va, st.Vc, Wa, Wc, *mem)
    # the indentation d is a plant state kept outside the loop: carry it over like the experiment does
    run_pushing_rl_loop(np.zeros(6), S["P0"], p.indentation0, p.as_array(), S["sub"].modes, DT, 1, refs[:h], UNIT,
                        TUNIT, S["dist"][:h], S["sc"][:h + 1], 1e-3, *common, X[:h + 1], PP[:h + 1], OUT[:h + 1],
                        U[:h], J[:h], R[:h], Ec[:h], En[:h], No[:h])
    run_pushing_rl_loop(X[h].copy(), PP[h].copy(), OUT[h, 6], p.as_array(), S["sub"].modes, DT, 1, refs[h:], UNIT,
                        TUNIT, S["dist"][h:], S["sc"][h:], 1e-3, *common, X[h:], PP[h:], OUT[h:], U[h:], J[h:],
                        R[h:], Ec[h:], En[h:], No[h:])
    np.testing.assert_array_equal(X, one["X"])
    np.testing.assert_array_equal(Wa, Wa1)


def test_rl_loop_stops_at_bound(setup):
    """A bound below the first step's motion stops the loop after one sample and keeps that sample."""
    k, out, *_ = _run_rl(setup, _acfg(), n=50, x_bound=1e-12)  # the stage moves > 1e-12 m/s in the first sample
    assert k == 1
    assert np.all(out["X"][2:] == 0.0)


def test_nn_loop_compiled_matches_pure_and_records_r_over_lambda(setup):
    """The traditional loop: compiled = pure, and En = r / Lambda with r = e' + Lambda e (5.1), paper 3."""
    S = setup
    n = 150
    p = S["params"]
    cfg = NNForceConfig(dt=DT)
    st = nn_init(cfg, np.random.default_rng(1))
    om, q, lam, kv, kf, ins = cfg.arrays()
    ref = np.hstack([S["pos"][:n], S["vel"][:n], np.zeros((n, 3))])
    outs = []
    for compiled in (True, False):
        W = st.W_hat.copy()
        o = [np.zeros((n + 1, 6)), np.zeros((n + 1, 2)), np.zeros((n + 1, 8)), np.zeros((n, 3)), np.zeros((n, 3)),
             np.zeros((n, 2))]
        k = run_pushing_nn_loop(np.zeros(6), S["P0"], p.indentation0, p.as_array(), S["sub"].modes, DT, 1, ref, S["dist"][:n],
                 S["sc"][:n + 1], 1e-3, cfg.zeta_d, W, st.V, cfg.learning_rate, cfg.zeta_d, om, q, lam, kv, kf, ins,
                 *o, compiled=compiled)
        assert k == n
        outs.append((o, W))
    (a, Wa), (b, Wb) = outs
    for i in range(6):
        np.testing.assert_allclose(a[i], b[i], rtol=1e-9, atol=1e-22)
    np.testing.assert_allclose(Wa, Wb, rtol=1e-9, atol=1e-24)
    X = a[0][:n]
    expect = (X[:, :3] - ref[:, :3]) + (X[:, 3:] - ref[:, 3:6]) / LAMBDA
    np.testing.assert_allclose(a[4], expect, rtol=1e-9, atol=1e-20)
    assert np.linalg.norm(Wa) > 0  # (5.15) tuned the weights in place
