"""Rejection of blocks whose motion vector is far from the others (Sec. III.B, paper 2).

- :func:`reject_threshold`, as printed: compute the mean of all motion vectors,
  drop the blocks farther than a constant ``epsilon`` from it, and take the mean
  of the remaining ones. ``epsilon`` "depends on how large area of the sample is
  being manipulated, which should be known a priori" (Sec. III.B, paper 2).
- :func:`reject_robust`, beyond the paper: median and MAD per axis, which needs
  no ``epsilon`` known in advance and is not pulled by the outliers themselves
  (the mean is, so with many moved blocks the threshold test can keep the wrong ones).

Symbols: ``v`` motion vectors (n, 2) [px], ``eps`` threshold [px], ``MAD`` median absolute deviation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["reject_threshold", "reject_robust", "REJECTIONS"]

REJECTIONS = ("robust", "threshold")
_MAD_TO_STD = 1.4826  # std of a normal distribution per unit MAD


def reject_threshold(v: NDArray[np.float64], epsilon: float) -> NDArray[np.bool_]:
    """Inliers: blocks within ``epsilon`` [px] of the mean of all vectors (Sec. III.B, paper 2).

    Parameters
    ----------
    v : ndarray, shape (n, 2)  [px]
        Motion vectors; rows with NaN are never inliers and do not enter the mean.
    epsilon : float  [px]

    Returns
    -------
    ndarray of bool, shape (n,)

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [9.0, 0.0]])  # mean (3, 0); distances 2, 2, 2, 6
    >>> reject_threshold(v, 3.0).tolist()
    [True, True, True, False]
    """
    v = np.asarray(v, dtype=float)
    ok = np.all(np.isfinite(v), axis=1)
    if not np.any(ok):
        return ok
    m = v[ok].mean(axis=0)  # mean of all motion vectors (Sec. III.B, paper 2)
    dist = np.linalg.norm(np.where(ok[:, None], v, m) - m, axis=1)
    return ok & (dist <= epsilon)  # blocks farther than epsilon are not considered


def reject_robust(v: NDArray[np.float64], *, k: float = 3.0, floor: float = 1.0,
                  cap: float = np.inf) -> NDArray[np.bool_]:
    """Inliers: blocks within ``clip(k * 1.4826 * MAD, floor, cap)`` of the median, per axis.

    Parameters
    ----------
    v : ndarray, shape (n, 2)  [px]
        Motion vectors; NaN rows are never inliers.
    k : float
        Threshold in robust standard deviations.
    floor : float  [px]
        Smallest threshold (integer-pixel vectors often have MAD = 0).
    cap : float  [px]
        Largest threshold: blocks that moved with the frame agree to a few pixels, so a wide spread
        (random vectors of a blank frame) must not make every block an inlier.

    Returns
    -------
    inliers : ndarray of bool, shape (n,)
        True where the vector is within the threshold on both axes.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[1.0, 0.0], [1.0, 1.0], [2.0, 0.0], [9.0, 0.0], [-7.0, 3.0]])
    >>> reject_robust(v).tolist()  # median (1, 0), MAD (1, 0) -> thresholds (4.45, 1)
    [True, True, True, False, False]
    """
    v = np.asarray(v, dtype=float)
    ok = np.all(np.isfinite(v), axis=1)
    if not np.any(ok):
        return ok
    med = np.median(v[ok], axis=0)
    mad = np.median(np.abs(v[ok] - med), axis=0)
    thr = np.minimum(np.maximum(k * _MAD_TO_STD * mad, floor), max(cap, floor))
    dev = np.abs(np.where(ok[:, None], v, med) - med)
    return ok & np.all(dev <= thr, axis=1)
