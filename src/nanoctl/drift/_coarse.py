"""Coarse stage of coarse-to-fine: whole-image integer displacement with alias disambiguation (beyond the paper).

Both frames are block-averaged to about 128 px, windowed (Eq. (4), paper 2 at image size) and
phase-correlated (Eq. (9), paper 2); each candidate peak is tried with its four aliases and verified
by the normalised MSE with a minimum overlap, so a drift beyond the blocks' +-B/2 search range, or
beyond half the image in one axis, is neither wrapped nor put on the wrong axis.
:func:`phase_correlate_pair` is the classic whole-image method (a reference).
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from nanoctl.drift._candidates import find_candidates, signed, verify_candidates
from nanoctl.drift._cross_power import cross_power
from nanoctl.drift._resample import downsample
from nanoctl.drift._spectra import _window, extract_windowed
from nanoctl.drift._subpixel import refine_subpixel

__all__ = ["whole_image_shift", "phase_correlate_pair"]


def whole_image_shift(prev: NDArray[np.float32], cur: NDArray[np.float32], *, target: int = 128,
                      n_candidates: int = 6, min_overlap: float = 0.25) -> tuple[tuple[int, int], float, float]:
    """Whole-image integer displacement, for the coarse stage of coarse-to-fine.

    Both images are block-averaged so that the smaller side is about ``target`` px, windowed
    (Eq. (4), paper 2 at image size), phase-correlated; each candidate peak is tried with all four
    aliases ``(p_y or p_y - R, p_x or p_x - C)`` (so jumps beyond half the image in one axis are not
    wrapped onto the other), and the best normalised-MSE match with at least ``min_overlap`` of the
    image overlapping wins.

    Returns
    -------
    shift : (int, int)  [px]
        Displacement at full resolution (a multiple of the downsampling factor).
    overlap : float
        Overlap fraction of the chosen alias.
    score : float
        Its normalised MSE (``inf`` when nothing qualified).
    """
    f = max(1, min(prev.shape) // target)
    a = downsample(prev, f)
    b = downsample(cur, f)
    R, C = a.shape
    win = _window((R, C))
    buf = np.empty((2, 1, R, C), dtype=np.float32)
    zero = np.zeros(1, dtype=np.int64)
    extract_windowed(a, zero, zero, win, buf[0])
    extract_windowed(b, zero, zero, win, buf[1])
    F = scipy.fft.rfft2(buf, axes=(-2, -1), workers=1)
    P = cross_power(F[0], F[1], F[1])
    surf = scipy.fft.irfft2(P, s=(R, C), axes=(-2, -1), workers=1)
    k = int(n_candidates)
    idx = np.empty((1, k, 2), dtype=np.int64)
    val = np.empty((1, k))
    stats = np.empty((1, 2))
    find_candidates(surf, k, idx, val, stats)
    cands = []
    for c in range(k):
        py, px = int(idx[0, c, 0]), int(idx[0, c, 1])
        if py < 0:
            continue
        for sy in (py, py - R):
            for sx in (px, px - C):
                cands.append((sy, sx))
    if not cands:
        return (0, 0), 0.0, np.inf
    sh = np.array(cands, dtype=np.int64)[None, :, :]
    ok = np.ones(sh.shape[:2], dtype=np.bool_)
    score = np.empty(sh.shape[:2])
    overlap = np.empty(sh.shape[:2])
    verify_candidates(a, b, zero, zero, R, C, sh, ok, True, score, overlap)
    score = np.where(overlap >= min_overlap, score, np.inf)
    j = int(np.argmin(score[0]))
    if not np.isfinite(score[0, j]):
        return (0, 0), 0.0, np.inf
    return (int(sh[0, j, 0]) * f, int(sh[0, j, 1]) * f), float(overlap[0, j]), float(score[0, j])


def phase_correlate_pair(prev: NDArray, cur: NDArray, *, upsample: int = 50) -> tuple[float, float]:
    """Whole-image phase correlation of two equal-size images with sub-pixel refinement (a reference method).

    No window, no blocks, no candidates: the classic method of refs. [4]-[8] of paper 2 with [1]_'s refinement.
    """
    a = np.asarray(prev, dtype=np.float32)
    b = np.asarray(cur, dtype=np.float32)
    R, C = a.shape
    buf = np.stack([a - a.mean(), b - b.mean()])[:, None]
    F = scipy.fft.rfft2(buf, axes=(-2, -1))
    P = cross_power(F[0], F[1], F[1])
    surf = scipy.fft.irfft2(P, s=(R, C), axes=(-2, -1))
    i, j = np.unravel_index(int(np.argmax(surf[0])), (R, C))
    iy, ix = signed(np.array([i]), R)[0], signed(np.array([j]), C)[0]
    dy, dx, _ = refine_subpixel(P, np.zeros((1, 2), dtype=np.int64), (float(iy), float(ix)), upsample=upsample,
                                shape=(R, C))
    return dy, dx
