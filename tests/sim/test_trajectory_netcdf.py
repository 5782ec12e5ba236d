"""netCDF files: CF-1.10 attributes read back with xarray, provenance (version, configuration, seed, command)."""

import json

import numpy as np
import pytest

xr = pytest.importorskip("xarray")

from nanoctl import __version__  # noqa: E402
from nanoctl.sim.trajectory import Trajectory, provenance, seed_of  # noqa: E402


def _traj(**kw):
    t = np.arange(4) * 0.5
    x = np.column_stack([t, 2 * t])
    return Trajectory(t=t, signals={"x": x, "F": 3 * t, "q": np.ones((4, 2))},
                      units={"x": ("rad", "rad/s"), "F": "N m", "q": ("rad", "rad")}, **kw)


def test_cf_attributes_and_columns_of_different_units(tmp_path):
    p = _traj(seed=11, config={"dt": 0.5}).to_netcdf(tmp_path / "a.nc")
    ds = xr.open_dataset(p, engine="h5netcdf")
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds["time"].attrs["standard_name"] == "time" and ds["time"].attrs["units"] == "s"
    # x has columns in rad and rad/s: one variable each (one CF unit per variable), values kept
    assert ds["x_0"].attrs["units"] == "rad" and ds["x_1"].attrs["units"] == "rad/s"
    np.testing.assert_array_equal(ds["x_1"].values, 2 * np.arange(4) * 0.5)
    assert ds["F"].attrs == {"units": "N m", "long_name": "applied torque"}
    assert ds["q"].dims == ("time", "q_dim") and ds["q"].attrs["units"] == "rad"  # same unit: one 2-D variable
    for v in ds.data_vars.values():
        assert v.attrs["long_name"] and v.attrs["units"]
    assert ds.attrs["nanoctl_version"] == __version__ and ds.attrs["source"] == f"nanoctl {__version__}"
    assert ds.attrs["seed"] == 11
    assert json.loads(ds.attrs["nanoctl_config"]) == {"dt": 0.5}
    ds.close()


def test_provenance_block_supplies_config_seed_and_command(tmp_path):
    with provenance(config={"trials": 3}, seed=42, command="nanoctl reproduce pendulum --seed 42"):
        p = _traj().to_netcdf(tmp_path / "b.nc")
    ds = xr.open_dataset(p, engine="h5netcdf")
    assert ds.attrs["seed"] == 42 and json.loads(ds.attrs["nanoctl_config"]) == {"trials": 3}
    assert ds.attrs["history"].endswith(": nanoctl reproduce pendulum --seed 42")
    ds.close()
    ds = xr.open_dataset(_traj().to_netcdf(tmp_path / "c.nc"), engine="h5netcdf")
    assert ds.attrs["seed"] == "none"  # not -1: no seed was given
    ds.close()


def test_seed_of_a_seeded_generator():
    assert seed_of(np.random.default_rng(1234)) == 1234
    assert seed_of(np.random.default_rng(np.random.SeedSequence(7).spawn(2)[1])) == 7  # the root seed
    assert seed_of(object()) is None


def test_readme_simulate_records_the_seed_and_per_state_units(tmp_path):
    from nanoctl.control.adaptive_critic import AdaptiveCriticConfig
    from nanoctl.plants.pendulum import make_pendulum
    from nanoctl.sim.affine_loop import simulate

    ctrl = AdaptiveCriticConfig(dt=0.05, wrap_angle=True, u_max=(5.0,))
    tr = simulate(make_pendulum(), ctrl, x0=np.array([np.pi, 0.0]), n_steps=5, rng=np.random.default_rng(3))
    ds = xr.open_dataset(tr.to_netcdf(tmp_path / "r.nc"), engine="h5netcdf")
    assert ds.attrs["seed"] == 3
    assert ds["x_0"].attrs["units"] == "rad" and ds["x_1"].attrs["units"] == "rad/s"
    assert ds["u"].attrs["units"] == "N m"
    ds.close()


def test_cli_simulate_writes_resolved_configuration_and_seed(tmp_path):
    from nanoctl.cli.main import main

    cfg = tmp_path / "pend.toml"
    cfg.write_text('experiment = "pendulum"\ncontroller = "lqr"\nduration_s = 2.0\n')
    out = tmp_path / "run"
    assert main(["simulate", str(cfg), "--out", str(out), "--seed", "9", "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["config"]["controller"] == "lqr" and s["config"]["duration_s"] == 2.0
    assert s["config"]["dt"] == 0.05 and s["config"]["trials"] == 100  # defaults resolved, not only what was given
    with xr.open_dataset(out / "trajectory.nc", engine="h5netcdf") as ds:
        assert ds.attrs["seed"] == 9 and ds.attrs["Conventions"] == "CF-1.10"
        assert json.loads(ds.attrs["nanoctl_config"])["controller"] == "lqr"
        assert ds["theta"].attrs["long_name"] == "pendulum angle from upright"
