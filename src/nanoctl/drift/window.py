"""The 2-D raised-cosine weighting window of Eq. (4), paper 2.

``w(x, y) = w_x w_y = 1/4 [1 - cos(2 pi (x + 1/2) / M)] [1 - cos(2 pi (y + 1/2) / M)]``,
Eq. (4), paper 2, applied to each extended (M x M, M = 128) block so that the
central block gets the most weight.

Deviation: Eq. (4) prints ``x, y = 1, 2, ..., M``; with ``x + 1/2`` that window
is not symmetric about the block centre (it is shifted by one pixel and its
last sample is not ~0). We use ``x, y = 0, ..., M - 1``, which gives the
symmetric window the text describes (zero-phase about the centre, near zero at
both edges). Rectangular blocks use ``M_x`` and ``M_y`` separately.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["raised_cosine_window", "raised_cosine_factor"]


def raised_cosine_window(shape: tuple[int, int] | int, *, dtype: type = np.float32) -> NDArray:
    """The separable raised-cosine window, Eq. (4), paper 2.

    Parameters
    ----------
    shape : int or (M_y, M_x)
        Window size in pixels.
    dtype : numpy dtype

    Returns
    -------
    ndarray, shape (M_y, M_x)

    Examples
    --------
    >>> w = raised_cosine_window(4, dtype=np.float64)
    >>> np.round(w[1], 4).tolist()  # w_y(1) w_x(x); w(1) = 0.5 (1 - cos(3 pi / 4)) = 0.8536, w(0) = 0.1464
    [0.125, 0.7286, 0.7286, 0.125]
    """
    if isinstance(shape, (int, np.integer)):
        shape = (int(shape), int(shape))
    my, mx = (int(s) for s in shape)
    if my < 2 or mx < 2:
        raise InputError(f"raised_cosine_window: size must be >= 2 pixels, got {shape}.")
    w = np.outer(raised_cosine_factor(my), raised_cosine_factor(mx))  # Eq. (4), paper 2: w = w_x * w_y
    return w.astype(dtype)


def raised_cosine_factor(m: int) -> NDArray[np.float64]:
    """One factor of the separable window of Eq. (4), paper 2: ``w(x) = 1/2 [1 - cos(2 pi (x + 1/2) / M)]``, float64."""
    x = np.arange(int(m))  # Deviation: x = 0..M-1 (printed 1..M), see module docstring
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * (x + 0.5) / m))  # Eq. (4), paper 2, one factor
