"""The public API: ``import nanoctl`` closes loops with its own, python-control and plain-Python controllers.

Oracles: python-control's own functions (``dlqr``, ``sample_system``, ``input_output_response``), the
analytic Jacobians of Eq. (55) and (4.9), and the experiments' own compiled runs.
"""

import re
from pathlib import Path

import control
import numpy as np
import pytest

import nanoctl

ROOT = Path(__file__).resolve().parents[2]


def test_public_names_resolve():
    for name in nanoctl.__all__:
        assert getattr(nanoctl, name) is not None
    assert issubclass(nanoctl.ConfigError, nanoctl.NanoctlError) and issubclass(nanoctl.ConfigError, ValueError)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        nanoctl.nope  # noqa: B018


def test_readme_own_plant_example_runs_with_public_names_only(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Your own plant\s+```python\n(.*?)```", text, re.S).group(1)
    imports = set(re.findall(r"^(?:from|import) (\S+)", block, re.M))
    assert imports == {"typing", "numpy", "control", "nanoctl"}  # nothing private
    assert "nanoctl._" not in block
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(block, "README.md", "exec"), ns)  # noqa: S102 - the documented example itself
    traj = ns["traj"]
    assert traj.status == "ok" and (tmp_path / "mine.nc").is_file()
    assert np.max(np.abs(traj["x"][-1])) < 1e-3  # LQR brought q from 1 rad to rest


def _pendulum_lqr(dt=0.05, Q=np.diag([1.0, 0.1]), R=np.eye(1)):
    plant = nanoctl.make_plant("pendulum")
    lin = plant.linearize(np.zeros(2), np.zeros(1))
    K, _, _ = control.dlqr(control.sample_system(lin, dt, method="zoh"), Q, R)
    return plant, np.asarray(K)


def test_dlqr_on_the_discretised_linearisation_balances_the_pendulum():
    plant, K = _pendulum_lqr()
    traj = nanoctl.simulate(plant, control.ss([], [], [], -K, 0.05), x0=np.array([0.3, 0.0]), n_steps=200,
                            dt=0.05, rng=np.random.default_rng(0), substeps=2)
    assert traj.status == "ok" and traj["x"].shape == (200, 2) and traj["u"].shape == (200, 1)
    assert abs(traj["x"][-1, 0]) < 1e-6
    # the linear closed loop python-control predicts, x(k) = (Ad - Bd K)^k x0; sin(0.3) is 1.5 % off 0.3,
    # so the nonlinear run stays within 2 % of the initial angle of it
    d = control.sample_system(plant.linearize(np.zeros(2), np.zeros(1)), 0.05, method="zoh")
    Acl = d.A - d.B @ K
    x_lin = np.array([np.linalg.matrix_power(Acl, k) @ [0.3, 0.0] for k in range(200)])
    np.testing.assert_allclose(traj["x"], x_lin, rtol=0, atol=0.02 * 0.3)


