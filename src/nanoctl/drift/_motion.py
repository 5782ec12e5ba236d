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
                 prev_offset: tuple[int, int] = (0, 0), cur_offset: tuple[int, int] = (0, 0),
                 expect: tuple[float, float] | None = None, radius: int = 3) -> BlockField:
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
        The current frame's block spectra at the windows of ``cur_offset``; saves one batched FFT.
    cur_offset : (int, int)  [px]
        The current frame's windows are taken at ``ext + cur_offset`` (0 in the paper). Moving them with a
        predicted displacement instead of the previous frame's keeps the previous frame's spectra valid for
        every frame measured against it.
    expect : (float, float) or None  [px]
        A predicted displacement: each block's correlation is then evaluated only within ``+-radius`` px of
        it (a matrix DFT of the whitened cross-power, :func:`_local_peaks`) instead of over the whole surface,
        and the local maximum is the block's vector (no candidate verification; the minimum-overlap rule
        still applies). A block whose maximum lies on the edge of that window has no vector.
    radius : int  [px]
        Half-width of that window.

    Returns
    -------
    BlockField
    """
    R, C = layout.shape
    By, Bx = layout.search
    nb = layout.n_blocks
    pr0 = np.clip(layout.ext_r0 - int(offset[0]), 0, R - By).astype(np.int64)
    pc0 = np.clip(layout.ext_c0 - int(offset[1]), 0, C - Bx).astype(np.int64)
    cr0 = np.clip(layout.ext_r0 + int(cur_offset[0]), 0, R - By).astype(np.int64)
    cc0 = np.clip(layout.ext_c0 + int(cur_offset[1]), 0, C - Bx).astype(np.int64)
    offs = np.stack([cr0 - pr0, cc0 - pc0], axis=1)
    nh = Bx // 2 + 1
    same = (int(prev_offset[0]), int(prev_offset[1])) == (int(offset[0]), int(offset[1]))
    unmoved = not np.any(offs) and not any(prev_offset) and not any(cur_offset)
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
    stc = None if known else _strips(cur, cr0, cc0, By, wx, workers)
    stp = None if cached else _strips(prev, pr0, pc0, By, wx, workers)
    white = np.empty((ch, By, nh), dtype=np.complex64)
    if expect is not None:
        ng = 2 * int(radius) + 1
        local = np.empty((nb, ng, ng))
        dc = np.empty(nb)
        # the predicted peak in each block's own surface
        centres = np.stack([int(np.round(expect[0])) - offs[:, 0], int(np.round(expect[1])) - offs[:, 1]], axis=1)
    for b0 in range(0, nb, ch):
        b1 = min(nb, b0 + ch)
        n = b1 - b0
        if not known:
            _block_spectra(stc, b0, b1, wy, Wx, Bx, Fcur[b0:b1], workers)  # Eq. (6), paper 2
        if not cached:
            _block_spectra(stp, b0, b1, wy, Wx, Bx, Fprev[b0:b1], workers)  # Eq. (6), paper 2
        wh = white[:n]
        whiten(Fprev[b0:b1].view(np.float32), Fcur[b0:b1].view(np.float32), wh.view(np.float32), mag[b0:b1])  # (8)-(9)
        if expect is not None:
            _local_surfaces(wh, centres[b0:b1], int(radius), Bx, local[b0:b1])
            dc[b0:b1] = wh[:, 0, 0].real
            continue
        surf = scipy.fft.irfft2(wh, s=(By, Bx), axes=(-2, -1), workers=workers)  # Eq. (11), paper 2
        find_candidates(surf, k, idx[b0:b1], val[b0:b1], stats[b0:b1])
        neighbourhoods(surf, idx[b0:b1], nbh[b0:b1])
    if expect is not None:
        return _local_field(prev.shape, layout, local, dc, centres, offs, int(radius), min_overlap, Fcur, Fprev, mag)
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


def _overlap(shape: tuple[int, int], layout: BlockLayout, d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fraction of each block (of the current frame) whose content at displacement ``d`` lies inside the previous frame."""
    R, C = shape
    by, bx = layout.block
    r0, c0 = layout.core_r0, layout.core_c0
    h = np.minimum(r0 + by, R + d[:, 0]) - np.maximum(r0, d[:, 0])
    w = np.minimum(c0 + bx, C + d[:, 1]) - np.maximum(c0, d[:, 1])
    return np.clip(h, 0, None) * np.clip(w, 0, None) / (by * bx)


