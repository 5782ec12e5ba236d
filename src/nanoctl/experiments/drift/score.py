"""Scores of the ``drift`` experiment: errors of a measured drift against the truth, and the residual RMS of a
registered frame pair (Fig. 9, paper 2).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def drift_errors(est: np.ndarray, truth: np.ndarray) -> dict[str, Any]:
    step_e = np.linalg.norm(np.diff(est, axis=0) - np.diff(truth, axis=0), axis=1)
    fin = np.linalg.norm(est[-1] - truth[-1])
    ok = np.isfinite(step_e)
    return {"mean_error_px": float(np.mean(step_e[ok])) if ok.any() else None,
            "max_error_px": float(np.max(step_e[ok])) if ok.any() else None,
            "final_error_px": float(fin) if np.isfinite(fin) else None,
            "frames_without_number": int(np.sum(~np.all(np.isfinite(est), axis=1)))}


def residual_rms(f0: np.ndarray, fk: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """RMS of ``fk - f0`` (plane-levelled) before and after undoing the drift ``d``, on the common area."""
    from scipy.ndimage import shift as nd_shift

    def lev(a):
        r, c = np.indices(a.shape)
        A = np.column_stack([np.ones(a.size), r.ravel(), c.ravel()])
        coef, *_ = np.linalg.lstsq(A, a.ravel(), rcond=None)
        return a - (A @ coef).reshape(a.shape)

    a, b = lev(f0), lev(fk)
    reg = nd_shift(b, -d, order=1, mode="constant", cval=np.nan)
    m = np.isfinite(reg)
    m[: int(np.ceil(abs(d[0]))) + 1] = False
    m[-int(np.ceil(abs(d[0]))) - 1:] = False
    before = float(np.sqrt(np.mean((b[m] - a[m]) ** 2)))
    after = float(np.sqrt(np.mean((reg[m] - a[m]) ** 2)))
    return before, after