def test_linearize_matches_the_analytic_jacobian_of_eq_55():
    plant = nanoctl.make_plant("pendulum", m=0.5, l=2.0)
    th = 0.7
    sys = plant.linearize(np.array([th, 0.3]), np.array([0.2]))
    g, m, l = 9.8, 0.5, 2.0
    # d/dtheta of 3/(4 m l^2) (F + m g l sin theta) = 3 g cos(theta) / (4 l); d/dF = 3 / (4 m l^2)
    np.testing.assert_allclose(sys.A, [[0.0, 1.0], [3 * g * np.cos(th) / (4 * l), 0.0]], rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(sys.B, [[0.0], [3 / (4 * m * l * l)]], rtol=1e-8, atol=1e-9)
    assert sys.isctime() and sys.dt == 0


def test_linearize_two_link_matches_the_experiments_model():
    from nanoctl.plants.two_link import TwoLinkParams, two_link_gravity, two_link_mass

    p = TwoLinkParams().as_array()
    sys = nanoctl.make_plant("two_link").linearize(np.zeros(4), two_link_gravity(np.zeros(2), p))
    Minv = np.linalg.inv(two_link_mass(np.zeros(2), p))
    np.testing.assert_allclose(sys.B[2:], Minv, rtol=1e-7)
    # at q = 0, dG/dq by hand: G1 = (al e1 cos q1 + et e1 cos(q1+q2)); at q=0, dG/dq = 0 (cos' = -sin = 0)
    np.testing.assert_allclose(sys.A[2:, :2], 0.0, atol=1e-6)
    np.testing.assert_allclose(sys.A[:2, 2:], np.eye(2), atol=1e-9)


def test_linearize_pickup_and_pushing_inputs():
    pk = nanoctl.make_plant("pickup")
    x0 = pk.params.initial_state()
    B = pk.linearize(x0, np.zeros(3)).B
    # Eq. (4.1)-(4.2), paper 1 with theta = 0: d Y_p''/d F_ext = 1/m_p, d D_1''/d w_b = 1/m_b
    np.testing.assert_allclose([B[1, 0], B[1, 1], B[3, 2]], [1 / 1e-5, 1 / 1e-5, 1 / 1e-7], rtol=1e-6)
    pu = nanoctl.make_plant("afm_pushing")
    st = pu.params.stage
    sys = pu.linearize(np.zeros(6), np.zeros(3))
    # Eq. (4.9), paper 3: s'' = w^2 (u - s - load) - (w/q) s'
    np.testing.assert_allclose(np.diag(sys.B[3:]), np.asarray(st.omega) ** 2, rtol=1e-6)
    np.testing.assert_allclose(np.diag(sys.A[3:, 3:]), -np.asarray(st.omega) / np.asarray(st.quality), rtol=1e-6)


def test_to_nlsys_agrees_with_simulate():
    plant = nanoctl.make_plant("pendulum")
    dt, n = 0.01, 100
    T = np.arange(n + 1) * dt
    res = control.input_output_response(plant.to_nlsys(), T, np.full((1, n + 1), 0.5), X0=[0.3, 0.0],
                                        solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-12})
    traj = nanoctl.simulate(plant, lambda t, y: [0.5], x0=np.array([0.3, 0.0]), n_steps=n, dt=dt, substeps=4)
    # RK4 at h = 2.5 ms: global error ~ h^4 ~ 4e-11 per unit time; solve_ivp tolerances 1e-11
    np.testing.assert_allclose(traj["x"], res.states.T[:n], rtol=0, atol=1e-8)


