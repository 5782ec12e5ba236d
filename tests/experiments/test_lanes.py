"""Lanes (``reproduce --jobs N``): whole experiments several at a time, each in a forked process.

The summaries must be the figures of one process (every experiment has its own seed): checked against the
golden copies of ``test_golden.py``; a lane that dies ends its experiment as failed and the others go on.
"""

import importlib.util
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from nanoctl.cli.main import main
from nanoctl.experiments.lanes import run_lanes

GOLDEN = Path(__file__).resolve().parent / "golden"
_spec = importlib.util.spec_from_file_location("_make_golden", GOLDEN / "make_golden.py")
_mg = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mg)


def _same(a, b) -> bool:
    return (type(a) is type(b) and a == b) or (isinstance(a, float) and isinstance(b, float)
                                               and math.isnan(a) and math.isnan(b))


def _work(name: str, pause: float = 0.0) -> dict:
    # randomness from the name's own seed, as every experiment draws its own: the lane it runs in is irrelevant
    rng = np.random.default_rng(sum(map(ord, name)))
    time.sleep(pause)  # long enough that every lane takes some
    return {"name": name, "pid": os.getpid(), "x": float(rng.standard_normal(1000).sum()),
            "workers": os.environ.get("NANOCTL_WORKERS")}


def test_every_experiment_once_with_its_own_result():
    names = [f"e{i}" for i in range(7)]
    started, done = [], []
    out = run_lanes(names, lambda n: _work(n, 0.3), lanes=3, on_start=started.append, on_done=lambda n, r: done.append(n))
    assert sorted(out) == sorted(names) and sorted(started) == sorted(names) and sorted(done) == sorted(names)
    for n in names:
        assert out[n]["name"] == n and out[n]["x"] == _work(n)["x"]  # the same number as in this process
        assert out[n]["workers"] == "1"  # the experiment's trials stay in its lane
    pids = {r["pid"] for r in out.values()}
    assert os.getpid() not in pids and 1 < len(pids) <= 3


def test_a_lane_that_dies_fails_its_experiment_only():
    def run_one(name):
        if name == "bad":
            os._exit(9)  # killed without a word (as by the out-of-memory killer)
        return _work(name)

    lost = {}
    out = run_lanes(["a", "bad", "b", "c"], run_one, lanes=2,
                    on_lost=lambda n, msg: lost.setdefault(n, msg))
    assert list(lost) == ["bad"] and "exit code 9" in lost["bad"]
    assert out["bad"] == lost["bad"]
    assert all(out[n]["x"] == _work(n)["x"] for n in "abc")


@pytest.mark.slow
def test_two_experiments_at_once_give_the_golden_figures(tmp_path):
    assert main(["reproduce", "pickup", "pushing_rl", "--quick", "--jobs", "2", "--quiet",
                 "--out", str(tmp_path)]) == 0
    for name in ("pickup", "pushing_rl"):
        want = json.loads((GOLDEN / f"{name}.json").read_text())["values"]
        now = _mg.numeric_leaves(json.loads((tmp_path / name / "summary.json").read_text()))
        diff = [(k, want[k], now.get(k)) for k in want if not _same(want[k], now.get(k))]
        assert not diff, f"{name}: {len(diff)} figures differ from one process, first: {diff[:3]}"
    assert "## pickup:" in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("bad", ["0", "-1", "two"])
def test_bad_jobs_is_one_line_exit_2(bad, capsys):
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "pickup", "--jobs", bad])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--jobs" in err and "Traceback" not in err
