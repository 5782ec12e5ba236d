"""The README's first hour: its commands parse, write to their own folders, its paths exist in a clone,
and the cheap ones run."""

import re
import shlex
from pathlib import Path

from nanoctl.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def _using_it_commands() -> list[list[str]]:
    block = README.split("## Using it", 1)[1].split("```", 2)[1]
    cmds = []
    for line in block.strip().splitlines():
        line = line.split("#", 1)[0].split(">", 1)[0].strip()
        if line:
            argv = shlex.split(line)
            assert argv[0].endswith("nanoctl"), line
            cmds.append(argv[1:])
    return cmds


def test_using_it_commands_parse_and_write_to_their_own_folders():
    cmds = _using_it_commands()
    assert len(cmds) >= 5
    outs = []
    for argv in cmds:
        args = build_parser().parse_args(argv)
        if getattr(args, "out", None) is not None:
            outs.append(args.out)
    assert len(outs) == len(set(outs)) and "results" not in outs  # never over the demo's report


def test_readme_paths_exist_in_a_clone():
    paths = set(re.findall(r"`((?:\.\./|docs/|examples/|src/|benchmarks/|tests/|\.ci/)[^`\s]*)`", README))
    assert paths, "the README names no paths?"
    for p in paths:
        assert not p.startswith("../"), p  # outside the repository: a clone does not have it
        assert (ROOT / p.rstrip("/")).exists(), p


def test_cheap_readme_examples_run(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["list"]) == 0
    assert main(["config", "pendulum"]) == 0
    assert main(["simulate", "examples/pendulum.toml", "--out", str(tmp_path / "one"), "--quiet"]) == 0
    assert (tmp_path / "one" / "summary.json").is_file()


def test_torque_bound_below_mgl_is_explained():
    from nanoctl.experiments.registry import config_notes, load, resolve_config

    cfg = resolve_config(load("pendulum"), quick=True, overrides=["torque_bound=3"])
    (note,) = config_notes("pendulum", cfg)
    assert "m g l = 4.9" in note and "0 successes" in note  # 1/3 kg * 9.81 m/s^2 * 1.5 m = 4.905 N m
    assert config_notes("pendulum", resolve_config(load("pendulum"), quick=True, overrides=[])) == []
