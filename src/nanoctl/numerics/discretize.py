"""Zero-order-hold discretisation of linear systems (the exact ZOH the papers cite).

For ``dx/dt = A x + B u`` with ``u`` held over ``dt``:
``x(k+1) = Ad x(k) + Bd u(k)``, ``[Ad Bd; 0 I] = expm([A B; 0 0] dt)``
(Franklin, Powell & Workman, Digital Control of Dynamic Systems, 3rd ed., Sec. 4.3.3).
Checked against ``scipy.signal.cont2discrete`` in the tests; the nonlinear
plants use :func:`nanoctl.numerics.integrators.rk4_zoh`, which reduces to this map
for a linear right-hand side up to RK4 truncation error.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from nanoctl.errors import ConfigError

__all__ = ["zoh"]


def zoh(A: NDArray[np.float64], B: NDArray[np.float64], dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretisation ``(Ad, Bd)`` of ``(A, B)`` at sample time ``dt`` [s]."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B[:, None]
    n, m = A.shape[0], B.shape[1]
    if A.shape != (n, n) or B.shape[0] != n:
        raise ConfigError(f"zoh: A must be (n, n) and B (n, m); got {A.shape} and {B.shape}.")
    if not dt > 0:
        raise ConfigError(f"zoh: `dt` must be > 0 s, got {dt}.")
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]
