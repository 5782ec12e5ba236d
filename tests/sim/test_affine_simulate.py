"""The public paper-5 simulator on a user plant (the pendulum record) and on a bad plant/controller pairing."""

import numpy as np
import pytest

from nanoctl.control.adaptive_critic import AdaptiveCriticConfig
from nanoctl.errors import ConfigError, DivergenceError
from nanoctl.plants.pendulum import make_pendulum
from nanoctl.plants.two_link import make_two_link
from nanoctl.sim.affine_loop import simulate
from nanoctl.sim.noise import UniformNoise

CFG = AdaptiveCriticConfig(mapping="filtered", lam=0.5, alpha_a=1.0, wrap_angle=True, critic_rule="residual_gradient",
                           jbar_weight=0.01, anti_windup=True, u_max=(5.0,))


def test_simulate_balances_pendulum_and_records_units():
    tr = simulate(make_pendulum(), CFG, x0=np.array([np.pi, 0.0]), n_steps=300, rng=np.random.default_rng(0),
                  disturbance=UniformNoise(bound=0.02), substeps=2)
    assert tr.status == "ok" and tr["x"].shape == (300, 2)
    th = (tr["x"][:, 0] + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(th[-40:]) < 0.05)
    assert tr.units["u"] == ("N m",) and tr.units["x"] == ("rad", "rad/s")
    assert np.max(np.abs(tr["u"])) <= 5.0


def test_simulate_reports_divergence_with_step():
    tr = simulate(make_pendulum(), AdaptiveCriticConfig(wrap_angle=True), x0=np.array([np.pi, 0.0]), n_steps=300,
                  rng=np.random.default_rng(0), disturbance=UniformNoise(bound=0.02), x_bound=1e3)
    assert tr.status == "diverged" and "at step" in tr.message
    assert tr.t.shape[0] < 300
    with pytest.raises(DivergenceError, match=rf"at step \d+ \(kept: {tr.t.shape[0]} samples"):
        tr.raise_if_diverged()  # for a script that must not go on with a diverged run
    assert simulate(make_pendulum(), CFG, x0=np.array([np.pi, 0.0]), n_steps=5,
                    rng=np.random.default_rng(0)).raise_if_diverged().status == "ok"


def test_simulate_rejects_mismatched_plant():
    with pytest.raises(ConfigError, match="needs 2m = 2 states"):
        simulate(make_two_link(), CFG, x0=np.zeros(4), n_steps=10, rng=np.random.default_rng(0))


def test_readme_example_runs(tmp_path, monkeypatch):
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", readme, re.S)[0]
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)  # defined outside a file: the kernel compiles uncached
    assert ns["traj"].status == "ok" and (tmp_path / "mine.nc").exists()
    assert abs(ns["traj"]["x"][-1, 0]) < 0.05  # regulated to zero
