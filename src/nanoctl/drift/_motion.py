"""Motion vector of every block between two frames, batched (Eqs. (6)-(11), paper 2).

For the block pairs a few at a time (float32 FFTs from the strip spectra of :mod:`._spectra`) the
normalised cross-power spectrum ``Phi = G_{k+1} G_k^* / |G_{k+1} G_k^*|`` (Eq. (9), paper 2) is inverted
to the phase-correlation surface, ideally ``delta(x - dx, y - dy)`` (Eqs. (10)-(11), paper 2); candidate
peaks are verified by image match (:mod:`._candidates`).

Convention: a motion vector ``d = (d_y, d_x)`` [px] is the displacement of the features from the
previous to the current frame, ``cur[y, x] = prev[y - d_y, x - d_x]``.

Deviation: the paper writes Eq. (5) as ``g_{k+1}(x) = g_k(x + dx)`` (features move by ``-dx``); we
report the feature displacement, the sign the CLI contract fixes. Magnitudes are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from nanoctl.drift._candidates import find_candidates, neighbourhoods, parabolic, signed, verify_candidates
from nanoctl.drift._cross_power import whiten
from nanoctl.drift._layout import BlockLayout
from nanoctl.drift._spectra import CHUNK, _block_spectra, _factors, _strips

__all__ = ["BlockField", "block_motion"]


@dataclass(frozen=True, slots=True)
class BlockField:
    """Motion vectors of all blocks of one frame pair.

    Attributes
    ----------
    vectors : ndarray, shape (n_blocks, 2)  [px]
        Integer motion vector ``(d_y, d_x)`` of each block (NaN where no candidate qualified).
    peak : ndarray, shape (n_blocks,)
        Height of the chosen phase-correlation peak (1 for a perfect pure translation).
    peak_ratio : ndarray, shape (n_blocks,)
        ``(peak - mean) / std`` of the block's correlation surface (peak sharpness).
    score : ndarray, shape (n_blocks,)
        Verification score of the chosen candidate (lower is better).
    fine : ndarray, shape (n_blocks, 2)  [px]
        ``vectors`` refined by a parabola through the peak and its neighbours (per block, biased by up to
        ~0.1 px; used to screen blocks before the frame-level refinement and for vector-field figures).
    offsets : ndarray of int64, shape (n_blocks, 2)  [px]
        Offset ``o`` between the current and previous block windows.
    cur_spectra, prev_spectra : ndarray of complex64, shape (n_blocks, B_y, B_x // 2 + 1)
        Spectra of the current frame's windowed blocks and of the previous frame's (at ``ext - offsets``).
    mag : ndarray of float64, shape (n_blocks,)
        Mean magnitude of each block's raw cross-power (the unit-magnitude scaling of the sub-pixel step).
    """

    vectors: NDArray[np.float64]
    peak: NDArray[np.float64]
    peak_ratio: NDArray[np.float64]
    score: NDArray[np.float64]
    fine: NDArray[np.float64]
    offsets: NDArray[np.int64]
    cur_spectra: NDArray[np.complex64]
    prev_spectra: NDArray[np.complex64]
    mag: NDArray[np.float64]


def block_motion(prev: NDArray[np.float32], cur: NDArray[np.float32], layout: BlockLayout, *,
                 offset: tuple[int, int] = (0, 0), n_candidates: int = 4, min_overlap: float = 0.5,
                 normalised: bool = True, workers: int = 1, prev_spectra: NDArray[np.complex64] | None = None,
                 cur_spectra: NDArray[np.complex64] | None = None,
                 prev_offset: tuple[int, int] = (0, 0)) -> BlockField:
    """Motion vector of every block between two (gradient) images, Eqs. (6)-(11), paper 2, batched.

    Parameters
    ----------
    prev, cur : ndarray of float32, shape (rows, cols)
        Previous and current gradient images.
    layout : BlockLayout
    offset : (int, int)  [px]
        A first estimate of the displacement (coarse-to-fine); the previous frame's windows are
        taken at ``ext - offset``, so each block searches ``+-B / 2`` around it.
    n_candidates : int
        Peaks kept per block for verification.
    min_overlap : float
        A candidate must overlap at least this fraction of its block to be chosen.
    normalised : bool
        Verify with the normalised MSE (default) or the raw MSE (as printed).
    workers : int
        Threads for ``scipy.fft``.
    prev_spectra : ndarray of complex64, optional
        The previous frame's block spectra at the windows of ``prev_offset``. Used when ``offset`` is
        ``prev_offset`` or leaves every window unmoved (and ``prev_offset`` is 0); saves one batched FFT.
    prev_offset : (int, int)  [px]
        The offset ``prev_spectra`` were computed at.
    cur_spectra : ndarray of complex64, optional
        The current frame's block spectra (its windows never move); saves one batched FFT.

    Returns
    -------
    BlockField
    """
    R, C = layout.shape
    By, Bx = layout.search
    nb = layout.n_blocks
    pr0 = np.clip(layout.ext_r0 - int(offset[0]), 0, R - By).astype(np.int64)
    pc0 = np.clip(layout.ext_c0 - int(offset[1]), 0, C - Bx).astype(np.int64)
    offs = np.stack([layout.ext_r0 - pr0, layout.ext_c0 - pc0], axis=1)
    nh = Bx // 2 + 1
    same = (int(prev_offset[0]), int(prev_offset[1])) == (int(offset[0]), int(offset[1]))
    unmoved = not np.any(offs) and not any(prev_offset)
    cached = prev_spectra is not None and (same or unmoved) and prev_spectra.shape == (nb, By, nh)
    known = cur_spectra is not None and cur_spectra.shape == (nb, By, nh)
    Fprev = prev_spectra if cached else np.empty((nb, By, nh), dtype=np.complex64)
    Fcur = cur_spectra if known else np.empty((nb, By, nh), dtype=np.complex64)
    k = int(n_candidates)
    idx = np.empty((nb, k, 2), dtype=np.int64)
    val = np.empty((nb, k), dtype=np.float64)
    stats = np.empty((nb, 2), dtype=np.float64)
    nbh = np.empty((nb, k, 3, 3), dtype=np.float64)
    mag = np.empty(nb)
    ch = min(nb, CHUNK)
    wy, wx, Wx = _factors((By, Bx))
    # the row FFTs of the windowed blocks, once per strip row (blocks overlap), then per chunk the column FFTs
    stc = None if known else _strips(cur, layout.ext_r0, layout.ext_c0, By, wx, workers)
    stp = None if cached else _strips(prev, pr0, pc0, By, wx, workers)
    white = np.empty((ch, By, nh), dtype=np.complex64)
    for b0 in range(0, nb, ch):
        b1 = min(nb, b0 + ch)
        n = b1 - b0
        if not known:
            _block_spectra(stc, b0, b1, wy, Wx, Bx, Fcur[b0:b1], workers)  # Eq. (6), paper 2
        if not cached:
            _block_spectra(stp, b0, b1, wy, Wx, Bx, Fprev[b0:b1], workers)  # Eq. (6), paper 2
        wh = white[:n]
        whiten(Fprev[b0:b1], Fcur[b0:b1], wh, mag[b0:b1])  # Eqs. (8)-(9), paper 2
        surf = scipy.fft.irfft2(wh, s=(By, Bx), axes=(-2, -1), workers=workers)  # Eq. (11), paper 2
        find_candidates(surf, k, idx[b0:b1], val[b0:b1], stats[b0:b1])
        neighbourhoods(surf, idx[b0:b1], nbh[b0:b1])
    ok = idx[:, :, 0] >= 0
    shifts = np.empty_like(idx)
    # Deviation: feature displacement (cur = prev moved by +d); Eq. (5), paper 2 writes the opposite sign.
    shifts[:, :, 0] = signed(idx[:, :, 0], By) + offs[:, 0:1]
    shifts[:, :, 1] = signed(idx[:, :, 1], Bx) + offs[:, 1:2]
    score = np.empty((nb, k), dtype=np.float64)
    overlap = np.empty((nb, k), dtype=np.float64)
    verify_candidates(prev, cur, layout.core_r0, layout.core_c0, layout.block[0], layout.block[1], shifts, ok,
                      normalised, score, overlap)
    score = np.where(overlap >= min_overlap, score, np.inf)  # the minimum-overlap rule
    best = np.argmin(score, axis=1)
    rows = np.arange(nb)
    chosen_score = score[rows, best]
    good = np.isfinite(chosen_score)
    vec = shifts[rows, best].astype(np.float64)
    vec[~good] = np.nan
    peak = np.where(good, val[rows, best], np.nan)
    std = stats[:, 1]
    ratio = np.where(good & (std > 0), (peak - stats[:, 0]) / np.where(std > 0, std, 1.0), 0.0)
    fine = vec + parabolic(nbh[rows, best])
    return BlockField(vec, peak, ratio, chosen_score, fine, offs.astype(np.int64), Fcur, Fprev, mag)
