"""Write the golden copies of the experiments' quick summaries (numeric leaves only).

Usage: ``python tests/experiments/golden/make_golden.py RESULTS_DIR COMMIT [NOTE [NAME ...]]`` where
``RESULTS_DIR`` holds ``<name>/summary.json`` from ``nanoctl reproduce pickup pushing pushing_rl pendulum
two_link --quick`` (seed 0). The copies are what ``tests/experiments/test_golden.py`` compares every later run
against. Only the NAMEs given are rewritten (all by default); each keeps its history, with ``COMMIT: NOTE``
appended, and every changed figure is printed (old, new) for the record.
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


def main(results: str, commit: str, note: str = "regenerated", *names: str) -> None:
    here = Path(__file__).resolve().parent
    for name in names or NAMES:
        s = json.loads((Path(results) / name / "summary.json").read_text())
        path = here / f"{name}.json"
        old = json.loads(path.read_text()) if path.exists() else {"provenance": {}, "values": {}}
        history = old["provenance"].get("history", "")
        values = numeric_leaves(s)
        doc = {"provenance": {"commit": commit, "command": f"nanoctl reproduce {name} --quick --seed 0",
                              "note": "numeric leaves of summary.json, config/version/timings left out",
                              "history": f"{history}; {commit}: {note}" if history else f"{commit}: {note}"},
               "values": values}
        path.write_text(json.dumps(doc, indent=0, sort_keys=True) + "\n")
        changed = [(k, old["values"].get(k), v) for k, v in values.items()
                   if k not in old["values"] or json.dumps(old["values"][k]) != json.dumps(v)]  # NaN equals NaN
        print(name, len(values), "figures,", len(changed), "changed")
        for k, a, b in changed:
            print(f"  {k}: {a!r} -> {b!r}")


if __name__ == "__main__":
    main(*sys.argv[1:])
