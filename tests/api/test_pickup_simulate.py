"""The pick-up controllers of paper 1 close the loop through ``nanoctl.simulate``.

The reference is the pick-up experiment's own compiled loop (``experiments.pickup.closed_loop``, the loop the
reproduced figures come from): with the same controller, the same random input weights and no noise, the
trajectory of ``simulate`` must be the same to the last bits.
"""

import numpy as np
import pytest

import nanoctl
from nanoctl.errors import ConfigError
from nanoctl.experiments import pickup as pk

NAMES = ["pd", "robust", "critic", "critic_hgo", "adaptive"]


@pytest.mark.parametrize("name", NAMES)
def test_simulate_equals_the_experiments_loop(name):
    cfg = pk.Config()
    P = pk.plant_params(cfg)
    plant = nanoctl.make_plant("pickup")
    assert plant.params == P  # the experiment's plant is the default one
    n, sub, dt = 600, 5, cfg.sim.sample_time
    tr = nanoctl.simulate(plant, nanoctl.make_controller(f"pickup:{name}"), x0=P.initial_state(), n_steps=n,
                          dt=dt, rng=np.random.default_rng(7), substeps=sub)
    kind, _, c, s0 = pk.controller(cfg, name, np.random.default_rng(7))
    X, V, SIG, _, nd = pk.closed_loop(kind, c, s0, P.as_array(), P.initial_state(), np.zeros((n * sub, 2)),
                                      np.zeros((n, 4)), dt, sub, n)
    assert tr.status == "ok" and nd == n
    x = tr.signals["x"]
    assert x.shape == (n, 4)  # the states at the sample times t_k, k < n
    np.testing.assert_allclose(x, X[:n], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(tr.signals["u"][:, 0], P.m_p * V, rtol=1e-12, atol=0.0)  # F_ext = m_p v, (5.13)
    assert np.all(tr.signals["u"][:, 1:] == 0.0)  # the noise inputs are the disturbance's
    assert x[-1, 1] < 0.0  # the probe is moving down onto the sphere
    assert "contact_time_s" in tr.events  # the plant's events (contact, capture, loss, damage) are recorded


def test_settings_and_sample_time():
    slow = nanoctl.make_controller("pickup:pd", pd={"kv": 2.0})
    assert slow.config.kv == 2.0
    plant = nanoctl.make_plant("pickup")
    with pytest.raises(ConfigError, match="dt = 1e-06 s, the run for dt = 2e-06"):
        nanoctl.simulate(plant, slow, x0=plant.params.initial_state(), n_steps=3, dt=2e-6)
    with pytest.raises(ConfigError, match="pick-up plant"):
        nanoctl.simulate(nanoctl.make_plant("pendulum"), slow, x0=np.zeros(2), n_steps=3, dt=1e-6)
