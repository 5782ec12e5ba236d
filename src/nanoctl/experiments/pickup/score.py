"""Scoring of ``pickup`` runs: the cost (6.1), paper 1, statistics over the seeds, and the paper's cost ordering.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nanoctl.errors import ConfigError
from nanoctl.experiments.pickup.config import COST_UNITS


def cost(t, e, v, F_ext, *, Q: float, R: float, units: str) -> float:
    """Eq. (6.1), paper 1, ``int Q e^2 + R u^2 dt`` (trapezoid) in the named units (``COST_UNITS``)."""
    if units == "si":
        x, u, tt = e, v, t
    elif units == "si_force":
        x, u, tt = e, F_ext, t
    elif units == "mm_ms_newton":
        x, u, tt = e * 1e3, F_ext, t * 1e3
    else:
        raise ConfigError(f"cost units must be one of {sorted(COST_UNITS)}, got {units!r}.")
    f = Q * x * x + R * u * u  # Eq. (6.1), paper 1
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(tt)))


# ------------------------------------------------------------------ aggregation
def summary_stats(vals: list) -> dict[str, Any]:
    arr = np.array([v for v in vals if v is not None], dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    with np.errstate(over="ignore", invalid="ignore"):  # diverged runs may carry ~1e300 peaks
        mean = float(arr.mean())
        std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
    return {"mean": mean, "std": std, "min": float(arr.min()), "max": float(arr.max()), "n": int(arr.size)}


def paper_ordering(costs: dict[str, float], nn: str = "critic") -> bool | None:
    """Table 1's ordering J(PD) > J(robust) > J(NN), with ``nn`` as the NN controller."""
    if not all(k in costs and costs[k] is not None for k in ("pd", "robust", nn)):
        return None
    return bool(costs["pd"] > costs["robust"] > costs[nn])
