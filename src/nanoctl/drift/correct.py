"""Drift correction of an image stack: every frame moved onto a reference frame by its measured drift.

Frame ``k`` with drift ``d_k`` [px] (features at ``p + d_k`` relative to the origin frame) is moved by
``s_k = d_ref - d_k`` with the exact sub-pixel shift of the spectrum (the shift theorem, as in the
measurement's refinement step, :func:`~nanoctl.drift._resample.fourier_shift_image`), so that its features
sit where they are in the reference frame. Pixels that the shift brought in from outside the frame are
NaN; by default the stack is cropped to the common area, where every frame with a number has data.
Frames without a drift value are all NaN (page ``k`` stays frame ``k``).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray

from nanoctl.errors import InputError

__all__ = ["shift_frame", "correct_stack", "common_area"]


def shift_frame(frame: ArrayLike, shift: tuple[float, float]) -> NDArray[np.float64]:
    """``out(y, x) = frame(y - s_y, x - s_x)`` (exact Fourier shift), NaN where the data came from outside the frame.

    Parameters
    ----------
    frame : array_like, shape (R, C)
    shift : (float, float)  [px]
        ``(s_y, s_x)``; features move by ``+s``.

    Returns
    -------
    ndarray, shape (R, C)
    """
    f = np.asarray(frame, dtype=np.float64)
    R, C = f.shape
    sy, sx = float(shift[0]), float(shift[1])
    m = f.mean()
    F = scipy.fft.rfft2(f - m)
    F *= np.exp(-2j * np.pi * np.fft.fftfreq(R) * sy)[:, None]  # shift theorem, rows
    F *= np.exp(-2j * np.pi * np.fft.rfftfreq(C) * sx)[None, :]  # and columns
    out = scipy.fft.irfft2(F, s=(R, C)) + m
    # rows y whose source y - s_y lies outside [0, R - 1] wrapped round: no data there
    out[:max(0, min(R, math.ceil(sy - 1e-9))), :] = np.nan
    out[max(0, R + math.floor(sy + 1e-9)):, :] = np.nan
    out[:, :max(0, min(C, math.ceil(sx - 1e-9)))] = np.nan
    out[:, max(0, C + math.floor(sx + 1e-9)):] = np.nan
    return out


def common_area(shape: tuple[int, int], shifts: NDArray[np.float64]) -> tuple[slice, slice]:
    """Rows and columns where every frame moved by ``shifts`` (K, 2) [px] (finite rows only) has data."""
    R, C = shape
    s = shifts[np.all(np.isfinite(shifts), axis=1)]
    if s.size == 0:
        return slice(0, R), slice(0, C)
    y0 = max(0, math.ceil(s[:, 0].max() - 1e-9))
    y1 = min(R, R + math.floor(s[:, 0].min() + 1e-9))
    x0 = max(0, math.ceil(s[:, 1].max() - 1e-9))
    x1 = min(C, C + math.floor(s[:, 1].min() + 1e-9))
    return slice(y0, max(y0, y1)), slice(x0, max(x0, x1))


def correct_stack(frames: ArrayLike, drift: ArrayLike, *, reference: int = 0, pad: str = "crop"
                  ) -> NDArray[np.float32]:
    """The drift-corrected stack: each frame moved onto frame ``reference``.

    Parameters
    ----------
    frames : array_like, shape (K, R, C)
    drift : array_like, shape (K, 2)  [px]
        ``(dy, dx)`` of each frame relative to the origin (NaN: no number, the frame is all NaN).
    reference : int
        The frame the others are moved onto; it must have a drift value.
    pad : {"crop", "nan"}
        ``"crop"``: the common area only; ``"nan"``: full frames, NaN where a frame has no data.

    Returns
    -------
    ndarray of float32, shape (K, R', C')

    Raises
    ------
    InputError
        A reference outside the stack or without a drift value, an unknown ``pad``, or no common area.
    """
    fr = np.asarray(frames, dtype=np.float64)
    d = np.asarray(drift, dtype=np.float64)
    K = fr.shape[0]
    if pad not in ("crop", "nan"):
        raise InputError(f"--pad must be 'nan' (full frames) or left out (the common area), got {pad!r}.")
    if not (0 <= reference < K) or not np.all(np.isfinite(d[reference])):
        ok = [k for k in range(K) if np.all(np.isfinite(d[k]))]
        raise InputError(f"--reference must name a frame with a drift value (0..{K - 1}, e.g. {ok[:5]}), "
                         f"got {reference}.")
    shifts = d[reference][None, :] - d
    out = np.full(fr.shape, np.nan, dtype=np.float32)
    for k in range(K):
        if np.all(np.isfinite(shifts[k])):
            out[k] = shift_frame(fr[k], shifts[k])
    if pad == "nan":
        return out
    rs, cs = common_area(fr.shape[1:], shifts)
    if rs.stop <= rs.start or cs.stop <= cs.start:
        raise InputError("the frames have no common area (drift larger than the frame); use --pad nan.")
    return np.ascontiguousarray(out[:, rs, cs])
