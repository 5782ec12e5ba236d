"""Re-sampling of whole images: the exact (band-limited) sub-pixel shift and block-mean downsampling.

:func:`fourier_shift_image` moves an image by a sub-pixel ``(s_y, s_x)`` by a phase ramp on its
spectrum, ``F'(k) = F(k) exp(-2 pi i (k_y s_y / R + k_x s_x / C))`` (the shift theorem behind Eqs.
(5)-(7), paper 2). It is exact for band-limited content; a cubic convolution (Keys), used here before,
attenuates and phase-shifts the high frequencies of a gradient image and biased the sub-pixel step
by up to 0.15 px on real AFM texture. The image is treated as periodic, so content within ``|s|`` px
of an edge wraps; the windows of Eq. (4), paper 2 weight those pixels by nearly zero.
:func:`block_mean` block-averages an image for the coarse stage.
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from nanoctl._jit import kernel

__all__ = ["fourier_shift_image", "block_mean", "downsample"]

_RAMP_CACHE: dict[tuple[int, int], tuple[NDArray[np.float64], NDArray[np.float64]]] = {}


def fourier_shift_image(img: NDArray[np.float32], sy: float, sx: float, *, workers: int = 1,
                        spectrum: NDArray[np.complex64] | None = None) -> NDArray[np.float32]:
    """``out(y, x) = img(y - s_y, x - s_x)`` by the shift theorem (periodic image; features move by ``+s``).

    Parameters
    ----------
    img : ndarray of float32, shape (R, C)
    sy, sx : float  [px]
    workers : int
        Threads for ``scipy.fft``.
    spectrum : ndarray of complex64, optional
        ``scipy.fft.rfft2(img)``, when already known (a keyframe shifted for many frames); not modified.

    Returns
    -------
    ndarray of float32, shape (R, C)
    """
    R, C = img.shape
    f = _RAMP_CACHE.get((R, C))
    if f is None:
        f = _RAMP_CACHE[(R, C)] = (np.fft.fftfreq(R), np.fft.rfftfreq(C))
    ky, kx = f
    F = scipy.fft.rfft2(img, workers=workers) if spectrum is None else spectrum.copy()
    ey = np.exp(-2j * np.pi * ky * float(sy)).astype(np.complex64)  # shift theorem, rows
    ex = np.exp(-2j * np.pi * kx * float(sx)).astype(np.complex64)  # and columns (separable ramp)
    F *= ey[:, None]
    F *= ex[None, :]
    return scipy.fft.irfft2(F, s=(R, C), workers=workers).astype(np.float32, copy=False)


@kernel
def block_mean(img, f, out):
    """``out[i, j]`` = mean of the ``f x f`` block ``img[i f:(i+1) f, j f:(j+1) f]`` (downsampling for the coarse stage)."""
    r, c = out.shape
    inv = 1.0 / (f * f)
    acc = np.empty(c * f)
    for i in range(r):
        acc[:] = 0.0
        for u in range(f):
            row = img[i * f + u]  # a row view (C layout): the column sums vectorise
            for x in range(c * f):
                acc[x] += row[x]
        for j in range(c):
            s = 0.0
            for v in range(f):
                s += acc[j * f + v]
            out[i, j] = s * inv
    return out


def downsample(img: NDArray[np.float32], f: int) -> NDArray[np.float32]:
    """Block mean of ``f x f`` blocks (the image itself for ``f = 1``)."""
    if f == 1:
        return img
    R, C = img.shape
    return block_mean(img, f, np.empty((R // f, C // f), dtype=np.float32))
