"""Cross-power spectra of block pairs: Eq. (8), paper 2 written once, whitened (Eq. (9)) or summed raw.

``G_{k+1} G_k^*`` (Eq. (8), paper 2) is :func:`conj_product`; every kernel here calls it:

- :func:`cross_power`: the normalised cross-power ``Phi``, Eq. (9), paper 2 (whole images, reference use);
- :func:`whiten`: the same for a batch of blocks, plus each block's mean cross-power magnitude;
- :func:`accumulate_cross`: the raw cross-power of selected blocks, each scaled to unit mean magnitude and
  re-phased by its window offset, summed (the sub-pixel step).
"""

from __future__ import annotations

import numpy as np

from nanoctl._jit import kernel

__all__ = ["conj_product", "cross_power", "whiten", "accumulate_cross"]


@kernel(inline=True)
def conj_product(ar, ai, br, bi):
    """``(br + i bi) (ar - i ai)`` as ``(re, im)``: the cross-power ``G_{k+1} G_k^*`` of Eq. (8), paper 2."""
    return br * ar + bi * ai, bi * ar - br * ai  # Eq. (8), paper 2


@kernel
def cross_power(Fa, Fb, out):
    """Normalised cross-power spectrum ``Phi = Fb conj(Fa) / |Fb conj(Fa)|`` (0 where it vanishes), Eq. (9), paper 2."""
    nb, ny, nx = Fa.shape
    for b in range(nb):
        for i in range(ny):
            for j in range(nx):
                fa = Fa[b, i, j]
                fb = Fb[b, i, j]
                re, im = conj_product(fa.real, fa.imag, fb.real, fb.imag)
                a = np.sqrt(re * re + im * im)
                if a > 1e-30:
                    out[b, i, j] = complex(re / a, im / a)  # Eq. (9), paper 2
                else:
                    out[b, i, j] = 0.0
    return out


@kernel
def whiten(Fa, Fb, white, mag):
    """``white = Fb conj(Fa) / |Fb conj(Fa)|`` (Eqs. (8)-(9), paper 2) and ``mag[b]``, the mean of ``|Fb conj(Fa)|``.

    Complex arrays as float32 views (interleaved real and imaginary parts: contiguous loads and stores, the loop
    vectorises; measured 25 % faster than complex elements). ``Fa`` and ``Fb`` are left intact (the raw
    cross-power of the blocks kept after rejection is formed again from them by :func:`accumulate_cross`, so it
    is never stored for all blocks).
    """
    nb, ny, n2 = Fa.shape
    nx = n2 // 2
    acc = np.empty(nx)
    for b in range(nb):
        acc[:] = 0.0
        for i in range(ny):
            fa = Fa[b, i]
            fb = Fb[b, i]
            wr = white[b, i]
            for j in range(nx):
                re, im = conj_product(fa[2 * j], fa[2 * j + 1], fb[2 * j], fb[2 * j + 1])  # Eq. (8), paper 2
                m2 = re * re + im * im
                a = np.sqrt(m2)
                ok = m2 > np.float32(1e-30)
                # the divisor is never 0, so the compiled loop needs no division-by-zero check and vectorises
                inv = np.float32(1.0) / (a if ok else np.float32(1.0))
                inv = inv if ok else np.float32(0.0)
                wr[2 * j] = re * inv  # Eq. (9), paper 2
                wr[2 * j + 1] = im * inv
                acc[j] += np.float64(a if ok else np.float32(0.0))  # column sums: independent adds
        s = 0.0
        for j in range(nx):
            s += acc[j]
        mag[b] = s / (ny * nx)
    return white


@kernel
def accumulate_cross(Fa, ia, Fb, ib, mag, oy, ox, Bx, total):
    """``total += sum_n Fb[ib_n] conj(Fa[ia_n]) / mag_n * exp(-2 pi i (k_y o_y / B_y + k_x o_x / B_x))``.

    Consecutive blocks with the same offset are summed first and re-phased once (the ramp factors out of their sum).

    The raw cross-power (Eq. (8), paper 2) of each selected block, scaled to unit mean magnitude (``mag_n``;
    computed here when negative) and re-phased from its window-local shift to the frame displacement by its
    window offset ``(oy_n, ox_n)``, summed in the half-spectrum (rfft) layout of ``B_y x B_x`` blocks
    (``total`` has shape ``(B_y, B_x // 2 + 1)``).
    """
    ny, nx = total.shape
    By = ny
    rx = np.empty(nx, dtype=np.complex128)
    ey = np.empty(ny // 2 + 1, dtype=np.complex128)
    macc = np.empty(nx)
    # sum of the scaled cross-powers of a run of blocks with the same offset, and one block's cross-power:
    # real and imaginary parts in separate arrays (contiguous loads and stores, the loops vectorise)
    gr = np.zeros((ny, nx))
    gi = np.zeros((ny, nx))
    N = ia.shape[0]
    for n in range(N):
        A = Fa[ia[n]]
        B = Fb[ib[n]]
        m = mag[n]
        if m < 0.0:
            # first pass: the column sums of the cross-power's magnitude; the second pass below forms the same
            # products again (cheaper than storing and re-reading them)
            macc[:] = 0.0
            for i in range(ny):
                a = A[i]
                bb = B[i]
                for j in range(nx):
                    zr, zim = conj_product(a[j].real, a[j].imag, bb[j].real, bb[j].imag)  # Eq. (8), float32
                    macc[j] += np.float64(np.sqrt(zr * zr + zim * zim))  # |G_{k+1} G_k^*|
            s = 0.0
            for j in range(nx):
                s += macc[j]
            m = s / (ny * nx)
        if m > 0.0:
            w = 1.0 / m
            for i in range(ny):
                a = A[i]
                bb = B[i]
                tr = gr[i]
                ti = gi[i]
                for j in range(nx):
                    zr, zim = conj_product(a[j].real, a[j].imag, bb[j].real, bb[j].imag)  # Eq. (8), float32
                    tr[j] += w * np.float64(zr)
                    ti[j] += w * np.float64(zim)
        if n + 1 < N and oy[n + 1] == oy[n] and ox[n + 1] == ox[n]:
            continue  # the next block has the same ramp: the run goes on
        if oy[n] == 0.0 and ox[n] == 0.0:
            # no offset: the ramp is 1 (the same sums as multiplying by it)
            for i in range(ny):
                tr = gr[i]
                ti = gi[i]
                tt = total[i]
                for j in range(nx):
                    tt[j] += complex(tr[j], ti[j])
                    tr[j] = 0.0
                    ti[j] = 0.0
            continue
        # end of a run: re-phase its sum once, exp(-2 pi i k o / B) = step^k by recurrence (one complex exp
        # per run and axis)
        step = np.exp(-2j * np.pi * ox[n] / Bx)
        rx[0] = 1.0
        for j in range(1, nx):
            rx[j] = rx[j - 1] * step
        step = np.exp(-2j * np.pi * oy[n] / By)
        ey[0] = 1.0
        for i in range(1, ey.shape[0]):
            ey[i] = ey[i - 1] * step
        for i in range(ny):
            ry = ey[i] if i < (ny + 1) // 2 else np.conj(ey[ny - i])  # k_y = i or i - B_y
            tr = gr[i]
            ti = gi[i]
            tt = total[i]
            for j in range(nx):
                tt[j] += complex(tr[j], ti[j]) * (ry * rx[j])
                tr[j] = 0.0
                ti[j] = 0.0
    return total
