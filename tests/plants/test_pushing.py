"""Tests of the piezo stage, the substrate and the pushing plant (paper 3, Sec. IV and VI)."""

import math

import numpy as np
import pytest

from nanoctl._jit import pure
from nanoctl.physics.contact import contact_forces_k
from nanoctl.plants.piezo_stage import PiezoStageParams, stage_dynamics, stage_frequency_response, \
    stage_transfer_functions
from nanoctl.plants.pushing import PushingParams, detect_events, make_pushing_params, \
    push_particle_k, pushing_dynamics, pushing_step_k
from nanoctl.plants.substrate import Substrate, surface_estimate_k, surface_height_k
from nanoctl.sim.integrators import rk4_zoh


# ---------------------------------------------------------------- stage
def test_amplification_factor_is_peak_gain_at_resonance():
    p = PiezoStageParams()
    H = stage_frequency_response(p, np.array(p.omega))
    # |H_i(j w_i)| = 1 / |j / Q_i| = Q_i exactly
    np.testing.assert_allclose(np.abs(np.diag(H)), p.quality, rtol=1e-12)


def test_frequency_response_matches_python_control():
    p = PiezoStageParams()
    w = np.logspace(1, 4, 7)
    H = stage_frequency_response(p, w)
    for i, tf in enumerate(stage_transfer_functions(p)):
        ref = np.array([complex(tf(1j * wk)) for wk in w])
        np.testing.assert_allclose(H[:, i], ref, rtol=1e-10)


def test_stage_step_response_matches_python_control():
    import control

    p = PiezoStageParams()
    dt, n = 1e-5, 2000
    x = np.zeros(6)
    u = np.array([1e-9, 2e-9, 1e-9])
    out = [x]
    for _ in range(n):
        x = rk4_zoh(stage_dynamics, 0.0, x, u, p.as_array(), dt, 1)
        out.append(x)
    out = np.array(out)
    t = np.arange(n + 1) * dt
    for i, tf in enumerate(stage_transfer_functions(p)):
        ref = control.forced_response(tf, T=t, U=np.full_like(t, u[i])).outputs
        # RK4 at w dt = 0.016: global error ~ (w dt)^4 -> well below 1e-6 relative
        np.testing.assert_allclose(out[:, i], ref, rtol=0, atol=1e-6 * abs(u[i]) * p.quality[i])


def test_stage_rejects_bad_parameters():
    with pytest.raises(ValueError, match="omega"):
        PiezoStageParams(omega=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="k_stage"):
        PiezoStageParams(k_stage=0.0)


# ---------------------------------------------------------------- substrate
def test_sinusoid_and_paper4_surface_hand_values():
    s = Substrate.sinusoid(amplitude=1e-9, wavenumber=0.1e9)
    assert s.height(15.707963e-9, 3e-9) == pytest.approx(1e-9, rel=1e-6)  # sin(0.1 * 15.708) = sin(pi/2)
    s2 = Substrate.sinusoid_2d()
    # z = sin(0.1 x + 0.1 y) nm at x = 10 nm, y = 5 nm: sin(1.5) nm
    assert s2.height(10e-9, 5e-9) == pytest.approx(math.sin(1.5) * 1e-9, rel=1e-12)
    assert surface_height_k(s2.modes, 10e-9, 5e-9) == pytest.approx(math.sin(1.5) * 1e-9, rel=1e-12)
    assert s.peak_to_peak == pytest.approx(2e-9)
    assert Substrate.flat().height(1e-9, 2e-9) == 0.0


def test_random_rough_surface_rms():
    rng = np.random.default_rng(3)
    s = Substrate.random_rough(rng, rms=0.5e-9, correlation_length=20e-9, n_modes=256)
    g = np.linspace(0, 2e-6, 300)
    z = s.height(g[:, None], g[None, :])
    # sum a_i^2 / 2 = rms^2 exactly; the sampled rms over 100 correlation lengths is within ~10 %
    assert np.sqrt(np.mean(z**2)) == pytest.approx(0.5e-9, rel=0.1)
    assert abs(z.mean()) < 0.1e-9


