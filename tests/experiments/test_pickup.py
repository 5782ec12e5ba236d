"""End-to-end and closed-loop tests of the ``pickup`` experiment (paper 1)."""

import json

import numpy as np
import pytest

from nanoctl._jit import pure
from nanoctl.config import apply_overrides, validate
from nanoctl.experiments import pickup as pk
from nanoctl.experiments.registry import run_experiment
from nanoctl.physics.adhesion import electrostatic_sphere


def _cfg(*overrides):
    return validate(pk.Config, apply_overrides(pk.Config().model_dump(mode="json"), list(overrides)))


def test_cost_units_hand_values():
    t = np.linspace(0.0, 1e-3, 11)
    e = np.full(11, 1e-6)
    v = np.full(11, 2.0)
    F = 1e-5 * v
    # si: (1e4 * 1e-12 + 1e6 * 4) * 1e-3 = 4000 + 1e-11
    assert pk.cost(t, e, v, F, Q=1e4, R=1e6, units="si") == pytest.approx(4000.0, rel=1e-12)
    assert pk.cost(t, e, 0 * v, F, Q=1e4, R=1e6, units="si") == pytest.approx(1e-11, rel=1e-9)
    # mm, ms, N: (1e4 * (1e-3)^2 + 1e6 * (2e-5)^2) * 1 = 0.01 + 0.0004
    assert pk.cost(t, e, v, F, Q=1e4, R=1e6, units="mm_ms_newton") == pytest.approx(0.0104, rel=1e-12)
    with pytest.raises(ValueError, match="units"):
        pk.cost(t, e, v, F, Q=1.0, R=1.0, units="furlong")


def test_pd_with_paper_gains_is_free_fall():
    # poles -5 and -1e-3 1/s: over 3.2 ms the probe falls under gravity, braked by v ~ -k_v D2_dot = k_v g t:
    # D2 = 100 um - (g + a_el) t^2 / 2 + k_v g t^3 / 6 = 100 - 50.23 - 0.013 + 0.27 um, a_el = F_el / m_p the
    # electrostatic pull (3.4) on the probe (2.5e-8 N / 1e-5 kg); next term k_v^2 g t^4 / 24 ~ 1 nm
    _, m = pk.simulate(_cfg("sim.noise_variance=0.0"), "pd", seed=0)
    t = 3.2e-3
    a_el = electrostatic_sphere(1e-4, 1e5, relative_permittivity=1e6) / 1e-5
    D2 = 100e-6 - 0.5 * (9.81 + a_el) * t**2 + 5 * 9.81 * t**3 / 6
    assert m["final_gap_error_m"] == pytest.approx(D2, rel=1e-4)
    assert m["contact_time_s"] is None and not m["captured"]


def test_critic_behaves_like_pd():
    # (5.41) learns r + k1 R, not F(X): the NN controller's cost stays within 0.3 % of the PD's
    c = _cfg()
    J_pd = pk.simulate(c, "pd", seed=3)[1]["cost"]
    J_nn = pk.simulate(c, "critic", seed=3)[1]["cost"]
    assert J_nn == pytest.approx(J_pd, rel=3e-3)


@pytest.mark.parametrize("name", ["pd", "robust", "critic", "critic_hgo", "adaptive"])
def test_step_halving_noise_free(name):
    a = pk.simulate(_cfg("sim.noise_variance=0.0"), name, seed=0)[1]
    b = pk.simulate(_cfg("sim.noise_variance=0.0", "sim.substeps=20"), name, seed=0)[1]
    assert a["cost"] == pytest.approx(b["cost"], rel=1e-6)  # found < 3e-9
    assert a["contact_time_s"] == b["contact_time_s"]


@pytest.mark.parametrize("name", ["robust", "adaptive"])
def test_step_halving_with_noise(name):
    # the force noise (same draws: held per 1 us sample) rattles the ball in its adhesion well; found < 5e-4
    a = pk.simulate(_cfg(), name, seed=0)[1]
    b = pk.simulate(_cfg("sim.substeps=20"), name, seed=0)[1]
    assert a["cost"] == pytest.approx(b["cost"], rel=2e-3)


@pytest.mark.parametrize("name", ["pd", "robust", "critic", "critic_hgo", "adaptive"])
def test_closed_loop_compiled_matches_pure(name):
    cfg = _cfg("sim.duration=1.5e-5", "plant.initial_gap=3e-9", "sim.substeps=4")
    P = pk.plant_params(cfg)
    p, x0 = P.as_array(), P.initial_state()
    kind, _, c, s0 = pk.controller(cfg, name, np.random.default_rng(0))
    n = 15
    W = pk.draw_noise(cfg, np.random.default_rng(1), n)
    Rho = np.full((n, 4), 1e-10)
    a = pk.closed_loop(kind, c, s0, p, x0, W, Rho, 1e-6, 4, n)
    b = pure(pk.closed_loop)(kind, c, s0, p, x0, W, Rho, 1e-6, 4, n)
    for u, w in zip(a[:4], b[:4]):
        np.testing.assert_allclose(u, w, rtol=1e-9, atol=1e-24)
    assert a[4] == b[4] == n


def test_same_seed_same_run_and_seeds_differ():
    c = _cfg("sim.duration=5e-4")
    a = pk.simulate(c, "robust", seed=7)[0]
    b = pk.simulate(c, "robust", seed=7)[0]
    d = pk.simulate(c, "robust", seed=8)[0]
    np.testing.assert_array_equal(a["D_1"], b["D_1"])
    assert not np.array_equal(a["D_1"], d["D_1"])


def test_quick_reproduce_writes_summary(tmp_path):
    s = run_experiment("pickup", tmp_path, quick=True, seed=0)
    assert s["status"] == "ok", s["message"]
    data = json.loads((tmp_path / "pickup" / "summary.json").read_text())
    for name in ("pd", "robust", "critic", "critic_hgo", "adaptive"):
        agg = data["controllers"][name]
        for key in ("cost", "capture_time_s", "peak_force_N", "force_tv_N"):
            assert set(agg[key]) >= {"mean", "std"}
        assert len(agg["captured_per_seed"]) == 2 and isinstance(agg["captured"], bool)
    assert data["controllers"]["pd"]["paper_cost"] == 539.45
    assert "m/s^2" in data["cost_units"]
    assert data["sensitivity"]["n_combinations"] == 48
    assert len(data["claims"]) >= 6
    titles = [c["claim"] for c in data["claims"]]
    for start in ("The robust controller applies the force without large oscillation",
                  "The NN controller avoids oscillation", "With the high-gain observer",
                  "The NN controller tolerates the force noise better"):
        assert any(t.startswith(start) for t in titles), start
    for f in data["figures"]:
        assert (tmp_path / "pickup" / f["file"]).stat().st_size > 1000


def test_cli_simulate_one(tmp_path):
    from nanoctl.cli.main import main

    cfg = tmp_path / "pickup.yaml"
    cfg.write_text("experiment: pickup\ncontroller: adaptive\nsim:\n  duration: 2.0e-3\nplant:\n  initial_gap: 2.0e-6\n")
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["controller"] == "adaptive" and s["status"] == "ok"
    assert s["contact_time_s"] is not None  # e ~ 2 um exp(-Lambda t) with Lambda = 5000 1/s: 0.1 nm at 2 ms
    assert (tmp_path / "o" / "trajectory.nc").stat().st_size > 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment: pickup\ncontroller: lqr\n")
    assert main(["simulate", str(bad), "--out", str(tmp_path / "b"), "--quiet"]) == 2
