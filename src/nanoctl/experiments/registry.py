"""The catalogue of experiments, and how one is run and written.

An experiment is a module (or package) ``nanoctl.experiments.<name>``, listed by its ``[name]`` table in
``catalog.toml``, that defines

- ``NAME``, and ``TITLE``, ``PAPER`` (e.g. ``"paper 5"``), ``PLANTS`` and ``CONTROLLERS`` (dicts
  name -> one-line description, for ``nanoctl list``) from its entry in ``catalog.toml``
  (:func:`describe`),
- ``Config``: a :class:`nanoctl.config.StrictModel` whose defaults are the paper's set-up,
- ``QUICK``: a dict of dotted overrides applied by ``--quick`` (shortened smoke run),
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
still writes its summary with ``status = "failed"`` and the message; one stopped by
Ctrl-C or SIGTERM writes ``status = "interrupted"`` and re-raises. A rerun into the
same folder first removes what an earlier run left there.

:func:`check_budget` estimates the memory and time a configuration needs and
refuses, before anything runs, one that cannot finish.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import os
import shutil
import sys
import threading
import time
import tomllib
import traceback
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from nanoctl import __version__
from nanoctl.config import apply_overrides, validate
from nanoctl.errors import ConfigError, NanoctlError
from nanoctl.sim.trajectory import provenance

__all__ = ["EXPERIMENTS", "available", "load", "claim", "describe", "run_experiment", "to_jsonable", "Progress",
           "resolve_config", "overrides_for", "check_budget", "config_notes", "is_interrupt", "interrupt_requested", "clear_stale",
           "write_interrupted_summary", "write_failed_summary"]

_CATALOG = Path(__file__).with_name("catalog.toml")

# name -> module, one per `[name]` table of catalog.toml, in its (paper) order: adding an experiment adds no
# line here; only those whose module exists are listed (see `available`).
EXPERIMENTS: dict[str, str] = {name: f"nanoctl.experiments.{name}"
                               for name in tomllib.loads(_CATALOG.read_text(encoding="utf-8"))}


def available() -> list[str]:
    """Names of the experiments whose module is present, in paper order."""
    return [n for n, m in EXPERIMENTS.items() if importlib.util.find_spec(m) is not None]


def load(name: str) -> ModuleType:
    """Import an experiment module by name; unknown names are a :class:`ConfigError`."""
    if name not in available():
        from nanoctl.config import suggest

        raise ConfigError(f"unknown experiment {name!r}{suggest(str(name), available())}; "
                          f"available: {', '.join(available())}.")
    return importlib.import_module(EXPERIMENTS[name])


def describe(name: str) -> tuple[str, str, dict[str, str], dict[str, str]]:
    """``(title, paper, plants, controllers)`` of experiment ``name`` from ``catalog.toml`` (one place for
    what ``nanoctl list`` prints; the dicts keep the file's order)."""
    with _CATALOG.open("rb") as fh:
        entry = tomllib.load(fh)[name]
    return entry["title"], entry["paper"], dict(entry["plants"]), dict(entry["controllers"])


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


# Set by the command line's SIGINT/SIGTERM handler; checked at every progress update and log line, so a
# run whose code swallowed the KeyboardInterrupt still stops at its next step.
_INTERRUPT: dict[str, Any] = {"signal": None}


def interrupt_requested() -> int | None:
    """The signal number of a pending Ctrl-C / SIGTERM, or None."""
    return _INTERRUPT["signal"]


def is_interrupt(exc: BaseException | None) -> bool:
    """Whether ``exc`` is (or was caused by) a KeyboardInterrupt.

    Ctrl-C while numba-compiled code runs surfaces as ``SystemError: CPUDispatcher(...) returned a
    result with an exception set`` whose ``__cause__``/``__context__`` is the KeyboardInterrupt.
    """
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return False


def _check_interrupt() -> None:
    if _INTERRUPT["signal"] is not None:
        raise KeyboardInterrupt


class _Bar:
    """A tqdm bar whose ``update`` also notices a pending interrupt."""

    def __init__(self, bar) -> None:
        self._bar = bar

    def update(self, n: int = 1) -> None:
        self._bar.update(n)
        _check_interrupt()

    def close(self) -> None:
        self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self._bar.close()

    def __getattr__(self, name: str):
        return getattr(self._bar, name)


class Progress:
    """Progress bars (tqdm, only when stderr is a terminal) that can be silenced with ``--quiet``."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet

    def bar(self, total: int, desc: str):
        """A tqdm bar (disabled when quiet or stderr is not a terminal); a context manager with ``update(n)``."""
        from tqdm import tqdm

        tty = hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
        return _Bar(tqdm(total=total, desc=desc, disable=self.quiet or not tty, leave=False, dynamic_ncols=True))

    def log(self, msg: str) -> None:
        """A one-line status message (suppressed when quiet)."""
        _check_interrupt()
        if not self.quiet:
            print(msg, flush=True)


def _is_own_key(model: Any, path: list[str]) -> bool:
    """Whether ``path`` (dotted key parts) names a key (or section) of ``model``."""
    for part in path:
        fields = getattr(model, "model_fields", None)
        if not fields or part not in fields:
            return False
        model = fields[part].annotation
    return True


def overrides_for(name: str, overrides: list[str] | tuple[str, ...], model: Any = None,
                  running: Any = ()) -> list[str]:
    """The ``--set`` items that apply to experiment ``name``.

    ``NAME.key=value`` applies to experiment NAME only (prefix removed); items prefixed with another
    experiment's name are skipped, except where this experiment (``model``, its Config) has a section of
    that name: ``pushing_rl`` has a ``drift`` section, so ``drift.speed=...`` is its key, while
    ``drift.prediction.hours=...`` goes to the ``drift`` experiment when that one is ``running`` too
    (else it is pushing_rl's, and an unknown key there). All others apply to every experiment.
    """
    out = []
    for item in overrides:
        key = item.split("=", 1)[0].strip()
        head = key.split(".", 1)
        if len(head) == 2 and head[0] in EXPERIMENTS:
            if head[0] == name:
                out.append(item.strip().split(".", 1)[1])
                continue
            section = model is not None and head[0] in getattr(model, "model_fields", {})
            if not section or (head[0] in running and not _is_own_key(model, key.split("."))):
                continue
        out.append(item)
    return out


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def resolve_config(mod: ModuleType, *, quick: bool, overrides: list[str] | tuple[str, ...],
                   file_data: dict[str, Any] | None = None, budget: bool = True, running: Any = ()):
    """Defaults, then ``QUICK`` (if quick), then ``file_data`` (a ``--config`` file), then ``--set`` overrides
    (see :func:`overrides_for`; ``running``: the experiments run together); validated, and (``budget``)
    checked by :func:`check_budget`.

    Errors name the experiment: ``pendulum: unknown configuration key 'trails' ... (did you mean 'trials'?)``.
    """
    overrides = overrides_for(mod.NAME, overrides, mod.Config, running)
    data = mod.Config().model_dump(mode="json")
    try:
        if quick:
            data = apply_overrides(data, [f"{k}={json.dumps(v)}" for k, v in getattr(mod, "QUICK", {}).items()])
        if file_data:
            data = _merge(data, file_data)
        data = apply_overrides(data, list(overrides))
        cfg = validate(mod.Config, data)
        if budget:
            check_budget(mod.NAME, cfg)
    except ConfigError as exc:
        raise ConfigError(f"{mod.NAME}: {exc}") from None
    return cfg


# ------------------------------------------------------------------ memory and time before running
#: Lower bound of the time of one RK4 sub-step of a closed loop (plant, controller, NN updates), measured
#: on a 2-core machine at 0.5-3 us; a lower bound, so only what certainly cannot finish is refused.
_STEP_S = 0.2e-6
#: Longest run accepted [s] and the share of the physical memory one run may plan to use.
MAX_RUN_S = 24 * 3600.0
_MEMORY_SHARE = 0.5
#: Bytes kept per sample of one trajectory (state, input, signals, NN norms: about 32 float64).
_BYTES_PER_SAMPLE = 32 * 8


def _physical_memory() -> float:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # not POSIX: assume 8 GiB
        return 8.0 * 2**30


def _samples(duration: float, dt: float, dkey: str, tkey: str) -> float:
    n = duration / dt
    if not n >= 2:
        raise ConfigError(f"'{dkey}' = {duration:g} s with '{tkey}' = {dt:g} s gives {n:.3g} samples; "
                          "at least 2 are needed (make the duration longer or the step shorter).")
    return n


def _work(name: str, cfg: Any, *, single: bool) -> tuple[float, float, float]:
    """(samples of the longest trajectory, RK4 sub-steps in all, bytes besides the trajectories)."""
    if name in ("pendulum", "two_link"):
        n = _samples(cfg.duration_s, cfg.dt, "duration_s", "dt")
        steps = n * cfg.substeps
        if single:
            return n, steps, 0.0
        runs = 6 * cfg.trials + 3 * 2 * cfg.optimum_max_iter
        if name == "pendulum":
            runs += 4 * len(cfg.torque_sweep) * cfg.sweep_trials + 7 * cfg.sweep_trials
        return n, steps * runs, 0.0
    if name == "pickup":
        n = _samples(cfg.sim.duration, cfg.sim.sample_time, "sim.duration", "sim.sample_time")
        runs = 1 if single else len(cfg.controllers) * cfg.sim.seeds + (40 * cfg.sensitivity.seeds
                                                                         if cfg.sensitivity.enabled else 0)
        return n, n * cfg.sim.substeps * runs, 0.0
    if name == "pushing":
        total = cfg.control.pre_s + cfg.sim.push_length / cfg.sim.speed + cfg.sim.hold_s
        n = _samples(total, min(cfg.sim.dt, cfg.control.fast_dt), "sim.push_length / sim.speed", "sim.dt")
        px = float(cfg.drift.image_size) ** 2 * (cfg.drift.n_images + 2) * 16
        return n, n * cfg.sim.substeps * (len(cfg.cases) + cfg.sim.claim_seeds), px
    if name == "pushing_rl":
        total = cfg.sim.pre_s + cfg.sim.push_length / cfg.sim.speed
        n = _samples(total, cfg.sim.dt, "sim.pre_s + sim.push_length / sim.speed", "sim.dt")
        runs = len(cfg.cases) + 4 * cfg.monte_carlo.seeds + 8
        return n, n * cfg.sim.substeps * runs, 0.0
    if name == "drift":
        e, pr = cfg.estimation, cfg.prediction
        frames = _samples(pr.hours * 3600.0, pr.interval_s, "prediction.hours", "prediction.interval_s")
        mem = 16.0 * max(float(e.image_px) ** 2 * e.n_frames, float(pr.image_px) ** 2 * frames) * 4
        # an FFT-based step costs about 20 ns per pixel and frame; counted as sub-steps of _STEP_S
        px_work = (float(e.image_px) ** 2 * e.n_frames * len(e.scenarios) + float(pr.image_px) ** 2 * frames) * 0.1
        return 0.0, px_work, mem
    return 0.0, 0.0, 0.0


def config_notes(name: str, cfg: Any) -> list[str]:
    """Plain-words notes on valid but telling settings (printed at the start, kept in the report's notes)."""
    notes = []
    if name == "pendulum":
        mgl = cfg.m * 9.81 * cfg.l  # the weight's largest moment, Sec. V.A, paper 5: m g l
        if 0 < cfg.torque_bound < mgl:
            notes.append(f"torque_bound = {cfg.torque_bound:g} N m is below m g l = {mgl:.3g} N m: no controller "
                         "here can swing the pendulum up (that needs energy pumping over several swings, which "
                         "none of the tracking designs of paper 5 does), so 0 successes are the expected result.")
    return notes


def check_budget(name: str, cfg: Any, *, single: bool = False) -> None:
    """Refuse a configuration whose estimated memory or time cannot be met, before anything runs.

    The estimate counts samples per trajectory (duration / sample time), RK4 sub-steps over all trials
    and bytes kept; ``single`` is one closed loop (``nanoctl simulate``). Raises :class:`ConfigError`
    saying how much, what is allowed and which keys to lower.
    """
    n, steps, extra = _work(name, cfg, single=single)
    mem, have = n * _BYTES_PER_SAMPLE * (1 if single else 2) + extra, _physical_memory()
    if not mem <= _MEMORY_SHARE * have:
        raise ConfigError(f"this configuration needs about {mem / 2**30:.3g} GiB ({n:.3g} samples per trajectory), "
                          f"more than the {_MEMORY_SHARE * have / 2**30:.3g} GiB allowed here (half the memory); "
                          "shorten the duration, lengthen the sample time or lower the image size.")
    secs = steps * _STEP_S
    if not secs <= MAX_RUN_S:
        raise ConfigError(f"this configuration needs at least {secs / 3600:.3g} h ({steps:.3g} integration steps), "
                          f"more than the {MAX_RUN_S / 3600:.0f} h allowed; lower the trials/seeds, the duration "
                          "or raise the sample time.")


def run_experiment(name: str, out_root: Path, *, quick: bool = False, seed: int = 0,
                   overrides: list[str] | tuple[str, ...] = (), progress: Progress | None = None,
                   cfg: Any = None) -> dict[str, Any]:
    """Run one experiment, write ``out_root/name/summary.json`` and return the summary.

    ``cfg`` (already resolved) skips :func:`resolve_config`. A KeyboardInterrupt (Ctrl-C, SIGTERM) is
    recorded as ``status = "interrupted"`` and re-raised.
    """
    mod = load(name)
    if cfg is None:
        cfg = resolve_config(mod, quick=quick, overrides=overrides)
    progress = progress or Progress()
    out = Path(out_root) / name
    clear_stale(out)
    out.mkdir(parents=True, exist_ok=True)
    meta = _meta(name, mod, cfg, seed=seed, quick=quick)
    advice = config_notes(name, cfg)
    for note in advice:
        progress.log(f"[nanoctl] note: {note}")
    t0 = time.perf_counter()
    running = {"meta": meta, "out": out, "t0": t0, "advice": advice, "written": False}
    _RUNNING["run"] = running
    try:
        with provenance(config=meta["config"], seed=seed):  # recorded in every netCDF file the run writes
            summary = mod.run(cfg, out, seed=seed, progress=progress)
        status, message = "ok", ""
        if _INTERRUPT["signal"] is not None:  # the run swallowed the interrupt
            raise KeyboardInterrupt
    except NanoctlError as exc:
        summary, status, message = {}, "failed", str(exc)
    except BaseException as exc:  # noqa: BLE001 - a run that fails midway keeps what it had
        if is_interrupt(exc) or _INTERRUPT["signal"] is not None:
            write_interrupted_summary()
            raise (exc if isinstance(exc, KeyboardInterrupt) else KeyboardInterrupt()) from None
        if not isinstance(exc, Exception):
            raise
        summary, status, message = {}, "failed", f"{type(exc).__name__}: {exc}"
        (out / "error.txt").write_text(traceback.format_exc())
    finally:
        if not running["written"]:  # done (or failed): the interrupt path has nothing left to write for it
            _RUNNING["run"] = None
    meta.update({"status": status, "message": message, "wall_time_s": time.perf_counter() - t0})
    return _write_summary(out, meta, summary, advice)


def _meta(name: str, mod: Any, cfg: Any, *, seed: int, quick: bool) -> dict[str, Any]:
    return {"experiment": name, "title": mod.TITLE, "paper": mod.PAPER, "seed": seed, "quick": quick,
            "version": __version__, "config": cfg.model_dump(mode="json")}


def write_failed_summary(name: str, out_root: Path, *, cfg: Any, seed: int, quick: bool, message: str,
                         wall_time_s: float = float("nan")) -> dict[str, Any]:
    """Write ``status = "failed"`` with ``message`` for an experiment whose run ended without a summary of its
    own (its lane process died: :mod:`nanoctl.experiments.lanes`), and return that summary."""
    out = Path(out_root) / name
    out.mkdir(parents=True, exist_ok=True)
    meta = {**_meta(name, load(name), cfg, seed=seed, quick=quick), "status": "failed", "message": message,
            "wall_time_s": wall_time_s}
    return _write_summary(out, meta, {}, config_notes(name, cfg))


def _write_summary(out: Path, meta: dict[str, Any], summary: dict[str, Any], advice: list[str]) -> dict[str, Any]:
    summary = {**meta, **summary}
    summary.setdefault("claims", [])
    if advice:
        summary["notes"] = advice + list(summary.get("notes", []))
    tmp = out / ".summary.json.tmp"
    with open(tmp, "w") as fh:
        json.dump(to_jsonable(summary), fh, indent=2, allow_nan=False)
    os.replace(tmp, out / "summary.json")  # never a half-written summary, even when the process is ended
    return summary


# The experiment being run (for the interrupt path, which may have to write its summary from another thread).
_RUNNING: dict[str, Any] = {"run": None}
_SUMMARY_LOCK = threading.Lock()


def write_interrupted_summary() -> None:
    """Write ``status = "interrupted"`` for the experiment being run (once; safe from any thread)."""
    with _SUMMARY_LOCK:
        run = _RUNNING.get("run")
        if run is None or run["written"]:
            return
        run["written"] = True
        sig = _INTERRUPT["signal"]
        meta = {**run["meta"], "status": "interrupted", "wall_time_s": time.perf_counter() - run["t0"],
                "message": f"stopped by {'SIGTERM' if sig == 15 else 'Ctrl-C (SIGINT)'} after "
                           f"{time.perf_counter() - run['t0']:.1f} s"}
        _write_summary(run["out"], meta, {}, run["advice"])


#: Files an earlier run of an experiment (or ``nanoctl simulate``) may have left in its folder.
_STALE = ("summary.json", "error.txt", "trajectory.nc", "trajectory.png")


def clear_stale(folder: Path) -> None:
    """Remove what an earlier run left in ``folder``: everything in it when it is an experiment's folder
    holding a nanoctl ``summary.json`` (it is ours), else only the files named in ``_STALE``."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    if (folder / "summary.json").is_file() and folder.name in EXPERIMENTS:
        for child in folder.iterdir():  # the folder itself stays (it may be a --out just made)
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)
            else:
                child.unlink()
        return
    for f in _STALE:
        if (folder / f).is_file():
            (folder / f).unlink()
