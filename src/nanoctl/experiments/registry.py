"""The catalogue of experiments, and how one is run and written.

An experiment is a module ``nanoctl.experiments.<name>`` that defines

- ``NAME``, ``TITLE``, ``PAPER`` (e.g. ``"paper 5"``),
- ``Config``: a :class:`nanoctl.config.StrictModel` whose defaults are the paper's set-up,
- ``QUICK``: a dict of dotted overrides applied by ``--quick`` (shortened smoke run),
- ``PLANTS`` and ``CONTROLLERS``: dicts name -> one-line description (for ``nanoctl list``),
- ``run(cfg, out, *, seed, progress) -> dict``: does the work, writes data files and
  figures under ``out`` and returns the summary. The summary holds the experiment's own
  fields plus ``claims`` (list of :func:`claim` dicts), optionally ``tables``
  (list of ``{"title", "columns", "rows"}``), ``figures`` (list of ``{"file", "caption"}``,
  paths relative to ``out``) and ``notes`` (list of str).

Optionally ``simulate_one(data: dict, out, *, seed, progress) -> dict`` runs one
configured closed loop for ``nanoctl simulate``.

:func:`run_experiment` resolves the configuration (defaults, then ``--quick``,
then ``--set``), validates it, runs, and writes ``summary.json`` with the seed,
the resolved configuration and the package version. A run that fails midway
still writes its summary with ``status = "failed"`` and the message.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import time
import traceback
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from nanoctl import __version__
from nanoctl.config import apply_overrides, validate
from nanoctl.errors import ConfigError, NanoctlError
from nanoctl.sim.trajectory import provenance

__all__ = ["EXPERIMENTS", "available", "load", "claim", "run_experiment", "to_jsonable", "Progress",
           "resolve_config", "overrides_for", "resolve_simulate_config"]

# name -> module; only those whose module exists are listed (see `available`).
EXPERIMENTS: dict[str, str] = {
    "pickup": "nanoctl.experiments.pickup",  # paper 1
    "drift": "nanoctl.experiments.drift",  # paper 2
    "pushing": "nanoctl.experiments.pushing",  # paper 3
    "pushing_rl": "nanoctl.experiments.pushing_rl",  # paper 4
    "pendulum": "nanoctl.experiments.pendulum",  # paper 5
    "two_link": "nanoctl.experiments.two_link",  # paper 5
}


def available() -> list[str]:
    """Names of the experiments whose module is present, in paper order."""
    return [n for n, m in EXPERIMENTS.items() if importlib.util.find_spec(m) is not None]


def load(name: str) -> ModuleType:
    """Import an experiment module by name; unknown names are a :class:`ConfigError`."""
    if name not in available():
        raise ConfigError(f"unknown experiment '{name}'; available: {', '.join(available())}.")
    return importlib.import_module(EXPERIMENTS[name])


def claim(claim: str, paper: Any, ours: Any, holds: bool | None, explanation: str) -> dict[str, Any]:
    """One quantitative claim of a paper beside our figure (``holds`` None = not testable here)."""
    return {"claim": claim, "paper": paper, "ours": ours, "holds": holds, "explanation": explanation}


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, paths and non-finite floats for ``json.dump``."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


class Progress:
    """Progress bars (tqdm) that can be silenced with ``--quiet``."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet

    def bar(self, total: int, desc: str):
        """A tqdm bar (disabled when quiet); use as a context manager and call ``update(n)``."""
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, disable=self.quiet, leave=False, dynamic_ncols=True)

    def log(self, msg: str) -> None:
        """A one-line status message (suppressed when quiet)."""
        if not self.quiet:
            print(msg, flush=True)


def overrides_for(name: str, overrides: list[str] | tuple[str, ...]) -> list[str]:
    """The ``--set`` items that apply to experiment ``name``.

    ``NAME.key=value`` applies to experiment NAME only (prefix removed); items prefixed with another
    experiment's name are skipped; all others apply to every experiment.
    """
    out = []
    for item in overrides:
        head = item.split("=", 1)[0].split(".", 1)
        if len(head) == 2 and head[0] in EXPERIMENTS:
            if head[0] == name:
                out.append(item.split(".", 1)[1])
            continue
        out.append(item)
    return out


def resolve_config(mod: ModuleType, *, quick: bool, overrides: list[str] | tuple[str, ...]):
    """Defaults, then ``QUICK`` (if quick), then ``--set`` overrides (see :func:`overrides_for`); validated."""
    overrides = overrides_for(mod.NAME, overrides)
    data = mod.Config().model_dump(mode="json")
    if quick:
        data = apply_overrides(data, [f"{k}={json.dumps(v)}" for k, v in getattr(mod, "QUICK", {}).items()])
    data = apply_overrides(data, list(overrides))
    return validate(mod.Config, data)


def resolve_simulate_config(mod: ModuleType, data: dict[str, Any]) -> dict[str, Any]:
    """The configuration ``nanoctl simulate`` runs with: ``data`` validated by the experiment's single-run model.

    That model is the module's ``SimConfig`` or ``SimulateConfig`` (its ``Config`` plus ``controller``);
    the result holds every default, as JSON-compatible values.
    """
    model = getattr(mod, "SimConfig", None) or getattr(mod, "SimulateConfig", None) or mod.Config
    return validate(model, data).model_dump(mode="json")


def run_experiment(name: str, out_root: Path, *, quick: bool = False, seed: int = 0,
                   overrides: list[str] | tuple[str, ...] = (), progress: Progress | None = None) -> dict[str, Any]:
    """Run one experiment, write ``out_root/name/summary.json`` and return the summary."""
    mod = load(name)
    cfg = resolve_config(mod, quick=quick, overrides=overrides)
    progress = progress or Progress()
    out = Path(out_root) / name
    out.mkdir(parents=True, exist_ok=True)
    meta = {"experiment": name, "title": mod.TITLE, "paper": mod.PAPER, "seed": seed, "quick": quick,
            "version": __version__, "config": cfg.model_dump(mode="json")}
    t0 = time.perf_counter()
    try:
        with provenance(config=meta["config"], seed=seed):  # recorded in every netCDF file the run writes
            summary = mod.run(cfg, out, seed=seed, progress=progress)
        status, message = "ok", ""
    except NanoctlError as exc:
        summary, status, message = {}, "failed", str(exc)
    except Exception as exc:  # noqa: BLE001 - a run that fails midway keeps what it had
        summary, status, message = {}, "failed", f"{type(exc).__name__}: {exc}"
        (out / "error.txt").write_text(traceback.format_exc())
    meta.update({"status": status, "message": message, "wall_time_s": time.perf_counter() - t0})
    summary = {**meta, **summary}
    summary.setdefault("claims", [])
    with open(out / "summary.json", "w") as fh:
        json.dump(to_jsonable(summary), fh, indent=2, allow_nan=False)
    return summary
