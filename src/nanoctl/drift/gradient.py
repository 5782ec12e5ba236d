"""Gradient images that remove the z drift before phase correlation (Eqs. (2)-(3), paper 2).

``g_k(x, y) = h_k(x, y) - h_k(x - 1, y)``, Eq. (2), paper 2, is the horizontal
gradient (along the fast-scan x axis, i.e. along image columns within a row).
A constant height offset ``dz_k`` cancels, Eq. (3), paper 2, and so does any
offset that is constant along a scan line (line-to-line z jumps). The vertical
gradient is "defined similarly" (Sec. III.A, paper 2) and offered as an option.

Arrays are ``(rows, columns) = (y, x)``. The output has the input's shape: the
first column (row) of the gradient, where Eq. (2) has no left neighbour, is 0.
Every frame is treated the same way, so positions and drift are unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl._jit import kernel
from nanoctl.errors import InputError

__all__ = ["gradient_image", "unit_gradient", "GRADIENTS"]

GRADIENTS = ("horizontal", "vertical", "none")


def gradient_image(h: ArrayLike, kind: str = "horizontal", *, dtype: type = np.float32) -> NDArray:
    """Gradient image of a height image, Eq. (2), paper 2.

    Parameters
    ----------
    h : array_like, shape (rows, cols)
        Height image (any unit).
    kind : {"horizontal", "vertical", "none"}
        ``horizontal``: ``h[:, 1:] - h[:, :-1]`` (Eq. (2), paper 2); ``vertical``:
        ``h[1:, :] - h[:-1, :]``; ``none``: the height itself, mean removed.
    dtype : numpy dtype
        Output type (float32 for the FFT stage).

    Returns
    -------
    ndarray, shape (rows, cols)
        The gradient, 0 in the first column (horizontal) or row (vertical).

    Examples
    --------
    >>> gradient_image([[0.0, 1.0, 3.0], [5.0, 5.0, 5.0]]).tolist()
    [[0.0, 1.0, 2.0], [0.0, 0.0, 0.0]]
    """
    h = np.asarray(h, dtype=np.float64)
    if h.ndim != 2:
        raise InputError(f"gradient_image: expected a 2-D height image, got shape {h.shape}.")
    if kind == "horizontal":
        # Deviation: Eq. (2) has no left neighbour at x = 0; g = 0 there keeps the image size.
        g = np.zeros_like(h)
        g[:, 1:] = h[:, 1:] - h[:, :-1]  # Eq. (2), paper 2: g(x, y) = h(x, y) - h(x - 1, y)
    elif kind == "vertical":
        g = np.zeros_like(h)
        g[1:, :] = h[1:, :] - h[:-1, :]
    elif kind == "none":
        g = h - h.mean()
    else:
        raise InputError(f"gradient kind must be one of {', '.join(GRADIENTS)}, got {kind!r}.")
    return np.ascontiguousarray(g, dtype=dtype)


@kernel
def unit_gradient(h, vertical, out, rms_out):
    """``out`` = the gradient of Eq. (2), paper 2 (horizontal, or vertical), scaled to unit RMS (float32 output).

    The same values as ``gradient_image(h, kind) / rms`` computed in float64, in two passes over ``h``
    without temporaries; an all-zero gradient stays 0. ``rms_out[0]`` is the RMS before scaling: every
    pixel enters a difference (at least 2 px per side), so it is NaN or inf whenever ``h`` holds NaN or inf
    (the caller's finiteness check needs no pass of its own), and finite otherwise unless the squares overflow.
    """
    R, C = h.shape
    acc = np.zeros(C)
    for i in range(R):
        row = h[i]
        if vertical:
            if i > 0:
                up = h[i - 1]
                for j in range(C):
                    d = row[j] - up[j]  # Eq. (2), paper 2 (along y)
                    acc[j] += d * d
        else:
            for j in range(1, C):
                d = row[j] - row[j - 1]  # Eq. (2), paper 2: g(x, y) = h(x, y) - h(x - 1, y)
                acc[j] += d * d
    s = 0.0
    for j in range(C):
        s += acc[j]
    rms = np.sqrt(s / (R * C))
    rms_out[0] = rms
    inv = 1.0 / rms if rms > 0 else 1.0
    for i in range(R):
        row = h[i]
        o = out[i]
        if vertical:
            if i == 0:
                o[:] = 0.0
            else:
                up = h[i - 1]
                for j in range(C):
                    o[j] = np.float32((row[j] - up[j]) * inv)
        else:
            o[0] = 0.0
            for j in range(1, C):
                o[j] = np.float32((row[j] - row[j - 1]) * inv)
    return out