def test_surface_estimate_pixel_error_bound():
    s = Substrate.sinusoid(amplitude=1e-9, wavenumber=0.1e9)
    x = np.linspace(0, 300e-9, 997)
    est = np.array([surface_estimate_k(s.modes, xi, 0.0, 1e-9) for xi in x])
    # nearest pixel: |error| <= slope_max * pixel / 2 = (a k) * 0.5 nm = 0.1 * 0.5 nm = 0.05 nm
    assert np.max(np.abs(est - s.height(x, 0.0))) <= 0.05e-9 + 1e-15
    assert surface_estimate_k(s.modes, 7e-9, 0.0, 1e-9) == pytest.approx(s.height(7e-9, 0.0), rel=1e-9)


# ---------------------------------------------------------------- particle kinematics
def test_centred_push_moves_particle_with_tip():
    c = 29e-9
    P = np.array([c, 0.0])
    Pn, gap = push_particle_k(np.zeros(2), np.array([1e-9, 0.0]), P, c, 0.3)
    np.testing.assert_allclose(Pn, [c + 1e-9, 0.0], atol=1e-20)
    assert gap == 0.0


def test_push_inside_friction_cone_sticks_outside_slides():
    c = 29e-9
    ang_in, ang_out = math.radians(10), math.radians(25)  # atan(0.3) = 16.7 deg
    for ang, sticks in ((ang_in, True), (ang_out, False)):
        P = c * np.array([math.cos(ang), math.sin(ang)])
        T1 = np.array([2e-9, 0.0])
        Pn, gap = push_particle_k(np.zeros(2), T1, P, c, 0.3)
        assert np.linalg.norm(Pn - T1) == pytest.approx(c, rel=1e-12) and gap == 0.0
        lateral_angle = math.atan2(Pn[1] - T1[1], Pn[0] - T1[0])
        if sticks:
            assert lateral_angle == pytest.approx(ang, rel=1e-12)
        else:
            assert lateral_angle > ang  # pushed off sideways


def test_tip_moving_away_opens_gap_and_leaves_particle():
    c = 29e-9
    P = np.array([c, 0.0])
    Pn, gap = push_particle_k(np.zeros(2), np.array([-3e-9, 0.0]), P, c, 0.3)
    np.testing.assert_allclose(Pn, P)
    assert gap == pytest.approx(3e-9)


def test_small_gap_keeps_loads_on_large_gap_switches_them_off():
    p = _params()
    c0 = p.contact_distance(p.nominal_beta())
    sub = Substrate.flat()
    for gap0, engaged in ((0.5e-9, True), (3e-9, False)):
        P = (c0 + gap0) * p.direction
        _, Pn, out, _ = pushing_step_k(np.zeros(6), P, np.zeros(3), p.as_array(), 1e-5, 1, sub.modes, np.zeros(2))
        assert out[4] == float(engaged)
        assert (out[0] > 0) == engaged  # deflection only while engaged
        np.testing.assert_allclose(Pn, P)  # not pushed


# ---------------------------------------------------------------- plant
def _params():
    return make_pushing_params(roughness=2e-9)


def test_nominal_deflection_is_obtained_on_mean_surface():
    p = _params()
    c = p.contact
    out = contact_forces_k(0.0, 0.0, p.indentation0, p.h_set, c.radius_particle, p.adhesion, c.mu_ps, c.alpha, c.k_z)
    assert out[6] == pytest.approx(12.77e-9, rel=1e-9)