_LOCAL_CACHE: dict[tuple[int, int, int, int, int], tuple[NDArray[np.float32], NDArray[np.float32]]] = {}


def _local_kernels(By: int, Bx: int, radius: int, cy: int, cx: int) -> tuple[NDArray[np.float32], ...]:
    """Matrix-DFT factors of the inverse transform (Eq. (11), paper 2) on the integer grid ``c + (-radius..radius)``.

    ``Re(Ey @ W @ Ex)`` of a half spectrum ``W`` (rfft layout, Hermitian weights in ``Ex``) is ``B_y B_x``
    times the surface ``irfft2(W)`` at those points. Returned in real form (cached): ``Xr``, the matrix that maps
    the interleaved real and imaginary parts of a row of ``W`` to the real and imaginary parts of that row times
    ``Ex`` (one real product instead of a complex one: faster), and ``Ey2``, whose interleaved columns
    ``Re Ey``, ``-Im Ey`` take the real part of ``Ey`` times those rows in one product (``X`` of shape
    ``(B_y, 2 n)`` read as ``(2 B_y, n)``: rows ``2 i`` and ``2 i + 1`` are row ``i``'s real and imaginary parts).
    """
    key = (By, Bx, radius, cy, cx)
    v = _LOCAL_CACHE.get(key)
    if v is None:
        g = np.arange(-radius, radius + 1, dtype=np.float64)
        n = g.size
        ky = np.fft.fftfreq(By) * By
        kx = np.arange(Bx // 2 + 1, dtype=np.float64)
        wts = np.full(kx.size, 2.0)  # Hermitian weights: columns 0 and B_x / 2 (even B_x) once, the others twice
        wts[0] = 1.0
        if Bx % 2 == 0:
            wts[-1] = 1.0
        Ey = np.exp(2j * np.pi * np.outer(cy + g, ky) / By)  # (n, B_y)
        Ex = wts[:, None] * np.exp(2j * np.pi * np.outer(kx, cx + g) / Bx)  # (B_x/2+1, n)
        Xr = np.empty((2 * kx.size, 2 * n), dtype=np.float32)
        # (a + i b)(c + i d) = (ac - bd) + i (ad + bc): rows 2k (a) and 2k + 1 (b) of the interleaved input
        Xr[0::2, :n], Xr[0::2, n:] = Ex.real, Ex.imag
        Xr[1::2, :n], Xr[1::2, n:] = -Ex.imag, Ex.real
        Ey2 = np.empty((n, 2 * By), dtype=np.float32)
        Ey2[:, 0::2], Ey2[:, 1::2] = Ey.real, -Ey.imag  # Re((a + i b)(c + i d)) = ac - bd
        if len(_LOCAL_CACHE) > 256:
            _LOCAL_CACHE.clear()
        v = _LOCAL_CACHE[key] = (Ey2, Xr)
    return v


_RAMP_CACHE: dict[tuple[int, int, int, int], NDArray[np.complex64]] = {}


def _ramp(By: int, Bx: int, dy: int, dx: int) -> NDArray[np.complex64]:
    """``exp(2 pi i (k_y d_y / B_y + k_x d_x / B_x))`` in the half-spectrum (rfft) layout (cached): times a
    spectrum, it moves the surface's evaluation grid by the integer ``(d_y, d_x)`` (shift theorem)."""
    key = (By, Bx, dy, dx)
    v = _RAMP_CACHE.get(key)
    if v is None:
        ky = np.fft.fftfreq(By) * By
        kx = np.arange(Bx // 2 + 1, dtype=np.float64)
        v = np.exp(2j * np.pi * (np.outer(ky * dy / By, np.ones(kx.size)) + kx * dx / Bx)).astype(np.complex64)
        if len(_RAMP_CACHE) > 256:
            _RAMP_CACHE.clear()
        _RAMP_CACHE[key] = v
    return v


def _local_surfaces(white: NDArray[np.complex64], centres: NDArray[np.int64], radius: int, Bx: int,
                    out: NDArray[np.float64]) -> NDArray[np.float64]:
    """Phase-correlation surfaces (Eq. (11), paper 2) of whitened cross-powers on the grids ``centres[b] + (-radius..radius)``.

    One matrix DFT for the batch (:func:`_local_kernels`) about the centre of its middle block; a block whose
    window was clipped at the image edge has another centre, and its ``white`` is multiplied in place by the
    phase ramp of the difference (:func:`_ramp`; the DC term, 1, is unchanged). Before, such blocks were
    their own group: a copy of the batch and a second product, in nearly every batch of a drifting sequence.
    """
    nb, By, nh = white.shape
    n = 2 * radius + 1
    c = centres[nb // 2]
    for b in np.nonzero(np.any(centres != c, axis=1))[0]:
        white[b] *= _ramp(By, Bx, int(centres[b, 0] - c[0]), int(centres[b, 1] - c[1]))
    Ey2, Xr = _local_kernels(By, Bx, radius, int(c[0]), int(c[1]))
    X = white.view(np.float32).reshape(-1, 2 * nh) @ Xr  # each row of W times Ex: real parts | imaginary parts
    out[...] = (Ey2 @ X.reshape(nb, 2 * By, n)) / (By * Bx)  # Eq. (11), paper 2: Re(Ey @ (W Ex))
    return out


def _local_field(shape: tuple[int, int], layout: BlockLayout, surf: NDArray[np.float64], dc: NDArray[np.float64],
                 centres: NDArray[np.int64], offs: NDArray[np.int64], radius: int, min_overlap: float,
                 Fcur: NDArray[np.complex64], Fprev: NDArray[np.complex64], mag: NDArray[np.float64]) -> BlockField:
    """The block field from the phase-correlation surfaces evaluated only near a predicted displacement.

    Deviation (speed, beyond the paper): the paper searches each block's whole surface (Eq. (11), paper 2) for
    several candidates; with a prediction the peak lies within a few pixels of it, so the surface is evaluated
    on a ``(2 radius + 1)^2`` grid there by a matrix DFT of the whitened cross-power (Eqs. (8)-(9), paper 2)
    (:func:`_local_surfaces`); its mean and spread follow from Parseval's theorem (a unit-magnitude spectrum
    of ``N`` points gives a surface of mean ``W_00 / N`` and mean square ``1 / N``), and a maximum on the
    grid's edge means the peak is elsewhere: the block has no vector (the caller falls back to the whole
    search).
    """
    nb = surf.shape[0]
    N = layout.search[0] * layout.search[1]
    n = 2 * radius + 1
    flat = surf.reshape(nb, -1).argmax(axis=1)
    iy, ix = flat // n, flat % n
    rows = np.arange(nb)
    interior = (iy > 0) & (iy < n - 1) & (ix > 0) & (ix < n - 1)
    vec = (centres + np.stack([iy, ix], axis=1) - radius + offs).astype(np.float64)
    good = interior & (_overlap(shape, layout, vec) >= min_overlap)  # the minimum-overlap rule
    vec[~good] = np.nan
    peak = np.where(good, surf[rows, iy, ix], np.nan)
    mean = dc / N
    std = np.sqrt(np.maximum(1.0 / N - mean * mean, 1e-30))  # Parseval: a unit-magnitude spectrum
    ratio = np.where(good, (peak - mean) / std, 0.0)
    fine = vec + parabolic(_nbh3(surf, np.clip(iy, 1, n - 2), np.clip(ix, 1, n - 2)))
    return BlockField(vec, peak, ratio, np.zeros(nb), fine, offs.astype(np.int64), Fcur, Fprev, mag)


def _nbh3(surf: NDArray[np.float64], yy: NDArray[np.int64], xx: NDArray[np.int64]) -> NDArray[np.float64]:
    """The 3 x 3 values of ``surf[b]`` around ``(yy[b], xx[b])`` (interior points)."""
    rows = np.arange(surf.shape[0])[:, None, None]
    u = np.arange(-1, 2)
    return surf[rows, (yy[:, None] + u)[:, :, None], (xx[:, None] + u)[:, None, :]]
