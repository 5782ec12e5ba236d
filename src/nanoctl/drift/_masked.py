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

:func:`refine_rows` is the same refinement for the vertical gradient images, with a free z offset per scan
line eliminated (beyond the paper): it gives the y displacement of weakly matching pairs, which Eq. (2)'s
horizontal gradient carries only through the texture (``estimate._masked``).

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
.. [2] G. A. F. Seber and C. J. Wild, "Nonlinear Regression", Wiley (1989), Sec. 2.1 (the asymptotic
   covariance ``s^2 (F^T F)^-1`` of a least-squares estimate).
"""

from __future__ import annotations

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from nanoctl._jit import kernel

__all__ = ["cross_moments", "match_weights", "ramp_product", "refine_masked", "refine_rows"]


@kernel(numpy_errors=True)
def match_weights(A, cur, T, border, W):
    """Weights of the pixels that still match (module docstring, step 1); ``A`` is ``prev`` moved by the estimate.

    ``rho = 2 sum(A B) / (sum(A^2) + sum(B^2))`` over the ``T x T`` window about each pixel (rows and columns
    ``i - T // 2 .. i - T // 2 + T - 1``, clipped to the image; running sums), ``w = clip(rho, 0, 1)^2``, zero
    within ``border`` px of an edge and tapered linearly to full over the next ``T`` px (so that ``w`` has no
    step). Writes ``W[0] = w cur`` and ``W[1] = w A``; returns the sum of ``w``. With a third plane (``W`` of
    shape ``(3, R, C)``) it writes ``W[2] = w`` too (:func:`refine_rows`).
    """
    R, C = A.shape
    keep = W.shape[0] > 2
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
        if keep:  # its own loop: the one above stays free of the branch
            wy = W[2, y]
            for x in range(C):
                r = min(max(rho[x], 0.0), 1.0)
                wy[x] = np.float32(r * r * t * taper[x])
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


def _reference(prev: NDArray[np.float32], cache: dict | None, workers: int
               ) -> tuple[NDArray[np.complex64], NDArray[np.float64]]:
    """The reference's ``rfft2`` (kept in ``cache["F"]`` between calls) and the half spectrum's Hermitian weights."""
    cache = {} if cache is None else cache
    if "F" not in cache:
        cache["F"] = scipy.fft.rfft2(prev, workers=workers)
    return cache["F"], _fixed(*prev.shape)[2]


def _solve(W: NDArray[np.float32], F: NDArray[np.complex64], d0y: float, d0x: float, wts: NDArray[np.float64],
           max_steps: int, workers: int) -> tuple | None:
    """:func:`_maximise` on the spectra of the weighted images ``W`` (``W[0]`` for ``c``, ``W[1]`` for ``E``'s gradient);
    None when it declines or leaves the start's pixel (not trusted)."""
    G = scipy.fft.rfft2(W, axes=(-2, -1), workers=workers)
    r = _maximise(G, F, d0y, d0x, W.shape[-1], wts, max_steps)
    if r is None or not (abs(r[0] - d0y) <= 1.0 and abs(r[1] - d0x) <= 1.0):
        return None
    return r


def refine_masked(prev: NDArray[np.float32], cur: NDArray[np.float32], shift: tuple[float, float], *,
                  window: int, cache: dict | None = None, max_steps: int = 8, workers: int = 1,
                  stats: dict | None = None, information_below: float = 0.0) -> tuple[float, float] | None:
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
    stats : dict, optional
        Filled, when a displacement is returned, with ``"matched"``: the mean weight ``sum w / (R C)`` (about
        the fraction of the area that only moved).
    information_below : float
        With ``stats``, where ``"matched"`` is below this, also ``"information"``: the 2 x 2 Fisher information
        of the displacement [1/px^2] (:func:`_information`; one more pass over the image: the pairs above it
        pay nothing).

    Returns
    -------
    (dy, dx) : (float, float)  [px] or None
        The refined displacement; None when nothing matches, the curvature at a step is not that of a
        maximum, or the refinement leaves the pixel around ``shift`` (the caller keeps its own estimate).
    """
    R, C = prev.shape
    d0y, d0x = float(shift[0]), float(shift[1])
    F, wts = _reference(prev, cache, workers)
    B = np.ascontiguousarray(cur, dtype=np.float32)
    # prev moved by the estimate, exactly (a bilinear interpolation smooths the texture: on the Si(7x7) lattice it
    # made pasted content look like the original and doubled the error)
    A = _moved(F, d0y, d0x, R, C, workers)
    W = np.empty((2, R, C), dtype=np.float32)  # w B and w A
    total = match_weights(A, B, int(window), _border(d0y, d0x, R, C), W)
    if not total > 0.0:
        return None
    # c(d) = sum w B prev(. - d) from the spectrum of w B, and its twin with A for B, whose gradient at d0 gives dE/dd
    r = _solve(W, F, d0y, d0x, wts, max_steps, workers)
    if r is None:
        return None
    dy, dx, H, c, E = r
    if stats is not None:
        stats["matched"] = total / (R * C)
        if stats["matched"] < information_below:
            stats["information"] = _information(H, float(np.dot(W[0].ravel(), B.ravel())), c, E, R * C)
    return float(dy), float(dx)


def refine_rows(prev: NDArray[np.float32], cur: NDArray[np.float32], shift: tuple[float, float], *,
                window: int, scale: float = 1.0, cache: dict | None = None, max_steps: int = 8, workers: int = 1,
                stats: dict | None = None) -> tuple[float, float] | None:
    """:func:`refine_masked` blind to any offset that is constant along each row (beyond the paper).

    For the vertical gradient images (``h(y) - h(y - 1)``), which hold the scan lines' z offsets that Eq. (2),
    paper 2 cancels: each row ``r`` gets its own free offset ``delta_r`` in the weighted squared difference,

        J(d, s, delta) = sum_x w(x) (B(x) - s P_d(x) - delta_r(x))^2,     P_d = prev(. - d),

    and ``delta`` is eliminated (beyond the paper): ``delta_r`` is the weighted row mean, so ``J`` is that of
    ``B~ = B - mu_r(B)`` and ``P~ = P_d - mu_r(P_d)``, ``mu_r(f) = sum_(x in r) w f / W_r``, ``W_r = sum_(x in
    r) w``. A pattern constant along the rows stays so under any shift ``(dy, dx)`` (exact Fourier shift), so
    the reference's own line offsets, the current frame's and any row-mean removal drop out exactly. Then, as
    in :func:`refine_masked` with its gain ``s`` free, the displacement maximises ``c~(d)^2 / E~(d)`` with

        c~(d) = sum_x w B~ P_d              (the centring of P drops out: sum_(x in r) w B~ = 0),
        E~(d) = sum_x w P_d^2 - sum_r (sum_(x in r) w P_d)^2 / W_r,

    ``c~`` from the spectrum of ``w B~`` (:func:`cross_moments`), ``E~`` to first order about the start ``d0``:
    ``E~(d0) = sum w A~^2`` and ``dE~/dd = 2 sum w A~ dP_d/dd`` (``A = P_d0``, ``A~ = A - mu_r(A)``; the row
    sums' own derivatives enter as ``2 sum_r S_r S_r' / W_r = 2 sum w mu_r(A) dP/dd``), i.e. twice the
    derivative of the correlation of ``w A~`` with ``prev``, from its spectrum the same way (no extra
    transform). With ``B = A`` (the same image twice) the gradient is then exactly 0 at ``d0``.

    The weights are those of :func:`refine_masked` (step 1), on ``A`` and ``B`` with each row's plain mean
    removed (that removes any row offset exactly too; the rows' content means it also removes only perturb the
    weights), ``A`` multiplied by ``scale`` first.

    Parameters
    ----------
    prev, cur : ndarray of float32, shape (R, C)
        Vertical gradient images (Sec. III.A, paper 2), any per-row offsets in either.
    shift : (float, float)  [px]
        The start ``(dy, dx)``.
    window : int  [px]
        Side ``T`` of the local-correlation window of the weights.
    scale : float
        ``prev``'s scale over ``cur``'s (the ratio of their RMS before a unit-RMS scaling): content that only
        moved then has the same amplitude in both, which the local correlation compares. Where 70 % of a frame
        was rewritten with pasted pieces, the steps at their borders made a manipulated frame's gradient RMS 3.5-4.4
        times that of the unmanipulated frame 0 (Si(7x7), docs/drift.md).
    cache, max_steps, workers
        As in :func:`refine_masked`.
    stats : dict, optional
        Filled, when a displacement is returned, with ``"information"`` (:func:`_information`).

    Returns
    -------
    (dy, dx) : (float, float)  [px] or None
        As :func:`refine_masked`.
    """
    R, C = prev.shape
    d0y, d0x = float(shift[0]), float(shift[1])
    F, wts = _reference(prev, cache, workers)
    A = _moved(F, d0y, d0x, R, C, workers).astype(np.float64)
    B = np.asarray(cur, dtype=np.float64)
    Ac = ((A - A.mean(axis=1, keepdims=True)) * scale).astype(np.float32)
    Bc = (B - B.mean(axis=1, keepdims=True)).astype(np.float32)
    W3 = np.empty((3, R, C), dtype=np.float32)
    if not match_weights(Ac, Bc, int(window), _border(d0y, d0x, R, C), W3) > 0.0:
        return None
    w = W3[2].astype(np.float64)
    Wr = w.sum(axis=1, keepdims=True)  # W_r
    inv = np.divide(1.0, Wr, out=np.zeros_like(Wr), where=Wr > 0)  # rows without weight: nothing to fit
    Bt = B - (w * B).sum(axis=1, keepdims=True) * inv  # B~ = B - mu_r(B)
    At = A - (w * A).sum(axis=1, keepdims=True) * inv  # A~ = A - mu_r(A)
    W = np.empty((2, R, C), dtype=np.float32)
    np.multiply(w, Bt, out=W[0], casting="same_kind")  # w B~: c~(d)
    np.multiply(w, At, out=W[1], casting="same_kind")  # w A~: E~(d0) and its gradient
    r = _solve(W, F, d0y, d0x, wts, max_steps, workers)
    if r is None:
        return None
    dy, dx, H, c, E = r
    if stats is not None:
        stats["information"] = _information(H, float(np.sum(w * Bt * Bt)), c, E, R * C)
    return float(dy), float(dx)


def _border(d0y: float, d0x: float, R: int, C: int) -> int:
    """Rows and columns [px] at each edge without weight: where the periodic shift by ``d0`` wraps content."""
    return min(int(np.ceil(max(abs(d0y), abs(d0x)))) + 2, min(R, C) // 2 - 1)


def _moved(F: NDArray[np.complex64], dy: float, dx: float, R: int, C: int, workers: int) -> NDArray[np.float32]:
    """The image of half spectrum ``F`` moved by ``(dy, dx)`` [px], exactly (shift theorem)."""
    ky, kx, _ = _fixed(R, C)
    ey0 = np.exp(-2j * np.pi * ky * dy).astype(np.complex64)  # shift theorem, rows
    ex0 = np.exp(-2j * np.pi * kx * dx).astype(np.complex64)  # and columns
    # (fresh buffers: the allocator hands back memory just freed, still in the cache; buffers kept between frames
    # were colder and measured slower)
    return scipy.fft.irfft2(ramp_product(F, ey0, ex0, np.empty(F.shape, dtype=np.complex64)), s=(R, C),
                            workers=workers, overwrite_x=True).astype(np.float32, copy=False)


def _maximise(G: NDArray[np.complex64], F: NDArray[np.complex64], d0y: float, d0x: float, C: int,
              wts: NDArray[np.float64], max_steps: int):
    """Newton steps to the maximum of ``c(d)^2 / E(d)`` from ``d0`` (module docstring, step 2).

    ``G[0]`` is the spectrum of the weighted current image (``c(d)``), ``G[1]`` that of the weighted moved
    reference (``E(d0)`` and ``dE/dd / 2`` at ``d0``: its correlation with ``prev`` and that one's gradient).
    Returns ``(dy, dx, H, c, E)`` at the last step (``H`` the 2 x 2 curvature of ``c^2 / (2 E)`` there, over
    ``c / E``), or None where the curvature is not that of a maximum.
    """
    M = cross_moments(G, F, d0y, d0x, C, wts, np.empty((2, 6)))
    # dE/dd at d0 = 2 sum w A d(prev(. - d))/dd = 2 dc_A/dd: with B = A (the same image twice) the gradient of J
    # is then exactly 0 at d0; E's curvature (measured) changes nothing, so E is taken to first order about d0
    E0, hy, hx = M[1, 0], M[1, 1], M[1, 2]  # E(d0) = sum w A^2, and dE/dd / 2
    dy, dx = d0y, d0x
    m = M[0]
    GB = G[:1]
    E = E0
    h00 = h01 = h11 = 0.0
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
    return dy, dx, np.array([[h00, h01], [h01, h11]]), float(m[0]), float(E)


def _information(H: NDArray[np.float64], bb: float, c: float, E: float, N: int) -> NDArray[np.float64]:
    """The Fisher information [1/px^2] of the displacement (beyond the paper).

    The residual ``J_min(d) = sum w B^2 - c^2 / E`` has the curvature ``-2 s H`` (``H`` of :func:`_maximise`,
    the gain ``s = c / E``); the weighted least-squares covariance ``s2 (sum w g g^T)^-1`` [2]_ is then
    ``s2 (-s H)^-1``, with ``s2`` the residual variance per pixel ``J_min / N`` (``bb = sum w B^2``), floored
    at 1e-4 of the matched energy (float32 spectra: a clean pair's residual is rounding). Returns its inverse.
    """
    j_min = max(bb - c * c / E, 1e-4 * bb, 1e-30)
    return -(c / E) * H / (j_min / N)  # [2], Sec. 2.1