def test_static_equilibrium_in_contact_is_kept():
    # constructed truth: the input that balances spring and loads holds the stage still
    p = _params()
    c = p.contact
    pv = p.as_array()
    beta, F_ps, F_tp, f_ps, f_tp, F_z, zeta = contact_forces_k(0.0, 0.0, p.indentation0, p.h_set,
                                                               c.radius_particle, p.adhesion, c.mu_ps, c.alpha, c.k_z)
    s0 = np.array([2e-9, 1e-9, 0.0])
    u = s0 + np.array([math.cos(p.gamma) * f_ps, math.sin(p.gamma) * f_ps, F_ps - p.adhesion]) / p.stage.k_stage
    x = np.concatenate([s0, np.zeros(3)])
    d = pushing_dynamics(0.0, x, u, pv)
    np.testing.assert_allclose(d, 0.0, atol=1e-9)
    pv2 = pv._replace(contact=0.0)  # the loads off: the bare stage
    d2 = pushing_dynamics(0.0, x, u, pv2)
    np.testing.assert_allclose(d2, stage_dynamics(0.0, x, u, PiezoStageParams().as_array()), rtol=1e-12)


def test_step_without_particle_is_the_bare_stage():
    p = _params()
    x = np.array([1e-9, 0.0, 0.0, 0.0, 0.0, 0.0])
    u = np.array([2e-9, 1e-9, -1e-9])
    sub = Substrate.flat()
    xn, Pn, out, d = pushing_step_k(x, np.array([1.0, 1.0]), u, p.as_array(), 1e-5, 2, sub.modes, np.zeros(2))
    ref = rk4_zoh(stage_dynamics, 0.0, x, u, p.stage.as_array(), 1e-5, 2)
    np.testing.assert_allclose(xn, ref, rtol=1e-12)
    assert out[4] == 0.0 and out[0] == 0.0  # no contact, no deflection


def test_step_compiled_matches_pure_in_contact():
    p = _params()
    sub = Substrate.sinusoid()
    c0 = p.contact_distance(p.nominal_beta())
    x = np.zeros(6)
    P = c0 * p.direction
    u = np.array([1e-9, 0.5e-9, 0.1e-9])
    a = pushing_step_k(x, P, u, p.as_array(), 1e-5, 1, sub.modes, np.zeros(2))
    b = pure(pushing_step_k)(x, P, u, p.as_array(), 1e-5, 1, sub.modes, np.zeros(2))
    for ai, bi in zip(a[:3], b[:3]):
        np.testing.assert_allclose(ai, bi, rtol=1e-12, atol=1e-25)
    assert a[2][4] == 1.0  # in contact
    assert a[2][0] > 0  # the cantilever is deflected


def test_drift_moves_particle_in_stage_frame():
    # the tip holds still; a drift of 3 nm toward the tip pushes the particle onto it: engaged
    p = _params()
    c0 = p.contact_distance(p.nominal_beta())
    P = (c0 + 3e-9) * p.direction
    x = np.zeros(6)
    sub = Substrate.flat()
    _, _, out, _ = pushing_step_k(x, P, np.zeros(3), p.as_array(), 1e-5, 1, sub.modes, np.zeros(2))
    assert out[3] == pytest.approx(3e-9, rel=1e-3)  # gap 3 nm, no drift
    _, _, out, _ = pushing_step_k(x, P, np.zeros(3), p.as_array(), 1e-5, 1, sub.modes, -3e-9 * p.direction)
    assert out[3] < 1e-11 and out[4] == 1.0  # the loaded stage moves by picometres in one sample


def test_events():
    p = PushingParams()
    t = np.arange(6) * 0.1
    gap = np.array([0, 0, 0, 2e-9, 0, 0.0])  # engaged (<= 1 nm) except at t = 0.3
    F = np.array([1e-8, 1e-8, 2e-7, 0, 0, 0])
    P = np.column_stack([np.linspace(0, 5e-9, 6), np.zeros(6)])
    ev = detect_events(t, gap, F, P, np.array([5e-9, 0.0]), params=p)
    assert ev["contact_lost"] and ev["contact_lost_time_s"] == pytest.approx(0.3)
    assert ev["damage"] and ev["damage_time_s"] == pytest.approx(0.2)
    assert ev["reached_B"] and ev["reached_B_time_s"] == pytest.approx(0.3)  # within 2 nm of the goal at t = 0.3
    assert ev["contact_fraction"] == pytest.approx(5 / 6)
