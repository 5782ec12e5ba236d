"""Every experiment's quick summary equals the stored copy made before the simulator was unified.

Golden numbers: ``tests/experiments/golden/<name>.json``, the numeric leaves of ``summary.json`` of
``nanoctl reproduce <name> --quick --seed 0`` (provenance and history inside each file; written by
``golden/make_golden.py``): first made at 24fccfa and kept bit-identical through the one-simulator refactoring,
regenerated where a change of results was deliberate or unavoidable (each file's history says when and why:
issue 13's new results; the sixth pass's small-matrix loops, whose last bits differ from BLAS's). The comparison
is exact: a refactoring keeps the arithmetic of every loop, so every figure must come out to the last bit; a
deliberate change of results regenerates the copy and says so in its history.
"""

import importlib.util
import json
import math
from pathlib import Path

import pytest

from nanoctl.experiments.registry import Progress, run_experiment

HERE = Path(__file__).resolve().parent / "golden"
_spec = importlib.util.spec_from_file_location("_make_golden", HERE / "make_golden.py")
_mg = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mg)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


@pytest.mark.slow
@pytest.mark.parametrize("name", _mg.NAMES, ids=_mg.NAMES)
def test_quick_summary_equals_golden_copy(name, tmp_path):
    gold = json.loads((HERE / f"{name}.json").read_text())
    assert gold["provenance"]["commit"] and gold["provenance"]["history"]
    run_experiment(name, tmp_path, quick=True, seed=0, progress=Progress(quiet=True))
    now = _mg.numeric_leaves(json.loads((tmp_path / name / "summary.json").read_text()))
    want = gold["values"]
    assert sorted(now) == sorted(want), (sorted(set(now) ^ set(want)))[:10]
    diff = [(k, want[k], now[k]) for k in want if not _same(want[k], now[k])]
    assert not diff, f"{len(diff)} figures changed, first: {diff[:5]}"
