"""The record of one closed-loop run: time, named signals with units, status.

A :class:`Trajectory` is frozen and time-first (``signals[name]`` has shape
``(n_steps,)`` or ``(n_steps, k)``). A run that diverged keeps what it had:
``status = "diverged"`` and a message naming the signal and the step
(STYLE.md, Sec. 4). :func:`first_nonfinite` finds that step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

__all__ = ["Trajectory", "first_nonfinite", "truncate_at_divergence"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Trajectory:
    """Time series of one run."""

    t: NDArray[np.float64]  # [s], shape (n_steps,)
    signals: Mapping[str, NDArray[np.float64]]
    units: Mapping[str, str]
    status: str = "ok"  # "ok" or "diverged"
    message: str = ""
    seed: int | None = None
    config: Mapping[str, Any] = field(default_factory=dict)
    events: Mapping[str, Any] = field(default_factory=dict)  # the plant's events of this run (Plant.events)

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        for k, v in self.signals.items():
            if v.shape[0] != n:
                raise ValueError(f"Trajectory: signal '{k}' has {v.shape[0]} rows, time has {n}.")
            if k not in self.units:
                raise ValueError(f"Trajectory: signal '{k}' has no unit.")
        if self.status not in ("ok", "diverged"):
            raise ValueError(f"Trajectory: status must be 'ok' or 'diverged', got {self.status!r}.")

    def __repr__(self) -> str:
        """One short line: steps, time span, signals with units and shapes, status (never the arrays)."""
        span = f"t = {self.t[0]:.4g}..{self.t[-1]:.4g} s" if len(self.t) else "empty"
        sig = ", ".join(f"{k} [{self.units.get(k, '?')}] {tuple(np.shape(v))}" for k, v in self.signals.items())
        msg = f", message={self.message!r}" if self.message else ""
        return f"Trajectory({len(self.t)} steps, {span}; {sig}; status={self.status!r}{msg}, seed={self.seed})"

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.signals[name]

    def to_dataset(self):
        """As an ``xarray.Dataset`` (time coordinate, units and descriptions as attributes)."""
        import xarray as xr

        data = {}
        for k, v in self.signals.items():
            dims = ("time",) if v.ndim == 1 else ("time", f"{k}_dim")
            data[k] = xr.DataArray(v, dims=dims, attrs={"units": self.units[k]})
        ds = xr.Dataset(data, coords={"time": ("time", self.t, {"units": "s"})})
        ds.attrs.update({"status": self.status, "message": self.message,
                         "seed": -1 if self.seed is None else int(self.seed)})
        return ds

    def to_netcdf(self, path: str | Path) -> Path:
        """Write a self-describing netCDF-4 file (h5netcdf engine)."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        self.to_dataset().to_netcdf(p, engine="h5netcdf")
        return p


def first_nonfinite(signals: Mapping[str, NDArray[np.float64]], bounds: Mapping[str, float] | None = None) -> tuple[int, str] | None:
    """First step ``(k, name)`` where a signal is NaN/inf or beyond ``bounds[name]`` in magnitude."""
    best: tuple[int, str] | None = None
    for name, v in signals.items():
        v2 = v.reshape(v.shape[0], -1)
        bad = ~np.isfinite(v2).all(axis=1)
        if bounds and name in bounds:
            with np.errstate(invalid="ignore"):
                bad |= (np.abs(v2) > bounds[name]).any(axis=1)
        idx = np.flatnonzero(bad)
        if idx.size and (best is None or idx[0] < best[0]):
            best = (int(idx[0]), name)
    return best


def truncate_at_divergence(t, signals, units, *, bounds=None, seed=None, config=None) -> Trajectory:
    """Build a :class:`Trajectory`, cut at the first non-finite or out-of-bound step if any."""
    hit = first_nonfinite(signals, bounds)
    if hit is None:
        return Trajectory(t=t, signals=dict(signals), units=dict(units), seed=seed, config=config or {})
    k, name = hit
    what = "is not finite" if not np.isfinite(signals[name][k]).all() else f"exceeds its bound {bounds[name]:g}"
    return Trajectory(t=t[:k], signals={n: v[:k] for n, v in signals.items()}, units=dict(units),
                      status="diverged", message=f"signal '{name}' {what} at step {k} (t = {t[k]:.6g} s)",
                      seed=seed, config=config or {})
