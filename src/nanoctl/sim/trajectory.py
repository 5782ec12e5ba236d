"""The record of one closed-loop run: time, named signals with units, status.

A :class:`Trajectory` is frozen and time-first (``signals[name]`` has shape
``(n_steps,)`` or ``(n_steps, k)``). A run that diverged keeps what it had:
``status = "diverged"`` and a message naming the signal and the step
(STYLE.md, Sec. 4). :func:`first_nonfinite` finds that step.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["Trajectory", "first_nonfinite", "truncate_at_divergence", "provenance", "seed_of", "LONG_NAMES"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Trajectory:
    """Time series of one run."""

    t: NDArray[np.float64]  # [s], shape (n_steps,)
    signals: Mapping[str, NDArray[np.float64]]
    units: Mapping[str, str | tuple[str, ...]]  # one unit, or one per column of a 2-D signal
    status: str = "ok"  # "ok" or "diverged"
    message: str = ""
    seed: int | None = None
    config: Mapping[str, Any] = field(default_factory=dict)
    events: Mapping[str, Any] = field(default_factory=dict)  # the plant's events of this run (Plant.events)

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        for k, v in self.signals.items():
            if v.shape[0] != n:
                raise InputError(f"Trajectory: signal '{k}' has {v.shape[0]} rows, time has {n}.")
            if k not in self.units:
                raise InputError(f"Trajectory: signal '{k}' has no unit.")
        if self.status not in ("ok", "diverged"):
            raise InputError(f"Trajectory: status must be 'ok' or 'diverged', got {self.status!r}.")

    def __repr__(self) -> str:
        """One short line: steps, time span, signals with units and shapes, status (never the arrays)."""
        span = f"t = {self.t[0]:.4g}..{self.t[-1]:.4g} s" if len(self.t) else "empty"
        sig = ", ".join(f"{k} [{self.units.get(k, '?')}] {tuple(np.shape(v))}" for k, v in self.signals.items())
        msg = f", message={self.message!r}" if self.message else ""
        return f"Trajectory({len(self.t)} steps, {span}; {sig}; status={self.status!r}{msg}, seed={self.seed})"

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.signals[name]

    def raise_if_diverged(self) -> "Trajectory":
        """This trajectory, or :class:`~nanoctl.errors.DivergenceError` with its message when the run diverged.

        ``simulate`` keeps what a diverged run had (``status = "diverged"``) rather than raising; a script
        that must not go on with a diverged run writes ``simulate(...).raise_if_diverged()``.
        """
        if self.status == "diverged":
            from nanoctl.errors import DivergenceError

            raise DivergenceError(f"the run diverged: {self.message or 'non-finite or out-of-bound state'} "
                                  f"(kept: {len(self.t)} samples up to t = {self.t[-1] if len(self.t) else 0:.4g} s).")
        return self

    def to_dataset(self):
        """As an ``xarray.Dataset`` with CF-1.10 attributes and the run's provenance.

        Every variable has ``units`` (UDUNITS spelling, ``"1"`` when dimensionless) and ``long_name``
        (plus ``standard_name`` where the CF table has one: ``time``). A signal whose columns have
        different units (``units[name]`` a sequence, one per column) becomes one variable per column,
        ``name_0``, ``name_1``, ... (CF allows one unit per variable). Global attributes:
        ``Conventions = "CF-1.10"``, ``title``, ``source`` and ``nanoctl_version``, ``history`` (time and
        command line), ``nanoctl_config`` (the resolved configuration as JSON), ``seed`` (the integer
        seed, or ``"none"`` when the run was not given one), ``status``, ``message``. Configuration and
        seed come from the trajectory, else from the enclosing :func:`provenance` block.
        """
        import xarray as xr

        data = {}
        for k, v in self.signals.items():
            u = self.units[k]
            if isinstance(u, str) or v.ndim == 1 or len(set(u)) == 1:
                unit = u if isinstance(u, str) else u[0]
                dims = ("time",) if v.ndim == 1 else ("time", f"{k}_dim")
                data[k] = xr.DataArray(v, dims=dims, attrs=_cf_attrs(k, unit))
            else:
                cols = v.reshape(v.shape[0], -1)
                if cols.shape[1] != len(u):
                    raise InputError(f"Trajectory: signal '{k}' has {cols.shape[1]} columns but {len(u)} units.")
                for i, ui in enumerate(u):
                    data[f"{k}_{i}"] = xr.DataArray(cols[:, i], dims=("time",),
                                                    attrs=_cf_attrs(k, ui, column=i))
        time_attrs = {"units": "s", "standard_name": "time", "long_name": "time since the start of the run",
                      "axis": "T"}
        ds = xr.Dataset(data, coords={"time": ("time", np.asarray(self.t, dtype=float), time_attrs)})
        ds.attrs.update(_global_attrs(self))
        return ds

    def to_netcdf(self, path: str | Path) -> Path:
        """Write a self-describing CF-1.10 netCDF-4 file (h5netcdf engine); see :meth:`to_dataset`."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        self.to_dataset().to_netcdf(p, engine="h5netcdf")
        return p


