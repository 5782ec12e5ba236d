"""``nanoctl config NAME``: every key with its default as commented TOML, read back by ``reproduce --config``."""

import tomllib
from unittest import mock

import pytest

from nanoctl.cli.main import main
from nanoctl.config import describe_fields
from nanoctl.experiments import registry


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, prefix + k + "."))
        else:
            out[prefix + k] = v
    return out


@pytest.mark.parametrize("name", registry.available())
def test_config_is_toml_with_every_key_and_its_default(name, capsys):
    assert main(["config", name]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    assert data.pop("experiment") == name
    flat = _flatten(data)
    defaults = _flatten(registry.load(name).Config().model_dump(mode="json"))
    none_keys = {k for k, v in defaults.items() if v is None}
    assert set(flat) == set(defaults) - none_keys
    for k in none_keys:  # TOML has no null: such keys are commented out, with their meaning
        assert f"# {k.rsplit('.', 1)[-1]} = (none by default)" in text
    for k, v in flat.items():
        assert v == defaults[k], k


def test_pendulum_config_comments_every_key_with_unit_and_meaning(capsys):
    main(["config", "pendulum"])
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "=" in ln and not ln.startswith(("#", "experiment"))]
    assert len(lines) == len(describe_fields(registry.load("pendulum").Config))
    assert all("  # " in ln for ln in lines), [ln for ln in lines if "  # " not in ln]
    assert any(ln.startswith("dt = 0.05  # [s]") for ln in lines)


def test_reproduce_reads_the_config_file(tmp_path, capsys):
    main(["config", "pendulum"])
    text = capsys.readouterr().out.replace("\ntrials = 100 ", "\ntrials = 3 ")
    f = tmp_path / "p.toml"
    f.write_text(text)
    seen = {}

    def fake_run(name, out, *, cfg, **kw):
        seen[name] = cfg
        return {"experiment": name, "paper": "paper 5", "status": "ok", "message": "", "wall_time_s": 0.0,
                "seed": 0, "version": "x", "claims": []}

    with mock.patch.object(registry, "run_experiment", fake_run):
        assert main(["reproduce", "pendulum", "--config", str(f), "--set", "sweep_trials=4", "--out",
                     str(tmp_path / "o"), "--quiet"]) == 0
    assert seen["pendulum"].trials == 3 and seen["pendulum"].sweep_trials == 4


def test_misspelt_set_key_suggests_the_right_one(tmp_path, capsys):
    assert main(["reproduce", "pendulum", "--set", "trails=3", "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'trials'?" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
