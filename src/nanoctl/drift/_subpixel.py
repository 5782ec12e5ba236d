"""Sub-pixel displacement common to a set of blocks: upsampled DFT of their summed cross-power (beyond the paper).

The raw cross-power spectra (Eq. (8), paper 2) of the inlier blocks, each scaled to unit mean magnitude
and re-phased by its window offset, are summed (:func:`~._cross_power.accumulate_cross`) and the
correlation is evaluated on a fine grid around the integer estimate by a matrix-multiply DFT
(Guizar-Sicairos et al. [1]_), with a parabola on the fine grid (:func:`_upsampled_peak`).
:func:`residual_shift` is one refinement iteration: the previous frame is moved by the estimate
(exact Fourier shift) and the small residual is measured in the same windows as the current frame's,
which removes the pull of the static windows towards zero.

References
----------
.. [1] M. Guizar-Sicairos, S. T. Thurman and J. R. Fienup, "Efficient subpixel
   image registration algorithms", Opt. Lett. 33(2), 156-158 (2008).
   DOI 10.1364/OL.33.000156.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nanoctl.drift._cross_power import accumulate_cross
from nanoctl.drift._layout import BlockLayout
from nanoctl.drift._resample import fourier_shift_image
from nanoctl.drift._spectra import CHUNK, _block_spectra, _factors, _strips

__all__ = ["residual_shift", "refine_blocks", "refine_subpixel"]


def residual_shift(prev: NDArray[np.float32], cur: NDArray[np.float32], layout: BlockLayout,
                   blocks: NDArray[np.bool_], shift: tuple[float, float], *, upsample: int = 50,
                   workers: int = 1, cur_spectra: NDArray[np.complex64] | None = None,
                   prev_fft: NDArray[np.complex64] | None = None) -> tuple[float, float]:
    """What is left of the displacement after moving ``prev`` by ``shift`` (one refinement iteration).

    The previous frame is re-sampled at ``-shift`` (exact Fourier shift, once for the whole image) and its
    selected blocks are taken inside the same windows as the current frame's, so the residual is near zero
    and the static windows no longer bias it; only the forward FFT of those blocks, their raw cross-power
    and the upsampled DFT are computed (no peak search).
    """
    By, Bx = layout.search
    sel = np.nonzero(blocks)[0].astype(np.int64)
    r0, c0 = layout.ext_r0[sel], layout.ext_c0[sel]
    moved = fourier_shift_image(prev, float(shift[0]), float(shift[1]), workers=workers, spectrum=prev_fft)
    total = np.zeros((By, Bx // 2 + 1), dtype=np.complex128)
    ch = max(1, min(sel.size, CHUNK))
    wy, wx, Wx = _factors((By, Bx))
    stm = _strips(moved, r0, c0, By, wx, workers)
    stc = _strips(cur, r0, c0, By, wx, workers) if cur_spectra is None else None
    Fbuf = np.empty((2, ch, By, Bx // 2 + 1), dtype=np.complex64)
    zero = np.zeros(ch)
    minus = np.full(ch, -1.0)
    ar = np.arange(ch, dtype=np.int64)
    for b0 in range(0, sel.size, ch):
        b1 = min(sel.size, b0 + ch)
        n = b1 - b0
        Fa = _block_spectra(stm, b0, b1, wy, Wx, Bx, Fbuf[0, :n], workers)
        if cur_spectra is None:
            Fb, ib = _block_spectra(stc, b0, b1, wy, Wx, Bx, Fbuf[1, :n], workers), ar[:n]
        else:
            Fb, ib = cur_spectra, sel[b0:b1]
        accumulate_cross(Fa, ar[:n], Fb, ib, minus[:n], zero[:n], zero[:n], Bx, total)
    ry, rx, _ = _upsampled_peak(total, (0.0, 0.0), upsample, (By, Bx), sel.size)
    return ry, rx


def refine_blocks(prev_spectra: NDArray[np.complex64], ia: NDArray[np.int64], cur_spectra: NDArray[np.complex64],
                  ib: NDArray[np.int64], mag: NDArray[np.float64] | None, offsets: NDArray[np.int64],
                  around: tuple[float, float], *, upsample: int = 50,
                  shape: tuple[int, int]) -> tuple[float, float, float]:
    """:func:`refine_subpixel` of the raw cross-power ``cur_spectra[ib] conj(prev_spectra[ia])`` of some blocks.

    The same sum and upsampled DFT, with the cross-power of each block formed on the fly
    (:func:`accumulate_cross`) rather than stored for all blocks. ``mag`` are the blocks' mean cross-power
    magnitudes (as from :func:`whiten`; None computes them).
    """
    By, Bx = shape
    ia = np.ascontiguousarray(ia, dtype=np.int64)
    ib = np.ascontiguousarray(ib, dtype=np.int64)
    m = np.full(ia.size, -1.0) if mag is None else np.ascontiguousarray(mag, dtype=np.float64)
    o = np.asarray(offsets, dtype=np.float64).reshape(-1, 2)
    total = np.zeros((By, Bx // 2 + 1), dtype=np.complex128)
    accumulate_cross(prev_spectra, ia, cur_spectra, ib, m, np.ascontiguousarray(o[:, 0]),
                     np.ascontiguousarray(o[:, 1]), Bx, total)
    return _upsampled_peak(total, around, upsample, shape, ia.size)


def refine_subpixel(spectra: NDArray[np.complex64], offsets: NDArray[np.int64], around: tuple[float, float], *,
                    upsample: int = 50, shape: tuple[int, int]) -> tuple[float, float, float]:
    """Sub-pixel displacement common to a set of blocks, by the upsampled DFT of Guizar-Sicairos et al. [1]_.

    The cross-power spectra of the blocks (each re-phased to the displacement between the frames by
    its window offset) are summed and the correlation is evaluated on a grid of step ``1 / upsample``
    over +-0.75 px around ``around`` by a matrix-multiply DFT (no zero-padded FFT).

    Parameters
    ----------
    spectra : ndarray, shape (n, B_y, B_x // 2 + 1)
        Normalised cross-power spectra (rfft layout) of the blocks to combine.
    offsets : ndarray, shape (n, 2)
        Window offsets ``o`` of those blocks [px].
    around : (float, float)  [px]
        Integer-pixel estimate of the displacement.
    upsample : int
        Upsampling factor ``U``.
    shape : (B_y, B_x)
        Extended block size.

    Returns
    -------
    dy, dx : float  [px]
        Refined displacement.
    peak : float
        Correlation at the refined peak divided by the number of blocks (1 for a perfect translation).
    """
    By, Bx = shape
    ky = np.fft.fftfreq(By) * By
    kx = np.arange(Bx // 2 + 1, dtype=np.float64)
    total = np.zeros((By, Bx // 2 + 1), dtype=np.complex128)
    uo, inv = np.unique(offsets, axis=0, return_inverse=True)
    # each block counts once: its spectrum is scaled to unit mean magnitude (with beta = 0 a block whose
    # content changed strongly would otherwise dominate by its energy)
    mag = np.abs(spectra).mean(axis=(1, 2))
    wb = np.where(mag > 0, 1.0 / np.where(mag > 0, mag, 1.0), 0.0)
    for g in range(uo.shape[0]):
        sel = inv.ravel() == g
        S = np.tensordot(wb[sel], spectra[sel], axes=(0, 0)).astype(np.complex128)
        # re-phase from the window-local shift to the frame displacement: d = o + d_local
        ramp = np.exp(-2j * np.pi * (np.outer(ky, np.ones_like(kx)) * uo[g, 0] / By + kx[None, :] * uo[g, 1] / Bx))
        total += S * ramp
    return _upsampled_peak(total, around, upsample, shape, spectra.shape[0])


_DFT_CACHE: dict[tuple[int, int, int], tuple[NDArray, NDArray, NDArray, NDArray, NDArray]] = {}


def _dft_kernels(By: int, Bx: int, upsample: int):
    """Frequencies and the matrix-DFT factors on the fine grid about 0 (cached; moved to ``around`` by a ramp)."""
    key = (By, Bx, upsample)
    v = _DFT_CACHE.get(key)
    if v is None:
        ky = np.fft.fftfreq(By) * By
        kx = np.arange(Bx // 2 + 1, dtype=np.float64)
        U = float(upsample)
        n = int(np.ceil(1.5 * U))
        grid = (np.arange(n) - n // 2) / U
        Ey0 = np.exp(2j * np.pi * np.outer(grid, ky) / By)  # (n, B_y)
        Ex0 = np.exp(2j * np.pi * np.outer(kx, grid) / Bx)  # (B_x/2+1, n)
        v = _DFT_CACHE[key] = (ky, kx, grid, Ey0, Ex0)
    return v


def _upsampled_peak(total: NDArray[np.complex128], around: tuple[float, float], upsample: int,
                    shape: tuple[int, int], nblk: int) -> tuple[float, float, float]:
    """Peak of the inverse DFT of the half-spectrum ``total`` on the fine grid about ``around`` (Guizar-Sicairos [1]_)."""
    By, Bx = shape
    ky, kx, grid, Ey0, Ex0 = _dft_kernels(By, Bx, int(upsample))
    # Hermitian weights of the half spectrum: columns 0 and B_x/2 (even B_x) once, the others twice
    wts = np.full(kx.size, 2.0)
    wts[0] = 1.0
    if Bx % 2 == 0:
        wts[-1] = 1.0
    U = float(upsample)
    n = grid.size
    gy = around[0] + grid
    gx = around[1] + grid
    # exp(2 pi i (a + g) k / B) = exp(2 pi i a k / B) exp(2 pi i g k / B): the grid part is cached
    Ey = Ey0 * np.exp(2j * np.pi * around[0] * ky / By)[None, :] if around[0] != 0.0 else Ey0  # (n, B_y)
    Ex = Ex0 * (wts * np.exp(2j * np.pi * around[1] * kx / Bx))[:, None]  # (B_x/2+1, n)
    c = (Ey @ total @ Ex).real / (By * Bx)  # inverse DFT of Eq. (10), paper 2, on the fine grid
    iy, ix = np.unravel_index(int(np.argmax(c)), c.shape)
    nblk = max(1, int(nblk))
    # a parabola through the fine-grid maximum and its neighbours removes the 1/(2U) quantisation, which would
    # otherwise add up over a sequence whose steps share the same fractional part
    fy = fx = 0.0
    if 0 < iy < n - 1:
        den = c[iy - 1, ix] - 2 * c[iy, ix] + c[iy + 1, ix]
        fy = 0.5 * (c[iy - 1, ix] - c[iy + 1, ix]) / den if den < 0 else 0.0
    if 0 < ix < n - 1:
        den = c[iy, ix - 1] - 2 * c[iy, ix] + c[iy, ix + 1]
        fx = 0.5 * (c[iy, ix - 1] - c[iy, ix + 1]) / den if den < 0 else 0.0
    fy, fx = float(np.clip(fy, -0.5, 0.5)), float(np.clip(fx, -0.5, 0.5))
    return float(gy[iy] + fy / U), float(gx[ix] + fx / U), float(c[iy, ix] / nblk)