def test_callable_gives_the_same_trajectory_as_the_equivalent_state_space():
    plant, K = _pendulum_lqr()
    kw = dict(x0=np.array([0.4, -0.2]), n_steps=150, dt=0.05, substeps=2, rng=np.random.default_rng(1))
    a = nanoctl.simulate(plant, control.ss([], [], [], -K, 0.05), **kw)
    b = nanoctl.simulate(plant, lambda t, y: -K @ y, **kw)
    c = nanoctl.simulate(plant, -K, **kw)  # a static gain matrix
    # rtol 1e-12: the compiled loop sums K_ij y_j in order, numpy's matmul may use FMA; same arithmetic else
    np.testing.assert_allclose(b["x"], a["x"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(b["u"], a["u"], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(c["x"], a["x"])


def test_continuous_controller_is_discretised_by_zoh():
    plant = nanoctl.make_plant("pendulum")
    # a continuous PD with a first-order filter on the derivative: u = -(kp + kd s / (tau s + 1)) theta
    kp, kd, tau = 20.0, 6.0, 0.05
    C = control.ss(control.tf([-(kp * tau + kd), -kp], [tau, 1.0]))
    Cfull = control.ss(C.A, np.hstack([C.B, np.zeros((1, 1))]), C.C, np.hstack([C.D, np.zeros((1, 1))]))
    kw = dict(x0=np.array([0.2, 0.0]), n_steps=100, dt=0.01, substeps=2)
    a = nanoctl.simulate(plant, Cfull, **kw)
    b = nanoctl.simulate(plant, control.sample_system(Cfull, 0.01, method="zoh"), **kw)
    np.testing.assert_array_equal(a["x"], b["x"])
    assert a.status == "ok" and abs(a["x"][-1, 0]) < 0.02


def test_generic_loop_compiled_equals_pure_reference():
    plant, K = _pendulum_lqr()
    kw = dict(x0=np.array([0.4, -0.2]), n_steps=50, dt=0.05, substeps=2, disturbance=np.full((50, 1), 1e-3))
    a = nanoctl.simulate(plant, control.ss([], [], [], -K, 0.05), **kw)
    b = nanoctl.simulate(plant, control.ss([], [], [], -K, 0.05), compiled=False, **kw)
    np.testing.assert_allclose(a["x"], b["x"], rtol=0, atol=1e-13)


def test_make_controller_lqr_reproduces_the_experiments_baseline_bit_for_bit():
    from nanoctl.experiments import _paper5, pendulum

    cfg = pendulum.Config()
    dist = np.random.default_rng(5).uniform(-0.02, 0.02, (80, 1))
    pend = nanoctl.make_plant("pendulum")
    ref = _paper5.run_linear_trial(dyn=pend.dynamics, p=pend.params.as_array(),
                                   x0=np.array([0.5, 0.0]), dt=cfg.dt, substeps=cfg.substeps, n_steps=80, dist=dist,
                                   dist_mode=0, u_max=np.array([cfg.torque_bound]), K=pendulum.lqr_gain_of(cfg),
                                   wrap=True)
    traj = nanoctl.simulate(nanoctl.make_plant("pendulum"), nanoctl.make_controller("pendulum:lqr"),
                            x0=np.array([0.5, 0.0]), n_steps=80, dt=cfg.dt, substeps=cfg.substeps, disturbance=dist)
    np.testing.assert_array_equal(traj["x"], ref["X"][:80])
    np.testing.assert_array_equal(traj["u"], ref["U"])


@pytest.mark.parametrize("name", list(__import__("nanoctl._catalog", fromlist=["x"]).CONTROLLER_NAMES))
def test_every_named_controller_closes_the_loop(name):
    exp = name.split(":")[0]
    plant = nanoctl.make_plant(exp)
    ctrl = nanoctl.make_controller(name)
    dt = {"pendulum": 0.05, "two_link": 1e-3, "pickup": 1e-6}[exp]
    if exp == "pickup":
        x0 = plant.params.initial_state()
    else:
        x0 = np.array([0.2, 0.0]) if exp == "pendulum" else np.deg2rad([10.0, 10.0, 0.0, 0.0])
    traj = nanoctl.simulate(plant, ctrl, x0=x0, n_steps=20, dt=dt, rng=np.random.default_rng(0))
    assert traj["x"].shape == (20, plant.n_states) and np.all(np.isfinite(traj["u"]))


@pytest.mark.parametrize("bad, match", [
    ("lqr", "a controller must be"),
    (object(), "got object"),
    (np.ones(3), "got ndarray"),
    (control.ss([], [], [], np.ones((1, 3)), 0.05), "plant 'pendulum' gives 2 measurements"),
    (control.ss([], [], [], np.ones((1, 2)), 0.1), "discrete at dt = 0.1 s"),
    (lambda t: 0.0, "must accept \\(t, y\\)"),
    (lambda t, y: [1.0, 2.0], "returned u of shape \\(2,\\)"),
], ids=["string", "object", "vector", "wrong-shape", "wrong-dt", "arity", "u-shape"])
def test_bad_controllers_are_config_errors(bad, match):
    with pytest.raises(nanoctl.ConfigError, match=match):
        nanoctl.simulate(nanoctl.make_plant("pendulum"), bad, x0=np.zeros(2), n_steps=3, dt=0.05)


@pytest.mark.parametrize("call, match", [
    (lambda: nanoctl.make_plant("pendulum", mass=1.0), "unknown parameter\\(s\\) \\['mass'\\]"),
    (lambda: nanoctl.make_plant("pendulum", m=-1.0), "`m` must be > 0"),
    (lambda: nanoctl.make_plant("rocket"), "unknown plant 'rocket'"),
    (lambda: nanoctl.make_controller("lqr"), "experiment:controller"),
    (lambda: nanoctl.make_controller("pendulum:lqr", dtt=0.1), "unknown configuration key 'dtt'"),
    (lambda: nanoctl.make_controller("pushing:pd"), "runs only inside its experiment"),
    (lambda: nanoctl.simulate(nanoctl.make_plant("pendulum"), np.zeros((1, 2)), x0=np.zeros(3), n_steps=2,
                              dt=0.1), "`x0` must have shape \\(2,\\)"),
    (lambda: nanoctl.simulate(nanoctl.make_plant("pendulum"), np.zeros((1, 2)), x0=np.zeros(2), n_steps=2,
                              dt=-0.1), "`dt` must be > 0"),
], ids=["param-name", "param-range", "plant-name", "ctrl-form", "ctrl-key", "ctrl-experiment-only", "x0", "dt"])
def test_bad_names_and_values_are_config_errors(call, match):
    with pytest.raises(nanoctl.ConfigError, match=match):
        call()


def test_every_plant_has_a_record():
    for name in ("pendulum", "two_link", "pickup", "afm_pushing", "pushing:afm_pushing", "pushing_rl:afm_pushing"):
        plant = nanoctl.make_plant(name)
        assert isinstance(plant, nanoctl.Plant)
        assert len(plant.state_names) == plant.n_states


def test_pickup_events_are_declared_by_the_plant_and_recorded():
    # constant downward force on the probe from 5 um above the ball: it falls, touches, presses
    plant = nanoctl.make_plant("pickup", initial_gap=5e-6)
    x0 = plant.params.initial_state()
    traj = nanoctl.simulate(plant, lambda t, y: [-1e-4, 0.0, 0.0], x0=x0, n_steps=400, dt=1e-6, substeps=5)
    ev = traj.events
    assert set(ev) == {"contact_time_s", "capture_time_s", "captured", "loss_time_s", "damage_time_s",
                       "peak_contact_force_N"}
    # free fall under (1e-4 N + m_p g) / m_p = 19.81 m/s^2: 5 um takes sqrt(2 * 5e-6 / 19.81) = 0.71 ms > 0.4 ms,
    # so no contact within the run; with 100x the force (1000 m/s^2): sqrt(1e-5 / 1000) = 0.1 ms
    assert ev["contact_time_s"] is None
    traj = nanoctl.simulate(plant, lambda t, y: [-1e-2, 0.0, 0.0], x0=x0, n_steps=400, dt=1e-6, substeps=5)
    assert traj.events["contact_time_s"] == pytest.approx(1.0e-4, rel=0.05)
    assert nanoctl.simulate(nanoctl.make_plant("pendulum"), np.zeros((1, 2)), x0=np.zeros(2), n_steps=2,
                            dt=0.1).events == {}


def test_working_designs_are_refused_by_name_with_the_way_to_run_them():
    """The experiments' model-learning critics run in their own loop: make_controller says so, and the
    `_tracking` name gives paper 5's critic with the settings of the experiment's row of that name."""
    from nanoctl.control.adaptive_critic import AdaptiveCriticConfig

    for name in ("pendulum:state_feedback", "two_link:output_feedback"):
        with pytest.raises(nanoctl.ConfigError, match="own compiled loop.*_tracking"):
            nanoctl.make_controller(name)
    assert isinstance(nanoctl.make_controller("pendulum:state_feedback_tracking"), AdaptiveCriticConfig)
    assert isinstance(nanoctl.make_controller("two_link:state_feedback_as_printed"), AdaptiveCriticConfig)
