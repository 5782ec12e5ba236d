"""Sub-pixel refinement on the unchanged part of a frame pair: weighted Lucas-Kanade iterations (beyond the paper).

Where much of a frame changed (manipulation rewrote 70 % of it), every block window mixes unchanged
and new content and the block correlation peaks are weak; the drift is then refined from the pixels
themselves. The previous (gradient) image is moved by the estimate ``d`` (exact Fourier shift), the
residual ``e = cur - prev(. - d)`` is computed, and each ``T x T`` tile is weighted by how well it
matches, ``w = (1 - q)^2`` with ``q = sum e^2 / (sum cur^2 + sum prev^2)`` (about 1 where the content
is new, near 0 where it only moved); one Gauss-Newton step of the weighted least squares

    min_delta  sum_x w(x) (e(x) + grad prev(. - d)(x) . delta)^2

(Lucas and Kanade [1]_) updates ``d``; the weights are recomputed at each of the few iterations. A border
of ``|d| + 4`` px, where the periodic shift wraps content, is left out.

References
----------
.. [1] B. D. Lucas and T. Kanade, "An iterative image registration technique with an application to
   stereo vision", Proc. 7th IJCAI, 674-679 (1981).
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import NDArray

__all__ = ["refine_unchanged"]


def refine_unchanged(prev: NDArray[np.float32], cur: NDArray[np.float32], shift: tuple[float, float], *,
                     iterations: int = 5, tile: int = 16, spectrum: NDArray[np.complex64] | None = None,
                     workers: int = 1) -> tuple[float, float]:
    """The displacement ``shift`` [px] of ``cur`` against ``prev`` refined on their matching tiles.

    Parameters
    ----------
    prev, cur : ndarray of float32, shape (R, C)
        Gradient images (Eq. (2), paper 2).
    shift : (float, float)  [px]
        The estimate ``(dy, dx)`` (features of ``cur`` at ``prev``'s position plus ``shift``).
    iterations : int
        Gauss-Newton steps (each one exact Fourier shift of ``prev``).
    tile : int  [px]
        Side of the tiles that get one weight.
    spectrum : ndarray of complex64, optional
        ``scipy.fft.rfft2(prev)`` when known.

    Returns
    -------
    dy, dx : float  [px]
        The refined displacement; ``shift`` itself when no tile matches or the system is singular.
    """
    R, C = prev.shape
    d = np.array([float(shift[0]), float(shift[1])])
    b = int(np.ceil(np.abs(d).max())) + 4
    ty, tx = (R - 2 * b) // tile, (C - 2 * b) // tile
    if ty < 1 or tx < 1:
        return float(d[0]), float(d[1])
    sl = (slice(b, b + ty * tile), slice(b, b + tx * tile))
    F = scipy.fft.rfft2(prev, workers=workers) if spectrum is None else spectrum
    ky = np.fft.fftfreq(R)[:, None]
    kx = np.fft.rfftfreq(C)[None, :]
    B = np.asarray(cur, dtype=np.float64)[sl]

    def tiles(v):
        return v.reshape(ty, tile, tx, tile).sum(axis=(1, 3))

    for _ in range(int(iterations)):
        # the shift theorem (as in nanoctl.drift._resample.fourier_shift_image): prev moved by d
        a = scipy.fft.irfft2(F * np.exp(-2j * np.pi * (ky * d[0] + kx * d[1])), s=(R, C), workers=workers)
        A = a[sl]
        gy = 0.5 * (a[b + 1:b + 1 + ty * tile, b:b + tx * tile] - a[b - 1:b - 1 + ty * tile, b:b + tx * tile])
        gx = 0.5 * (a[b:b + ty * tile, b + 1:b + 1 + tx * tile] - a[b:b + ty * tile, b - 1:b - 1 + tx * tile])
        e = B - A
        q = tiles(e * e) / np.maximum(tiles(A * A) + tiles(B * B), 1e-30)
        w = np.repeat(np.repeat(np.clip(1.0 - q, 0.0, 1.0) ** 2, tile, axis=0), tile, axis=1)
        wy, wx = w * gy, w * gx
        M = np.array([[np.vdot(wy, gy), np.vdot(wy, gx)], [np.vdot(wy, gx), np.vdot(wx, gx)]])
        rhs = -np.array([np.vdot(wy, e), np.vdot(wx, e)])  # cur ~ prev(. - d) - grad . delta
        if not np.all(np.isfinite(M)) or np.linalg.det(M) <= 1e-12 * max(np.trace(M) ** 2, 1e-300):
            break
        d = d + np.linalg.solve(M, rhs)
    return float(d[0]), float(d[1])
