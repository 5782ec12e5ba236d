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
   (the inverse DFT at one point and its first and second derivatives: two vector-matrix-vector
   products per Newton step, no grid), ``E`` to first order about ``d0``, its gradient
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
content gives) and the weight ``rho``. Newton steps on ``J`` use its exact curvature; a Gauss-Newton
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

__all__ = ["match_weights", "ramp_product", "refine_masked", "times_conj"]


@kernel(numpy_errors=True)
def match_weights(A, cur, T, border, wB, wA):
    """Weights of the pixels that still match (module docstring, step 1); ``A`` is ``prev`` moved by the estimate.

    ``rho = 2 sum(A B) / (sum(A^2) + sum(B^2))`` over the ``T x T`` window about each pixel (rows and columns
    ``i - T // 2 .. i - T // 2 + T - 1``, clipped to the image; running sums), ``w = clip(rho, 0, 1)^2``, zero
    within ``border`` px of an edge and tapered linearly to full over the next ``T`` px (so that ``w`` has no
    step). Writes ``wB = w cur`` and ``wA = w A``; returns the sum of ``w``.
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
    wB[:] = 0.0
    wA[:] = 0.0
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
def times_conj(G, F):
    """``G *= conj(F)`` in place: the cross-power of Eq. (8), paper 2 on whole images."""
    ny, nx = G.shape
    for i in range(ny):
        for j in range(nx):
            f = F[i, j]
            G[i, j] = G[i, j] * complex(f.real, -f.imag)  # Eq. (8), paper 2
    return G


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
        Newton steps at most (each is two small matrix products; it stops at a step below 1e-3 px).

    Returns
    -------
    (dy, dx) : (float, float)  [px] or None
        The refined displacement; None when nothing matches, the curvature at a step is not that of a
        maximum, or the refinement leaves the pixel around ``shift`` (the caller keeps its own estimate).
    """
    R, C = prev.shape
    d0 = np.array([float(shift[0]), float(shift[1])])
    cache = {} if cache is None else cache
    if "F" not in cache:
        cache["F"] = scipy.fft.rfft2(prev, workers=workers)
    B = np.ascontiguousarray(cur, dtype=np.float32)
    border = min(int(np.ceil(np.abs(d0).max())) + 2, min(R, C) // 2 - 1)
    F = cache["F"]
    # prev moved by the estimate, exactly (a bilinear interpolation smooths the texture: on the Si(7x7) lattice it
    # made pasted content look like the original and doubled the error)
    ey0 = np.exp(-2j * np.pi * np.fft.fftfreq(R) * d0[0]).astype(np.complex64)  # shift theorem, rows
    ex0 = np.exp(-2j * np.pi * np.fft.rfftfreq(C) * d0[1]).astype(np.complex64)  # and columns
    A = scipy.fft.irfft2(ramp_product(F, ey0, ex0, np.empty(F.shape, dtype=np.complex64)), s=(R, C),
                         workers=workers).astype(np.float32, copy=False)
    wB, wA = np.empty((R, C), dtype=np.float32), np.empty((R, C), dtype=np.float32)
    if not match_weights(A, B, int(window), border, wB, wA) > 0.0:
        return None
    SB = times_conj(scipy.fft.rfft2(wB, workers=workers), F)  # c(d) = sum w B prev(. - d)
    SA = times_conj(scipy.fft.rfft2(wA, workers=workers), F)  # its twin with A for B: dE/dd at d0
    fy = 2j * np.pi * np.fft.fftfreq(R)  # d/dd_y of exp(2 pi i k_y d_y / R)
    kx = np.arange(C // 2 + 1)
    fx = 2j * np.pi * kx / C
    wts = np.full(kx.size, 2.0)  # Hermitian weights of the half spectrum: columns 0 and C/2 (even C) once
    wts[0] = 1.0
    if C % 2 == 0:
        wts[-1] = 1.0

    def derivatives(S, d):
        """The inverse DFT of ``S`` at ``d`` and its derivatives: ``M[i, j] = d^(i + j) / dd_y^i dd_x^j``."""
        ey = np.exp(fy * d[0])
        ex = wts * np.exp(fx * d[1])
        Y = np.stack([ey, ey * fy, ey * fy * fy]).astype(np.complex64)
        X = np.stack([ex, ex * fx, ex * fx * fx], axis=1).astype(np.complex64)
        return (Y @ S @ X).real.astype(np.float64) / (R * C)

    # dE/dd at d0 = 2 sum w A d(prev(. - d))/dd = 2 dc_A/dd: with B = A (the same image twice) the gradient of J
    # is then exactly 0 at d0; E's curvature (measured) changes nothing, so E is taken to first order about d0
    MA = derivatives(SA, d0)
    half_gE = np.array([MA[1, 0], MA[0, 1]])
    E0 = float(MA[0, 0])  # E(d0) = sum w A^2
    d = d0.copy()
    for _ in range(int(max_steps)):
        M = derivatives(SB, d)
        H = np.array([[M[2, 0], M[1, 1]], [M[1, 1], M[0, 2]]])
        # the gain-compensated J (module docstring, step 2): the gradient of c^2 / E over 2 c / E, i.e.
        # c' - s E' / 2 with the gain s = c / E, and its curvature to first order (s moves with d)
        E = max(E0 + 2.0 * float(half_gE @ (d - d0)), 1e-3 * E0, 1e-30)
        gain = float(M[0, 0]) / E
        g = np.array([M[1, 0], M[0, 1]]) - gain * half_gE
        H = H + gain * np.outer(half_gE, half_gE) / E
        if not (H[0, 0] < 0 and np.linalg.det(H) > 0):
            return None  # not the curvature of a maximum
        step = -np.linalg.solve(H, g)
        big = float(np.abs(step).max())
        if big > 0.5:
            step *= 0.5 / big  # at most half a pixel per step
        d = d + step
        if big < 1e-3:
            break
    if not np.all(np.abs(d - d0) <= 1.0):
        return None  # it left the block estimate's pixel: not trusted
    return float(d[0]), float(d[1])
