"""Sub-pixel refinement of a pair's displacement on the pixels that still match: a masked correlation (beyond the paper).

The block estimate ``d0`` (Sec. III.B, paper 2, with the upsampled-DFT step of :mod:`._subpixel`) combines
whole ``B_y x B_x`` windows: where manipulation rewrote much of the frame, every window mixes unchanged
and new content, the new content adds its own random cross-power to the sum and the estimate wanders by
a few tenths of a pixel. Here the pixels decide instead:

1. the previous (gradient) image is moved by ``d0`` (exact Fourier shift), ``A = prev(. - d0)``, and the
   local correlation of ``A`` and ``cur`` (``B``) is measured over the ``T x T`` window about each pixel,

       rho = 2 sum(A B) / (sum(A^2) + sum(B^2)),

   about ``SNR / (1 + SNR)`` where the content only moved, 0 (+- the window's sampling spread) where it
   is new, negative where it is anti-correlated; each pixel gets the weight ``w = clip(rho, 0, 1)^2``
   (a border of ``|d0| + 2`` px, where the periodic shift wraps content, gets none, and the weight is
   tapered to full over the next ``T`` px);
2. the displacement is the minimum of the weighted sum of squared differences

       J(d) = sum_x w(x) (B(x) - prev(x - d))^2 = const - 2 c(d) + E(d),
       c(d) = sum_x w(x) B(x) prev(x - d),     E(d) = sum_x w(x) prev^2(x - d),

   ``c`` evaluated exactly for any sub-pixel ``d`` from the spectrum ``rfft2(w B) conj(rfft2(prev))``
   (the inverse DFT at one point, its value and its first and second derivatives, in one pass over the
   spectra per Newton step, :func:`cross_moments`; no grid), ``E`` to first order about ``d0``, its gradient
   ``dE/dd = 2 sum w A d(prev(. - d))/dd`` from ``rfft2(w A) conj(rfft2(prev))`` the same way (so that the
   same image twice gives exactly 0; its curvature, measured, changed nothing). Without ``E`` (the plain
   masked cross-correlation peak) the energy that the mask lets in or out as ``prev`` moves under it
   biased the estimate (Si(7x7) heavy manipulation 0.22 px instead of 0.06 px at worst, docs/drift.md).
   The gain is free: ``min_s sum w (B - s prev(. - d))^2 = sum w B^2 - c^2 / E``, so the displacement
   maximises ``c(d)^2 / E(d)``, whose gradient vanishes where ``c' = s E' / 2`` with ``s = c / E`` (``s = 1``
   is the plain ``J``). Each frame's gradient image is scaled to unit RMS, so a frame whose rewritten
   70 % holds other content has another scale than the unmanipulated frame 0 and the plain ``J`` (gain 1)
   let ``E``'s slope pull the estimate. With the restart from its own result (``estimate.py``): the Bruker
   polymer's heavy-manipulation worst frame 0.101 -> 0.079 px, Si(7x7) noise and patches 0.064 -> 0.046
   (docs/drift.md, "Precision of the pairs").

The weight ``rho^2`` is a soft inlier weight with no threshold to choose: near 1 where the content only
moved and the image is clean, ``(SNR / (1 + SNR))^2`` where it only moved but is noisy, and about
``1 / n`` (the squared sampling spread of a correlation over ``n`` independent pixels) where the content
is new. Measured on the heavy-manipulation and noisy sequences of tests/drift (seeds 0-2, docs/drift.md)
it beat both a binary mask (``rho`` above 3 spreads of the negative ``rho`` values, which only unrelated
content gives) and the weight ``rho``. The Newton steps use the exact curvature; a Gauss-Newton
(Lucas-Kanade [1]_) step would use the curvature of the noisy gradient images, several times too large
where the gradients are noise-dominated: slow convergence from a start a few tenths of a pixel off.

References
----------
.. [1] B. D. Lucas and T. Kanade, "An iterative image registration technique with an application to
   stereo vision", Proc. 7th IJCAI, 674-679 (1981).
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from nanoctl._jit import kernel

__all__ = ["cross_moments", "match_weights", "ramp_product", "refine_masked"]


@kernel(numpy_errors=True)
def match_weights(A, cur, T, border, W):
    """Weights of the pixels that still match (module docstring, step 1); ``A`` is ``prev`` moved by the estimate.

    ``rho = 2 sum(A B) / (sum(A^2) + sum(B^2))`` over the ``T x T`` window about each pixel (rows and columns
    ``i - T // 2 .. i - T // 2 + T - 1``, clipped to the image; running sums), ``w = clip(rho, 0, 1)^2``, zero
    within ``border`` px of an edge and tapered linearly to full over the next ``T`` px (so that ``w`` has no
    step). Writes ``W[0] = w cur`` and ``W[1] = w A``; returns the sum of ``w``.
    """
    R, C = A.shape
    h = T // 2
    cab = np.zeros(C)  # column sums of A B and of A^2 + B^2 over the window's rows
    cden = np.zeros(C)
    pab = np.zeros(C + 1)  # their prefix sums along the row
    pden = np.zeros(C + 1)
    c0 = np.empty(C, dtype=np.int64)
    c1 = np.empty(C, dtype=np.int64)
    taper = np.zeros(C)
    for x in range(C):
        c0[x] = max(0, x - h)
        c1[x] = min(C, x - h + T)
        if border <= x < C - border:
            taper[x] = min(1.0, (min(x, C - 1 - x) - border + 1) / T)
    tw = np.zeros(C)  # per-column sums of w (no loop-carried dependency along a row: it vectorises)
    rho = np.zeros(C)
    W[:] = 0.0
    wB = W[0]
    wA = W[1]
    r0 = 0
    r1 = 0
    for y in range(R - border):
        while r1 < min(R, y - h + T):  # rows entering the window
            a = A[r1]
            b = cur[r1]
            for x in range(C):
                ax = np.float64(a[x])
                bx = np.float64(b[x])
                cab[x] += ax * bx
                cden[x] += ax * ax + bx * bx
            r1 += 1
        while r0 < max(0, y - h):  # rows leaving it
            a = A[r0]
            b = cur[r0]
            for x in range(C):
                ax = np.float64(a[x])
                bx = np.float64(b[x])
                cab[x] -= ax * bx
                cden[x] -= ax * ax + bx * bx
            r0 += 1
        if y < border:
            continue
        s1 = 0.0
        s2 = 0.0
        for x in range(C):
            s1 += cab[x]
            s2 += cden[x]
            pab[x + 1] = s1
            pden[x + 1] = s2
        for x in range(C):
            rho[x] = 2.0 * (pab[c1[x]] - pab[c0[x]]) / max(pden[c1[x]] - pden[c0[x]], 1e-30)
        t = min(1.0, (min(y, R - 1 - y) - border + 1) / T)
        a = A[y]
        b = cur[y]
        wby = wB[y]
        way = wA[y]
        for x in range(C):
            r = min(max(rho[x], 0.0), 1.0)
            q = r * r * t * taper[x]
            wby[x] = np.float32(q * b[x])
            way[x] = np.float32(q * a[x])
            tw[x] += q
    total = 0.0
    for x in range(C):
        total += tw[x]
    return total


@kernel
def ramp_product(F, ey, ex, out):
    """``out[i, j] = F[i, j] ey[i] ex[j]`` (the shift theorem's separable ramp on a half spectrum)."""
    ny, nx = F.shape
    for i in range(ny):
        e = ey[i]
        for j in range(nx):
            out[i, j] = F[i, j] * (e * ex[j])
    return out


@kernel
def cross_moments(G, F, dy, dx, C, wts, out):
    """The cross-correlation ``c_n(d)`` of ``G[n]`` and ``F`` at ``d = (dy, dx)``, and its first and second derivatives.

    ``c_n(d) = sum_k G[n, k] conj(F[k]) exp(2 pi i (k_y d_y + k_x d_x)) / (R C)`` (the inverse DFT of the
    cross-power of Eq. (8), paper 2, at one sub-pixel point) over half spectra (rfft layout of ``R x C`` images,
    Hermitian weights ``wts``; ``k`` in cycles per px). Writes ``out[n] = (c, dc/dd_y, dc/dd_x, d2c/dd_y^2,
    d2c/dd_y dd_x, d2c/dd_x^2)``. One pass over the spectra, the cross-power formed on the fly (never stored):
    per column the sums over the rows of ``exp(2 pi i k_y d_y) k_y^m G conj(F)`` (m = 0, 1, 2; the loop along a
    row vectorises), then those combined with the column factors.
    """
    nn, R, nh = G.shape
    q = np.zeros((nn, 6, nh))  # per column: real and imaginary parts of the row sums with k_y^0, k_y^1, k_y^2
    for n in range(nn):  # one spectrum at a time (the row loop over both at once did not vectorise: 5 x slower)
        qn = q[n]
        q0r = qn[0]
        q0i = qn[1]
        q1r = qn[2]
        q1i = qn[3]
        q2r = qn[4]
        q2i = qn[5]
        for i in range(R):
            ky = (i if i < (R + 1) // 2 else i - R) / R
            ph = 2.0 * np.pi * ky * dy
            er = np.cos(ph)
            ei = np.sin(ph)
            ky2 = ky * ky
            f = F[i]
            g = G[n, i]
            for j in range(nh):
                fr = np.float64(f[j].real)
                fi = np.float64(f[j].imag)
                gr = np.float64(g[j].real)
                gi = np.float64(g[j].imag)
                pr = gr * fr + gi * fi  # G conj(F), Eq. (8), paper 2
                pi = gi * fr - gr * fi
                ur = er * pr - ei * pi  # times the row's phase
                ui = er * pi + ei * pr
                q0r[j] += ur
                q0i[j] += ui
                q1r[j] += ky * ur
                q1i[j] += ky * ui
                q2r[j] += ky2 * ur
                q2i[j] += ky2 * ui
    tp = 2.0 * np.pi
    N = R * C
    for n in range(nn):
        qn = q[n]
        v0 = 0.0  # Re sum e          -> c = v0 / N
        a1 = 0.0  # Im sum e k_y      -> dc/dd_y = -2 pi a1 / N
        a2 = 0.0  # Re sum e k_y^2    -> d2c/dd_y^2 = -(2 pi)^2 a2 / N
        b0 = 0.0  # Im sum e k_x      -> dc/dd_x
        b1 = 0.0  # Re sum e k_y k_x  -> d2c/dd_y dd_x
        c0 = 0.0  # Re sum e k_x^2    -> d2c/dd_x^2
        for j in range(nh):
            kx = j / C
            ph = tp * kx * dx
            xr = wts[j] * np.cos(ph)
            xi = wts[j] * np.sin(ph)
            v0 += xr * qn[0, j] - xi * qn[1, j]
            a1 += xr * qn[3, j] + xi * qn[2, j]
            a2 += xr * qn[4, j] - xi * qn[5, j]
            b0 += kx * (xr * qn[1, j] + xi * qn[0, j])
            b1 += kx * (xr * qn[2, j] - xi * qn[3, j])
            c0 += kx * kx * (xr * qn[0, j] - xi * qn[1, j])
        out[n, 0] = v0 / N
        out[n, 1] = -tp * a1 / N
        out[n, 2] = -tp * b0 / N
        out[n, 3] = -tp * tp * a2 / N
        out[n, 4] = -tp * tp * b1 / N
        out[n, 5] = -tp * tp * c0 / N
    return out


def _fixed(R: int, C: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Row and column frequencies [cycles/px] of the ``R x C`` half spectrum and its Hermitian weights (cached)."""
    v = _FIXED.get((R, C))
    if v is None:
        wts = np.full(C // 2 + 1, 2.0)  # columns 0 and C/2 (even C) once, the others twice
        wts[0] = 1.0
        if C % 2 == 0:
            wts[-1] = 1.0
        if len(_FIXED) > 16:
            _FIXED.clear()
        v = _FIXED[(R, C)] = (np.fft.fftfreq(R), np.fft.rfftfreq(C), wts)
    return v


_FIXED: dict[tuple[int, int], tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] = {}


def refine_masked(prev: NDArray[np.float32], cur: NDArray[np.float32], shift: tuple[float, float], *,
                  window: int, cache: dict | None = None, max_steps: int = 8, workers: int = 1
                  ) -> tuple[float, float] | None:
    """The displacement ``shift`` [px] of ``cur`` against ``prev`` refined on the pixels that still match.

    Parameters
    ----------
    prev, cur : ndarray of float32, shape (R, C)
        Gradient images (Eq. (2), paper 2).
    shift : (float, float)  [px]
        The block estimate ``(dy, dx)`` (features of ``cur`` at ``prev``'s position plus ``shift``).
    window : int  [px]
        Side ``T`` of the local-correlation window.
    cache : dict, optional
        The spectrum of ``prev`` kept between calls (key ``"F"``: ``scipy.fft.rfft2(prev)``; filled when
        missing).
    max_steps : int
        Newton steps at most (each is one pass over the spectra; it stops at a step below 1e-3 px).

    Returns
    -------
    (dy, dx) : (float, float)  [px] or None
        The refined displacement; None when nothing matches, the curvature at a step is not that of a
        maximum, or the refinement leaves the pixel around ``shift`` (the caller keeps its own estimate).
    """
    R, C = prev.shape
    d0y, d0x = float(shift[0]), float(shift[1])
    cache = {} if cache is None else cache
    if "F" not in cache:
        cache["F"] = scipy.fft.rfft2(prev, workers=workers)
    F = cache["F"]
    ky, kx, wts = _fixed(R, C)
    B = np.ascontiguousarray(cur, dtype=np.float32)
    border = min(int(np.ceil(max(abs(d0y), abs(d0x)))) + 2, min(R, C) // 2 - 1)
    # prev moved by the estimate, exactly (a bilinear interpolation smooths the texture: on the Si(7x7) lattice it
    # made pasted content look like the original and doubled the error)
    ey0 = np.exp(-2j * np.pi * ky * d0y).astype(np.complex64)  # shift theorem, rows
    ex0 = np.exp(-2j * np.pi * kx * d0x).astype(np.complex64)  # and columns
    # (fresh buffers: the allocator hands back memory just freed, still in the cache; buffers kept between frames
    # were colder and measured slower)
    A = scipy.fft.irfft2(ramp_product(F, ey0, ex0, np.empty(F.shape, dtype=np.complex64)), s=(R, C),
                         workers=workers, overwrite_x=True).astype(np.float32, copy=False)
    W = np.empty((2, R, C), dtype=np.float32)  # w B and w A
    if not match_weights(A, B, int(window), border, W) > 0.0:
        return None
    # c(d) = sum w B prev(. - d) from the spectrum of w B, and its twin with A for B, whose gradient at d0 gives dE/dd
    G = scipy.fft.rfft2(W, axes=(-2, -1), workers=workers)
    M = cross_moments(G, F, d0y, d0x, C, wts, np.empty((2, 6)))
    # dE/dd at d0 = 2 sum w A d(prev(. - d))/dd = 2 dc_A/dd: with B = A (the same image twice) the gradient of J
    # is then exactly 0 at d0; E's curvature (measured) changes nothing, so E is taken to first order about d0
    E0, hy, hx = M[1, 0], M[1, 1], M[1, 2]  # E(d0) = sum w A^2, and dE/dd / 2
    dy, dx = d0y, d0x
    m = M[0]
    GB = G[:1]
    for it in range(int(max_steps)):
        if it > 0:
            m = cross_moments(GB, F, dy, dx, C, wts, np.empty((1, 6)))[0]
        # the gain-compensated J (module docstring, step 2): the gradient of c^2 / E over 2 c / E, i.e.
        # c' - s E' / 2 with the gain s = c / E, and its curvature to first order (s moves with d)
        E = max(E0 + 2.0 * (hy * (dy - d0y) + hx * (dx - d0x)), 1e-3 * E0, 1e-30)
        gain = m[0] / E
        gy, gx = m[1] - gain * hy, m[2] - gain * hx
        h00 = m[3] + gain * hy * hy / E
        h01 = m[4] + gain * hy * hx / E
        h11 = m[5] + gain * hx * hx / E
        det = h00 * h11 - h01 * h01
        if not (h00 < 0 and det > 0):
            return None  # not the curvature of a maximum
        sy = -(h11 * gy - h01 * gx) / det  # Newton step -H^-1 g
        sx = -(h00 * gx - h01 * gy) / det
        big = max(abs(sy), abs(sx))
        if big > 0.5:
            sy, sx = sy * 0.5 / big, sx * 0.5 / big  # at most half a pixel per step
        dy, dx = dy + sy, dx + sx
        if big < 1e-3:
            break
    if not (abs(dy - d0y) <= 1.0 and abs(dx - d0x) <= 1.0):
        return None  # it left the block estimate's pixel: not trusted
    return float(dy), float(dx)
