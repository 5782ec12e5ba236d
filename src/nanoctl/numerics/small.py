"""Small fixed-size vectors built inside kernels (one place for the pattern ``out = np.empty(4); out[0] = ...``)."""

import numpy as np

from nanoctl._jit import kernel

__all__ = ["vec4"]


@kernel(inline=True)
def vec4(a, b, c, d):
    """``np.array([a, b, c, d])`` as float64, without the list a kernel would otherwise build."""
    out = np.empty(4)
    out[0] = a
    out[1] = b
    out[2] = c
    out[3] = d
    return out
