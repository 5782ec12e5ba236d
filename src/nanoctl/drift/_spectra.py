"""Spectra of the windowed extended blocks, from row FFTs shared by vertically overlapping blocks (Eqs. (4), (6), paper 2).

The raised-cosine window of Eq. (4), paper 2 is separable, ``w = w_y w_x``, and the extended blocks
of one column start overlap by half their height, so the rows of ``img * w_x`` are transformed once
per strip (:func:`window_strips`, :func:`_strips`); each block then takes its rows of the strip,
subtracts its mean in the row spectrum (``(g - m) w_x`` has the row spectrum ``H - m W_x``), scales
them by ``w_y`` (:func:`strip_blocks`) and gets its column FFT (:func:`_block_spectra`). The result
equals ``rfft2`` of the windowed blocks (:func:`extract_windowed`), which is kept as the readable
reference and for whole images.
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.drift.window import raised_cosine_factor, raised_cosine_window

__all__ = ["extract_windowed", "window_strips", "strip_blocks", "CHUNK"]

# blocks per batched FFT call (spectra and surfaces stay in the core's cache): 16 measured fastest on a 512 x 512
# sequence, 2026-12-16 (per frame 9.8 ms against 10.1 with 8, 10.1 with 32, 10.5 with 64, 10.7 with 4), once
# the local surfaces were one product per batch; 4 was fastest before, with two products per batch
CHUNK = 16


@kernel
def extract_windowed(img, r0s, c0s, win, out):
    """``out[b] = (img[r0:r0+B_y, c0:c0+B_x] - mean) * win`` for every block ``b`` (fused, in place)."""
    nb = r0s.shape[0]
    By, Bx = win.shape
    inv = 1.0 / (By * Bx)
    acc = np.empty(Bx)
    for b in range(nb):
        r0 = r0s[b]
        c0 = c0s[b]
        o = out[b]
        acc[:] = 0.0
        for i in range(By):
            # a row view img[r, c0:c1] keeps the image's C layout (a 2-D sub-block view would not), so the
            # loops below are contiguous and vectorise; non-negative indices, no wraparound
            row = img[r0 + i, c0:c0 + Bx]
            for j in range(Bx):
                acc[j] += row[j]  # column sums: independent adds
        s = 0.0
        for j in range(Bx):
            s += acc[j]
        m = np.float32(s * inv)
        for i in range(By):
            row = img[r0 + i, c0:c0 + Bx]
            w = win[i]
            orow = o[i]
            for j in range(Bx):
                orow[j] = (row[j] - m) * w[j]  # Eq. (4), paper 2: weighting
    return out


@kernel
def window_strips(img, c0s, rlo, wx, marks, out, csum):
    """``out[s, r] = img[rlo + r, c0:c0+B_x] * w_x`` for each strip start ``c0 = c0s[s]``, and prefix column sums.

    The x factor of the separable window of Eq. (4), paper 2; the rows of a strip are shared by all the extended
    blocks that start at column ``c0`` (vertically overlapping blocks transform each row once, :func:`strip_blocks`).
    ``csum[s, k, j]`` (float64) is the sum of ``img[rlo + r, c0 + j]`` over the rows ``r < marks[k]`` (``marks``
    ascending), so that a block's sum is a difference of two of them.
    """
    ns, nr, Bx = out.shape
    nm = marks.shape[0]
    acc = np.empty(Bx)
    for s in range(ns):
        c0 = c0s[s]
        acc[:] = 0.0
        k = 0
        for r in range(nr):
            while k < nm and marks[k] == r:
                csum[s, k, :] = acc
                k += 1
            row = img[rlo + r, c0:c0 + Bx]  # a row view keeps the C layout: the loops vectorise
            o = out[s, r]
            for j in range(Bx):
                v = row[j]
                o[j] = v * wx[j]  # Eq. (4), paper 2: weighting by w_x
                acc[j] += v  # column sums: independent adds
        while k < nm:
            csum[s, k, :] = acc
            k += 1
    return out


@kernel
def strip_blocks(H, csum, sidx, roff, ka, kb, wy, Wx, Bx, out):
    """Row spectra of windowed blocks from strip row spectra: ``out[b, i] = w_y[i] (H[s, r + i] - m_b W_x)``.

    All complex arrays as float views (interleaved real and imaginary parts). ``H[s]`` are the row spectra of
    ``img * w_x`` of strip ``s`` (:func:`window_strips`), ``s = sidx[b]``, ``r = roff[b]``; ``m_b`` is the block
    mean (the column sums ``csum[s, kb[b]] - csum[s, ka[b]]``) and ``W_x`` the spectrum of ``w_x``, so that
    ``out[b]`` is the row spectrum of ``(block - m_b) * w`` (Eq. (4), paper 2) and its column FFT the block
    spectrum of Eq. (6), paper 2.
    """
    nb, By, n2 = out.shape
    inv = 1.0 / (By * Bx)
    for b in range(nb):
        s = sidx[b]
        r0 = roff[b]
        ca = csum[s, ka[b]]
        cb = csum[s, kb[b]]
        t = 0.0
        for j in range(Bx):
            t += cb[j] - ca[j]
        m = np.float32(t * inv)
        for i in range(By):
            h = H[s, r0 + i]
            o = out[b, i]
            w = wy[i]
            for j in range(n2):
                o[j] = (h[j] - m * Wx[j]) * w  # Eq. (4), paper 2: (block - m) w_x w_y, by linearity of the row FFT
    return out


def _c2c_cols_into(T: NDArray[np.complex64], out: NDArray[np.complex64], workers: int = 1) -> NDArray[np.complex64]:
    """``out[...] = scipy.fft.fft(T, axis=-2)`` (the column pass of a 2-D FFT; in place when ``T`` is ``out``)."""
    r = scipy.fft.fft(T, axis=-2, workers=workers, overwrite_x=T is out)
    if r.ctypes.data != out.ctypes.data or r.strides != out.strides:
        out[...] = r  # pocketfft transforms in place when allowed (a third faster): no copy then
    return out


_FACTOR_CACHE: dict[tuple[int, int], tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.complex64]]] = {}


def _factors(shape: tuple[int, int]) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.complex64]]:
    """The window factors ``w_y``, ``w_x`` of Eq. (4), paper 2 (float32) and the half spectrum of ``w_x`` (cached)."""
    v = _FACTOR_CACHE.get(shape)
    if v is None:
        By, Bx = shape
        wy = raised_cosine_factor(By).astype(np.float32)
        wx = raised_cosine_factor(Bx).astype(np.float32)
        Wx = np.fft.rfft(wx.astype(np.float64)).astype(np.complex64)
        v = _FACTOR_CACHE[shape] = (wy, wx, Wx)
    return v


_PLAN_CACHE: dict[bytes, tuple] = {}


def _strip_plan(r0s: NDArray[np.int64], c0s: NDArray[np.int64], By: int) -> tuple:
    """Which strip and rows each block uses (cached: the same layout and offset give the same plan)."""
    r0s = np.ascontiguousarray(r0s, dtype=np.int64)
    c0s = np.ascontiguousarray(c0s, dtype=np.int64)
    key = r0s.tobytes() + c0s.tobytes() + int(By).to_bytes(8, "little")
    v = _PLAN_CACHE.get(key)
    if v is None:
        cu, sidx = np.unique(c0s, return_inverse=True)
        rlo = int(r0s.min())
        nr = int(r0s.max()) + By - rlo
        roff = (r0s - rlo).astype(np.int64)
        marks, kab = np.unique(np.concatenate([roff, roff + By]), return_inverse=True)
        kab = kab.astype(np.int64).ravel()
        if len(_PLAN_CACHE) > 64:
            _PLAN_CACHE.clear()
        v = _PLAN_CACHE[key] = (cu.astype(np.int64), sidx.astype(np.int64).ravel(), rlo, nr, roff,
                                marks.astype(np.int64), kab[:roff.size].copy(), kab[roff.size:].copy())
    return v


def _strips(img: NDArray[np.float32], r0s: NDArray[np.int64], c0s: NDArray[np.int64], By: int, wx: NDArray[np.float32],
            workers: int = 1) -> tuple:
    """Row spectra of the strips ``img[:, c0:c0+B_x] * w_x`` for the blocks at ``(r0s, c0s)``, once per strip row.

    Returns what :func:`strip_blocks` needs: the extended blocks overlap by half their height, so each image row
    is transformed once per strip instead of once per block that holds it.
    """
    Bx = wx.shape[0]
    cu, sidx, rlo, nr, roff, marks, ka, kb = _strip_plan(r0s, c0s, By)
    csum = np.empty((cu.size, marks.size, Bx))
    H = np.empty((cu.size, nr, Bx // 2 + 1), dtype=np.complex64)
    # one strip at a time: its windowed rows are still in the core's cache for their FFT
    rows = np.empty((1, nr, Bx), dtype=np.float32)
    for i in range(cu.size):
        window_strips(img, cu[i:i + 1], rlo, wx, marks, rows, csum[i:i + 1])
        H[i:i + 1] = scipy.fft.rfft(rows, axis=-1, workers=workers)  # the row pass of Eq. (6), paper 2
    return H.view(np.float32), csum, sidx, roff, ka, kb


def _block_spectra(st: tuple, b0: int, b1: int, wy: NDArray[np.float32], Wx: NDArray[np.complex64], Bx: int,
                   out: NDArray[np.complex64], workers: int = 1) -> NDArray[np.complex64]:
    """Spectra (Eq. (6), paper 2) of the windowed blocks ``b0:b1`` of a :func:`_strips` result, into ``out``."""
    H, csum, sidx, roff, ka, kb = st
    strip_blocks(H, csum, sidx[b0:b1], roff[b0:b1], ka[b0:b1], kb[b0:b1], wy, Wx.view(np.float32), Bx,
                 out.view(np.float32))
    return _c2c_cols_into(out, out, workers)  # the column pass, in place


_WIN_CACHE: dict[tuple[int, int], NDArray[np.float32]] = {}


def _window(shape: tuple[int, int]) -> NDArray[np.float32]:
    w = _WIN_CACHE.get(shape)
    if w is None:
        w = _WIN_CACHE[shape] = raised_cosine_window(shape)
    return w