# ---------------------------------------------------------------- CF attributes and provenance
#: long names of the signals the package records (name -> description); others get their name
LONG_NAMES = {
    "x": "plant state", "u": "applied input", "x_hat": "observer estimate of the state",
    "theta": "pendulum angle from upright", "omega": "pendulum angular velocity", "F": "applied torque",
    "theta_hat": "observer estimate of the pendulum angle", "omega_hat": "observer estimate of the angular velocity",
    "q": "joint angles", "dq": "joint angular velocities", "tau": "joint torques",
    "J_hat": "critic output (estimated cost-to-go)", "cost_r": "immediate cost r(k)",
    "bellman_error": "Bellman (temporal-difference) error of the critic", "e_n": "filtered tracking error",
    "norm_Wa": "Frobenius norm of the action-network weights", "norm_Wc": "norm of the critic-network weights",
    "norm_Wo": "Frobenius norm of the observer-network weights",
    "Y_p": "probe height above the substrate", "Y_p_dot": "probe vertical velocity",
    "D_1": "ball-substrate gap", "D_1_dot": "rate of the ball-substrate gap", "D_2": "probe-ball gap",
    "v": "control acceleration F_ext / m_p", "F_ext": "applied force on the probe",
    "N_bp": "probe-ball contact force", "diag": "controller diagnostics",
    "s": "stage position", "s_d": "desired stage position", "zeta": "cantilever deflection",
    "F_tp": "tip-particle normal force", "gap": "tip-particle gap", "z_sub": "substrate height under the particle",
    "particle": "particle centre in the sample frame", "drift": "drift of the sample", "norm_W": "NN weight norm",
    "e_xy": "stage tracking error in the x-y plane",
}

_PROVENANCE: ContextVar[dict[str, Any] | None] = ContextVar("nanoctl_provenance", default=None)


@contextmanager
def provenance(*, config: Mapping[str, Any] | None = None, seed: int | None = None,
               command: str | None = None) -> Iterator[None]:
    """Within the block, netCDF files written by :meth:`Trajectory.to_netcdf` record this configuration and seed.

    ``command`` defaults to the process's command line. The trajectory's own ``seed`` and ``config``
    take precedence when set.
    """
    token = _PROVENANCE.set({"config": dict(config or {}), "seed": seed,
                             "command": command if command is not None else " ".join(sys.argv)})
    try:
        yield
    finally:
        _PROVENANCE.reset(token)


def seed_of(rng: Any) -> int | None:
    """The integer seed of ``np.random.default_rng(seed)`` (its SeedSequence entropy), None when unknown.

    A generator spawned from a seed reports the root seed (its ``spawn_key`` is not recorded).
    """
    seq = getattr(getattr(rng, "bit_generator", None), "seed_seq", None)
    ent = getattr(seq, "entropy", None)
    return int(ent) if isinstance(ent, (int, np.integer)) else None


def _cf_attrs(name: str, unit: str, column: int | None = None) -> dict[str, str]:
    long = LONG_NAMES.get(name, name.replace("_", " "))
    attrs = {"long_name": long if column is None else f"{long}, component {column}"}
    if unit == "mixed":  # not a UDUNITS unit: the columns have different units
        attrs.update({"units": "1", "comment": "columns of different units (see the experiment's documentation)"})
    else:
        attrs["units"] = unit
    return attrs


def _global_attrs(traj: "Trajectory") -> dict[str, Any]:
    import datetime

    from nanoctl import __version__

    ctx = _PROVENANCE.get() or {}
    config = dict(traj.config) if traj.config else ctx.get("config", {})
    seed = traj.seed if traj.seed is not None else ctx.get("seed")
    command = ctx.get("command") or " ".join(sys.argv)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {"Conventions": "CF-1.10", "title": "nanoctl closed-loop trajectory",
            "source": f"nanoctl {__version__}", "nanoctl_version": __version__,
            "history": f"{now}: {command}", "nanoctl_config": json.dumps(config, sort_keys=True, default=str),
            "seed": "none" if seed is None else int(seed), "status": traj.status, "message": traj.message}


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
