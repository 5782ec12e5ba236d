"""Actuator saturation, a reusable piece composed with any controller.

``sat(u) = min(max(u, -u_max), u_max)`` element-wise; ``u_max = inf`` means no
bound. Kept out of plants and controllers (STYLE.md, Sec. 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nanoctl._jit import kernel
from nanoctl.errors import InputError

__all__ = ["Saturation", "saturate"]


@kernel
def saturate(u, u_max):
    """Clip each component of ``u`` to ``[-u_max[i], u_max[i]]``."""
    out = np.empty_like(u)
    for i in range(u.shape[0]):
        out[i] = min(max(u[i], -u_max[i]), u_max[i])
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Saturation:
    """Symmetric box bound on the input, one bound per channel (``inf`` = none)."""

    u_max: tuple[float, ...]

    def __post_init__(self) -> None:
        if any(not b > 0 for b in self.u_max):
            raise InputError(f"Saturation: every bound must be > 0 (inf for none), got {self.u_max}.")

    def as_array(self) -> np.ndarray:
        """Bounds as a float array for kernels."""
        return np.asarray(self.u_max, dtype=float)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Apply the bound."""
        return saturate(np.asarray(u, dtype=float), self.as_array())
