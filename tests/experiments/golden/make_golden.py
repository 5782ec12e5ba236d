"""Write the golden copies of the experiments' quick summaries (numeric leaves only).

Usage: ``python tests/experiments/golden/make_golden.py RESULTS_DIR COMMIT`` where ``RESULTS_DIR`` holds
``<name>/summary.json`` from ``nanoctl reproduce pickup pushing pushing_rl pendulum two_link --quick``
(seed 0). The copies are what ``tests/experiments/test_golden.py`` compares every later run against.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

NAMES = ("pickup", "pushing", "pushing_rl", "pendulum", "two_link")
# not results: the resolved configuration, the package version and wall-clock timings
SKIP_TOP = {"config", "version", "wall_time_s", "wall_s", "elapsed_s", "timing", "quick", "seed"}


def numeric_leaves(summary: dict) -> dict[str, object]:
    """``{path: value}`` for every number, bool and null of the summary outside ``SKIP_TOP``."""
    out: dict[str, object] = {}

    def walk(o, path):
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, f"{path}/{k}")
        elif isinstance(o, list):
            for i, v in enumerate(o):
                walk(v, f"{path}[{i}]")
        elif o is None or isinstance(o, (bool, int, float)):
            out[path] = o

    for k, v in summary.items():
        if k not in SKIP_TOP:
            walk(v, f"/{k}")
    return out


def main(results: str, commit: str) -> None:
    here = Path(__file__).resolve().parent
    for name in NAMES:
        s = json.loads((Path(results) / name / "summary.json").read_text())
        doc = {"provenance": {"commit": commit, "command": f"nanoctl reproduce {name} --quick --seed 0",
                              "note": "numeric leaves of summary.json, config/version/timings left out"},
               "values": numeric_leaves(s)}
        (here / f"{name}.json").write_text(json.dumps(doc, indent=0, sort_keys=True) + "\n")
        print(name, len(doc["values"]))


if __name__ == "__main__":
    main(*sys.argv[1:3])
