"""The command line: list, bad input as one line + exit status 2, simulate from a file."""

import json

import pytest

from nanoctl.cli.main import main
from nanoctl.errors import ConfigError


def test_list_names_experiments_plants_controllers(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "pendulum" in out and "two_link" in out
    assert "plants (per experiment):" in out and "pendulum:state_feedback_tracking" in out and "pendulum:zero_control" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["reproduce", "nosuch"], "unknown experiment 'nosuch'"),
        (["reproduce", "pendulum", "--set", "trialz=3"], "unknown configuration key 'trialz'"),
        (["reproduce", "pendulum", "--set", "trials=-3"], "configuration key 'trials' = -3"),
        (["reproduce", "pendulum", "--set", "state_feedback.mapping=diagonal"], "state_feedback.mapping"),
        (["reproduce", "pendulum", "--set", "trials"], "--set expects KEY=VALUE"),
    ],
    ids=["unknown-experiment", "unknown-key", "out-of-range", "bad-literal", "no-equals"],
)
def test_bad_configuration_is_one_line_exit_2(argv, message, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def _simulate_toml(tmp_path, text):
    """``nanoctl simulate`` of the TOML ``text``; returns the exit status, summary and trajectory dataset."""
    import xarray as xr

    cfg = tmp_path / "pend.toml"
    cfg.write_text(text)
    out = tmp_path / "run"
    rc = main(["simulate", str(cfg), "--out", str(out), "--quiet"])
    s = json.loads((out / "summary.json").read_text())
    with xr.open_dataset(out / "trajectory.nc", engine="h5netcdf") as ds:
        return rc, s, ds.load()


def test_simulate_pendulum_from_toml(tmp_path, capsys):
    rc, s, ds = _simulate_toml(tmp_path, 'experiment = "pendulum"\ncontroller = "state_feedback"\nduration_s = 12.0\n')
    assert rc == 0
    assert s["success"] is True and s["status"] == "ok"
    assert ds["theta"].attrs["units"] == "rad" and ds.sizes["time"] == 240


def test_simulate_rejects_unknown_controller(tmp_path, capsys):
    cfg = tmp_path / "pend.yaml"
    cfg.write_text("experiment: pendulum\ncontroller: bang_bang\n")
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert "bang_bang" in capsys.readouterr().err


def test_simulate_missing_file(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_set_prefixed_by_experiment_applies_to_that_one_only():
    from nanoctl.experiments.registry import load, overrides_for, resolve_config

    items = ["pendulum.trials=7", "two_link.trials=3", "seedless=1"]
    assert overrides_for("pendulum", items) == ["trials=7", "seedless=1"]
    cfg = resolve_config(load("two_link"), quick=False, overrides=["pendulum.trials=7", "two_link.trials=3"])
    assert cfg.trials == 3


def test_invalid_config_of_a_later_experiment_fails_before_any_run(tmp_path, capsys):
    assert main(["reproduce", "pendulum", "two_link", "--set", "two_link.torque_bound=-1", "--out", str(tmp_path),
                 "--quiet"]) == 2
    assert not (tmp_path / "pendulum").exists()
    assert "torque_bound" in capsys.readouterr().err


def test_simulate_divergence_keeps_what_it_had(tmp_path, capsys):
    rc, s, ds = _simulate_toml(tmp_path, 'experiment = "pendulum"\ncontroller = "state_feedback_as_printed"\n')
    assert rc == 1
    assert s["status"] == "diverged" and "step" in s["message"]
    assert 0 < ds.sizes["time"] < 400  # the partial run up to the divergence


def test_set_with_a_section_named_like_an_experiment():
    """pushing_rl has a section 'drift': drift.speed is its key, drift.prediction.hours the drift experiment's."""
    from nanoctl.experiments.registry import load, overrides_for, resolve_config

    rl = load("pushing_rl")
    items = ["drift.speed=2e-10", "drift.prediction.hours=2"]
    both = ("pushing_rl", "drift")
    assert overrides_for("pushing_rl", items, rl.Config, both) == ["drift.speed=2e-10"]
    assert overrides_for("pushing_rl", items, rl.Config, ("pushing_rl",)) == items  # alone: both are its keys
    assert overrides_for("drift", items, load("drift").Config, both) == ["speed=2e-10", "prediction.hours=2"]
    assert resolve_config(rl, quick=False, overrides=items, running=both).drift.speed == 2e-10
    with pytest.raises(ConfigError, match="unknown configuration key 'drift.prediction'"):
        resolve_config(rl, quick=False, overrides=items, running=("pushing_rl",))


def test_list_into_a_closed_pipe_stops_quietly():
    """`nanoctl list | head -1`: the reader closes the pipe early; no traceback, status 141 (128 + SIGPIPE)."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "nanoctl", "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # as `head` does once it has its lines, here before the first write
    with proc.stderr:
        err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141
    assert "Traceback" not in err and err == ""
