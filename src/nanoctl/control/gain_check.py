"""The gain conditions of Theorem 1 and Theorem 2, paper 5, evaluated for a configuration.

Theorem 1 (state feedback): (32) ``0 < alpha_a |phi_a|^2 < g_min / g_max^2``,
(33) ``0 < alpha_c gamma^2 |phi_c|^2 < 1``, (34) ``0 < l1_max < sqrt(3)/3``,
(35) ``gamma > 1/2``. Theorem 2 (output feedback) adds (53)
``0 < alpha_o |phi_o|^2 < 1`` and (54) ``gamma > sqrt(3)/3``.

``|phi|^2`` is bounded by the number of hidden units for tanh (Fact 1,
paper 5: ``phi_m = sqrt(n)``); we report the condition at that worst case and,
when given, at the largest ``|phi|^2`` seen in a run. ``g_min``/``g_max`` are
the extreme eigenvalues of the (symmetrised) input gain g(x) of the form (1)
(Assumption 1, paper 5), estimated by the caller over the states visited.

Note: the paper's own simulations set gamma = 0.5 (Tables 1 and 2), which
violates (35) (strict inequality) and (54); the checker says so.
A violated condition is a ``warnings.warn`` naming the condition and values.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

__all__ = ["check_theorem1", "check_theorem2", "GainConditionWarning", "input_gain_range"]


class GainConditionWarning(UserWarning):
    """A gain condition of Theorem 1/2, paper 5, is violated."""


def _cond(name: str, eq: str, value: float, lower: float, upper: float, strict_lower: bool = True) -> dict[str, Any]:
    ok_lo = value > lower if strict_lower else value >= lower
    holds = bool(ok_lo and value < upper)
    return {"condition": name, "equation": eq, "value": value, "lower": lower, "upper": upper, "holds": holds}


def _warn(conds: list[dict[str, Any]], where: str) -> None:
    for c in conds:
        if not c["holds"]:
            warnings.warn(f"{where}: {c['equation']}, paper 5 violated: {c['condition']} = {c['value']:.4g} "
                          f"not in ({c['lower']:.4g}, {c['upper']:.4g})", GainConditionWarning, stacklevel=3)


def check_theorem1(*, alpha_a: float, alpha_c: float, gamma: float, l1: float, n_a: int, n_c: int,
                   g_min: float, g_max: float, phi_a_sq: float | None = None, phi_c_sq: float | None = None,
                   where: str = "controller", warn: bool = True) -> list[dict[str, Any]]:
    """Evaluate (32)-(35), paper 5; ``phi_*_sq`` default to the worst case ``n_*``."""
    pa = float(n_a if phi_a_sq is None else phi_a_sq)
    pc = float(n_c if phi_c_sq is None else phi_c_sq)
    conds = [
        _cond("alpha_a |phi_a|^2", "Eq. (32)", alpha_a * pa, 0.0, g_min / g_max**2),
        _cond("alpha_c gamma^2 |phi_c|^2", "Eq. (33)", alpha_c * gamma**2 * pc, 0.0, 1.0),
        _cond("l1_max", "Eq. (34)", abs(l1), 0.0, math.sqrt(3) / 3),
        _cond("gamma", "Eq. (35)", gamma, 0.5, math.inf),
    ]
    if warn:
        _warn(conds, where)
    return conds


def check_theorem2(*, alpha_o: float, n_o: int, gamma: float, phi_o_sq: float | None = None,
                   where: str = "observer", warn: bool = True, **theorem1: Any) -> list[dict[str, Any]]:
    """Evaluate (32)-(34) and (53)-(54), paper 5 (Theorem 2 does not ask (35))."""
    conds = [c for c in check_theorem1(gamma=gamma, where=where, warn=False, **theorem1) if c["equation"] != "Eq. (35)"]
    po = float(n_o if phi_o_sq is None else phi_o_sq)
    conds += [_cond("alpha_o |phi_o|^2", "Eq. (53)", alpha_o * po, 0.0, 1.0),
              _cond("gamma", "Eq. (54)", gamma, math.sqrt(3) / 3, math.inf)]
    if warn:
        _warn(conds, where)
    return conds


def input_gain_range(dyn, p, X, *, dt: float, substeps: int, mapping: str, lam: float, h: float = 1e-6,
                     integrator=None) -> tuple[float, float]:
    """``(g_min, g_max)`` of the input gain of the form (1), paper 5, along the states ``X`` (K, 2m).

    ``g(x) = d e_n(k+1) / d u(k)`` through the RK4 zero-order-hold map, with
    ``e_n = y + lam y'`` (mapping "filtered") or ``e_n = x2 = y + T y'``
    (mapping "as_printed"); eigenvalues of its symmetric part (Assumption 1, paper 5).
    ``integrator(t, x, u, p, dt, substeps)``: that map for ``dyn``; default ``rk4_zoh`` with ``dyn`` passed in.
    A caller whose plant step already compiled :func:`~nanoctl.numerics.integrators.rk4_zoh_of` ``(dyn)``
    passes that one (the same arithmetic to the last bit, and no second compiled copy).
    """
    import numpy as np

    from nanoctl.numerics.integrators import rk4_zoh

    def integrator_default(t, x, u, p, dt, substeps):
        return rk4_zoh(dyn, t, x, u, p, dt, substeps)

    step = integrator if integrator is not None else integrator_default
    X = np.asarray(X, float)
    m = X.shape[1] // 2
    c = lam if mapping == "filtered" else dt
    lo, hi = np.inf, -np.inf
    for x in X:
        G = np.empty((m, m))
        for j in range(m):
            up = np.zeros(m); um = np.zeros(m)
            up[j], um[j] = h, -h
            xp = step(0.0, x, up, p, dt, substeps)
            xm = step(0.0, x, um, p, dt, substeps)
            G[:, j] = ((xp[:m] + c * xp[m:]) - (xm[:m] + c * xm[m:])) / (2 * h)
        ev = np.linalg.eigvalsh(0.5 * (G + G.T))
        lo, hi = min(lo, ev[0]), max(hi, ev[-1])
    return float(lo), float(hi)
