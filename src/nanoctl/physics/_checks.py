"""Argument checks and return shape shared by the force laws of :mod:`nanoctl.physics`."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl.errors import InputError

__all__ = ["checked_array", "scalar_or_array"]


def checked_array(name: str, value: ArrayLike, *, positive: bool = False, nonneg: bool = False,
                  allow_inf: bool = False) -> NDArray[np.float64]:
    """``value`` as a float array; :class:`~nanoctl.errors.InputError` naming ``name`` unless it is finite
    (``+inf`` too with ``allow_inf``), ``> 0`` with ``positive`` and ``>= 0`` with ``nonneg``."""
    a = np.asarray(value, dtype=float)
    if not allow_inf and not np.all(np.isfinite(a)):
        raise InputError(f"`{name}` must be finite, got {value!r}.")
    if positive and not np.all(a > 0):
        raise InputError(f"`{name}` must be > 0, got {value!r}.")
    if nonneg and not np.all(a >= 0):
        raise InputError(f"`{name}` must be >= 0, got {value!r}.")
    return a


def scalar_or_array(a: ArrayLike) -> NDArray[np.float64] | float:
    """A float for a 0-d result, else the float array (the force laws take scalars or arrays)."""
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else a
