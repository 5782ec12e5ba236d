"""Parameter sweeps of an experiment: every grid point x seed one task, on any executor.

One job: expand ``--grid KEY=V1,V2`` into points, run each point and seed through
:func:`nanoctl.experiments.registry.run_experiment` on an executor (:mod:`nanoctl.experiments.executor`),
and write the table, the netCDF and the figure:

- ``DIR/sweep.csv``: one row per point and seed: the grid keys, ``seed``, ``status``, ``message``, then
  every numeric leaf of the summary's results under its dotted name (``controllers.lqr.cost_total``;
  booleans as 0/1). It depends only on the configuration and the seeds: the numbers are written with
  ``repr`` (every bit), and are the same whichever executor ran them;
- ``DIR/sweep_timings.csv``: the wall-clock figures (each run's ``wall_time_s`` and any leaf that is a
  measured time: ``timing.*``, ``elapsed_s``, ...);
- ``DIR/sweep.nc``: each result column as a variable over the grid keys and ``seed`` (CF-1.10 attributes);
- ``DIR/sweep.png``: the main figures (the costs) against the first grid key, mean over seeds;
- ``DIR/runs/p<point>_s<seed>/``: each run's own outputs (summary.json, figures, data).

A point that fails (bad value, exception in the run) is a row with ``status = "failed"`` and its
message; the others go on. Keys that the experiment does not know fail before anything runs.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nanoctl.config import parse_value
from nanoctl.errors import ConfigError

__all__ = ["parse_grid", "SweepTask", "run_task", "sweep", "flatten_numeric", "is_timing_key", "META_KEYS"]

#: summary keys that describe the run rather than its results
META_KEYS = ("experiment", "title", "paper", "seed", "quick", "version", "config", "status", "message",
             "wall_time_s", "claims", "tables", "figures", "notes")
_TIMING_PARTS = ("timing", "wall_time", "elapsed", "compile_s", "runtime")


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets and quotes (``a,[1,2],b`` -> three values)."""
    out, depth, cur, quote = [], 0, [], None
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur))
    return [s.strip() for s in out]


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """``["a.b=1,2", "c=x,y"]`` -> ``{"a.b": [1, 2], "c": ["x", "y"]}`` (values parsed as YAML, like ``--set``)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--grid expects KEY=V1,V2,..., got {item!r}.")
        key, _, raw = item.partition("=")
        key = key.strip()
        if not key or key in grid:
            raise ConfigError(f"--grid {item!r}: the key must be non-empty and given once.")
        vals = [parse_value(v) for v in _split_top(raw)]
        if not raw.strip() or any(v is None or v == "" for v in vals):
            raise ConfigError(f"--grid {key}: every value must be non-empty, got {raw!r}.")
        grid[key] = vals
    return grid


@dataclass(frozen=True, slots=True)
class SweepTask:
    """One run of a sweep: a grid point (its index and values), a seed, where it writes."""

    experiment: str
    point: int
    values: tuple[tuple[str, Any], ...]
    seed: int
    quick: bool
    fixed: tuple[str, ...]  # --set overrides common to every point
    out: str


def flatten_numeric(obj: Any, prefix: str = "") -> dict[str, float | int]:
    """Every numeric leaf (int, float, bool as 0/1) of nested dicts and lists under its dotted name."""
    out: dict[str, float | int] = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(flatten_numeric(v, f"{prefix}{k}."))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            out.update(flatten_numeric(v, f"{prefix}{i}."))
    elif isinstance(obj, bool):
        out[prefix[:-1]] = int(obj)
    elif isinstance(obj, (int, float)):
        out[prefix[:-1]] = obj
    return out


def is_timing_key(name: str) -> bool:
    """Whether a dotted result name is a measured wall-clock figure (it goes to ``sweep_timings.csv``)."""
    return any(part in name for part in _TIMING_PARTS)


def run_task(task: SweepTask) -> dict[str, Any]:
    """Run one point and seed; never raises: a failure is ``status = "failed"`` with its message.

    Module-level so that process pools and Dask workers can run it.
    """
    import os

    from nanoctl.experiments.registry import Progress, run_experiment

    overrides = list(task.fixed) + [f"{k}={json.dumps(v)}" for k, v in task.values]
    before = os.environ.get("NANOCTL_WORKERS")
    os.environ["NANOCTL_WORKERS"] = "1"  # the experiment's own trial loops run serially inside a sweep task
    try:
        s = run_experiment(task.experiment, Path(task.out), quick=task.quick, seed=task.seed, overrides=overrides,
                           progress=Progress(quiet=True))
    except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
        return {"status": "failed", "message": f"{type(exc).__name__}: {exc}", "results": {}, "timings": {}}
    finally:
        if before is None:
            os.environ.pop("NANOCTL_WORKERS", None)
        else:
            os.environ["NANOCTL_WORKERS"] = before
    from nanoctl.experiments.registry import to_jsonable

    res = flatten_numeric(to_jsonable({k: v for k, v in s.items() if k not in META_KEYS}))
    timings = {k: v for k, v in res.items() if is_timing_key(k)}
    timings["wall_time_s"] = float(s.get("wall_time_s", math.nan))
    return {"status": s["status"], "message": s.get("message", ""),
            "results": {k: v for k, v in res.items() if not is_timing_key(k)}, "timings": timings}


def _tasks(experiment: str, grid: dict[str, list[Any]], seeds: Sequence[int], quick: bool, fixed: Sequence[str],
           out: Path) -> list[SweepTask]:
    keys = list(grid)
    tasks = []
    for p, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
        for sd in seeds:
            tasks.append(SweepTask(experiment=experiment, point=p, values=tuple(zip(keys, combo)), seed=int(sd),
                                   quick=quick, fixed=tuple(fixed), out=str(out / "runs" / f"p{p:03d}_s{sd}")))
    return tasks


def _check_keys(experiment: str, grid: dict[str, list[Any]], quick: bool, fixed: Sequence[str]) -> None:
    """Unknown keys fail the whole sweep before it runs (a bad value only fails its own points)."""
    from nanoctl.experiments.registry import load, resolve_config

    mod = load(experiment)
    resolve_config(mod, quick=quick, overrides=list(fixed))
    for k, vals in grid.items():
        for v in vals:
            try:
                resolve_config(mod, quick=quick, overrides=list(fixed) + [f"{k}={json.dumps(v)}"])
            except ConfigError as exc:
                if "unknown configuration key" in str(exc) or "is a value, not a section" in str(exc):
                    raise ConfigError(f"--grid {k}: {exc}") from None


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def sweep(experiment: str, grid: dict[str, list[Any]], *, out: str | Path, seeds: Sequence[int] = (0,),
          quick: bool = False, fixed: Sequence[str] = (), executor=None,
          progress: Callable[[int], Any] | None = None, figure: bool = True) -> list[dict[str, Any]]:
    """Run the sweep and write its files (module docstring); returns the rows of ``sweep.csv``.

    Parameters
    ----------
    experiment : str
        A name of :func:`nanoctl.experiments.registry.available`.
    grid : dict
        Dotted configuration key -> values (:func:`parse_grid`).
    seeds : sequence of int
        The seeds each point runs with.
    fixed : sequence of str
        ``KEY=VALUE`` overrides applied to every point (before the grid's).
    executor : Executor, optional
        Default: a local process pool on all cores.
    progress : callable, optional
        Called with the number of finished tasks as each task ends (a progress bar's ``update``).
    """
    from nanoctl.experiments.executor import ProcessExecutor

    if not grid:
        raise ConfigError("sweep: give at least one --grid KEY=V1,V2.")
    if not seeds:
        raise ConfigError("sweep: --seeds must be >= 1.")
    out = Path(out)
    _check_keys(experiment, grid, quick, fixed)
    tasks = _tasks(experiment, grid, seeds, quick, fixed, out)
    out.mkdir(parents=True, exist_ok=True)
    ex = executor if executor is not None else ProcessExecutor()
    results = ex.map(run_task, tasks, on_done=(lambda i, r: progress(1)) if progress else None)
    keys = list(grid)
    rows, trows = [], []
    for t, r in zip(tasks, results):
        vals = dict(t.values)
        head = {**{k: vals[k] for k in keys}, "seed": t.seed, "status": r["status"], "message": r["message"]}
        rows.append({**head, **r["results"]})
        trows.append({**{k: vals[k] for k in keys}, "seed": t.seed, **r["timings"]})
    _write_csv(out / "sweep.csv", rows, fixed_cols=keys + ["seed", "status", "message"])
    _write_csv(out / "sweep_timings.csv", trows, fixed_cols=keys + ["seed", "wall_time_s"])
    _write_netcdf(out / "sweep.nc", experiment, grid, list(seeds), rows, quick=quick, fixed=fixed)
    if figure:
        _write_figure(out / "sweep.png", experiment, grid, rows)
    return rows


def _columns(rows: list[dict[str, Any]], fixed_cols: list[str]) -> list[str]:
    rest = sorted({k for r in rows for k in r} - set(fixed_cols))
    return fixed_cols + rest


def _write_csv(path: Path, rows: list[dict[str, Any]], *, fixed_cols: list[str]) -> None:
    cols = _columns(rows, fixed_cols)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r.get(c)) for c in cols])


def _coord(vals: list[Any]):
    import numpy as np

    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return np.asarray(vals, dtype=float)
    return np.asarray([_fmt(v) for v in vals], dtype=object)


def _write_netcdf(path: Path, experiment: str, grid, seeds, rows, *, quick: bool, fixed) -> None:
    import numpy as np
    import xarray as xr

    from nanoctl import __version__

    keys = list(grid)
    dims = [f"grid_{i}" for i in range(len(keys))] + ["seed"]
    shape = [len(grid[k]) for k in keys] + [len(seeds)]
    cols = [c for c in _columns(rows, keys + ["seed", "status", "message"]) if c not in keys + ["seed", "status",
                                                                                                 "message"]]
    index = {}
    for p, combo in enumerate(itertools.product(*(range(len(grid[k])) for k in keys))):
        for j, sd in enumerate(seeds):
            index[(p, sd)] = tuple(combo) + (j,)
    data = {}
    for c in cols:
        a = np.full(shape, np.nan)
        for n, r in enumerate(rows):
            v = r.get(c)
            if v is not None:
                a[index[(n // len(seeds), r["seed"])]] = float(v)
        data[c.replace("/", "_")] = xr.DataArray(a, dims=dims, attrs={"long_name": c, "units": "1",
                                                    "comment": "units as in the experiment's summary"})
    ok = np.zeros(shape, dtype=np.int8)
    for n, r in enumerate(rows):
        ok[index[(n // len(seeds), r["seed"])]] = 1 if r["status"] == "ok" else 0
    data["ok"] = xr.DataArray(ok, dims=dims, attrs={"long_name": "run finished with status ok", "units": "1"})
    coords = {f"grid_{i}": (f"grid_{i}", _coord(grid[k]), {"long_name": k}) for i, k in enumerate(keys)}
    coords["seed"] = ("seed", np.asarray(seeds, dtype=np.int64), {"long_name": "seed of the run"})
    ds = xr.Dataset(data, coords=coords)
    import sys

    ds.attrs.update({"Conventions": "CF-1.10", "title": f"nanoctl sweep of {experiment}",
                     "source": f"nanoctl {__version__}", "nanoctl_version": __version__,
                     "history": " ".join(sys.argv), "nanoctl_grid": json.dumps(grid),
                     "nanoctl_fixed_overrides": json.dumps(list(fixed)), "quick": int(quick),
                     "grid_keys": json.dumps(keys)})
    # variable names with dots are valid netCDF-4 names
    ds.to_netcdf(path, engine="h5netcdf")


def main_columns(rows: list[dict[str, Any]], limit: int = 6) -> list[str]:
    """The cost columns (means), the figures a sweep is plotted by."""
    cols = sorted({k for r in rows for k in r})
    pick = [c for c in cols if c.split(".")[-1] in ("cost_total", "cost_beyond_gravity", "cost", "mean")
            and "cost" in c and "all_units" not in c and "runs." not in c and "ablation" not in c]
    return pick[:limit]


def _write_figure(path: Path, experiment: str, grid, rows) -> None:
    import numpy as np

    from nanoctl.experiments.plotting import new_figure, save_figure

    cols = main_columns(rows)
    k0 = next(iter(grid))
    x = grid[k0]
    xs = np.arange(len(x))
    fig, ax = new_figure(max(1, len(cols)), 1, height=2.0)
    others = [k for k in grid if k != k0]
    for i, c in enumerate(cols or [None]):
        a = ax[i, 0]
        if c is None:
            a.text(0.5, 0.5, "no cost column in the results", ha="center")
            continue
        for combo in itertools.product(*(grid[k] for k in others)):
            sel = dict(zip(others, combo))
            ys = []
            for v in x:
                vals = [r.get(c) for r in rows if r[k0] == v and all(r[k] == sel[k] for k in others)]
                vals = [float(q) for q in vals if q is not None]
                ys.append(np.mean(vals) if vals else np.nan)
            a.plot(xs, ys, "o-", label=", ".join(f"{k}={sel[k]}" for k in others) or None)
        a.set_ylabel(c.replace("controllers.", ""), fontsize=6)
        a.set_xticks(xs, [_fmt(v) for v in x])
        if others:
            a.legend(fontsize=6)
    ax[-1, 0].set_xlabel(k0)
    ax[0, 0].set_title(f"sweep of {experiment}: mean over seeds")
    save_figure(fig, path)
