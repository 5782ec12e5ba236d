"""The masked sub-pixel refinement (``nanoctl.drift._masked``) and the block set that starts it."""

import numpy as np
import pytest
from scipy.ndimage import fourier_shift

from nanoctl._jit import pure
from nanoctl.drift import _masked
from nanoctl.drift.estimate import EstimatorParams, _thinned, min_inliers, prepare


def _full_spectrum_moments(g, f, d):
    """c, dc/dd and d2c/dd2 of c(d) = sum_k G(k) conj(F(k)) exp(2 pi i k.d) / N over the FULL 2-D spectrum (numpy, complex128)."""
    R, C = g.shape
    S = np.fft.fft2(g) * np.conj(np.fft.fft2(f))
    ky = np.fft.fftfreq(R)[:, None]
    kx = np.fft.fftfreq(C)[None, :]
    e = S * np.exp(2j * np.pi * (ky * d[0] + kx * d[1])) / (R * C)
    a, b = 2j * np.pi * ky, 2j * np.pi * kx
    return np.array([np.sum(e), np.sum(e * a), np.sum(e * b), np.sum(e * a * a), np.sum(e * a * b),
                     np.sum(e * b * b)]).real


@pytest.mark.parametrize("shape", [(12, 10), (11, 9)], ids=["even", "odd"])
def test_cross_moments_match_full_spectrum_and_pure_twin(shape):
    # the half-spectrum kernel (Hermitian weights, rfft layout, on-the-fly cross-power) against the plain sum over the
    # full spectrum, for even and odd sizes (a Nyquist column or none)
    rng = np.random.default_rng(0)
    R, C = shape
    # no content at the Nyquist row or column (even sizes): there the sampled images do not fix the interpolant's
    # sign of k, so the full-spectrum sum and the half-spectrum one may differ by convention only
    keep = (np.abs(np.fft.fftfreq(R))[:, None] < 0.5) & (np.abs(np.fft.fftfreq(C))[None, :] < 0.5)
    g = np.fft.ifft2(np.fft.fft2(rng.standard_normal((2, R, C))) * keep).real.astype(np.float32)
    f = np.fft.ifft2(np.fft.fft2(rng.standard_normal((R, C))) * keep).real.astype(np.float32)
    G = np.fft.rfft2(g).astype(np.complex64)
    F = np.fft.rfft2(f).astype(np.complex64)
    wts = _masked._fixed(R, C)[2]
    d = (0.37, -1.21)
    want = np.stack([_full_spectrum_moments(g[n].astype(np.float64), f.astype(np.float64), d) for n in range(2)])
    for fn in (_masked.cross_moments, pure(_masked.cross_moments)):
        got = fn(G, F, d[0], d[1], C, wts, np.empty((2, 6)))
        # complex64 spectra (float32 rounding of G and F, ~1e-7 relative) summed in float64
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5 * np.abs(want).max())
    # and the first derivative is that of the correlation itself: a central difference of c(d) in y
    h = 1e-4

    def c(dd):
        S = np.fft.fft2(g[0].astype(np.float64)) * np.conj(np.fft.fft2(f.astype(np.float64)))
        ky = np.fft.fftfreq(R)[:, None]
        kx = np.fft.fftfreq(C)[None, :]
        return (np.sum(S * np.exp(2j * np.pi * (ky * dd[0] + kx * dd[1]))) / (R * C)).real

    fd = (c((d[0] + h, d[1])) - c((d[0] - h, d[1]))) / (2 * h)
    np.testing.assert_allclose(want[0, 1], fd, rtol=1e-6)
    np.testing.assert_allclose(want[0, 0], c(d), rtol=1e-9)


def _texture(rng, shape=(96, 128)):
    # band-limited random texture (a smoothed gradient-like image), unit RMS
    F = np.fft.fft2(rng.standard_normal(shape)) * np.exp(-np.add.outer(np.fft.fftfreq(shape[0]) ** 2,
                                                                         np.fft.fftfreq(shape[1]) ** 2) / 0.02)
    img = np.fft.ifft2(F).real
    return (img / img.std()).astype(np.float32)


def test_refine_masked_recovers_exact_shift():
    rng = np.random.default_rng(1)
    prev = _texture(rng)
    truth = (0.3, -0.7)
    cur = np.fft.ifft2(fourier_shift(np.fft.fft2(prev), truth)).real.astype(np.float32)
    # started at the truth: the gradient of J is exactly 0 there (the same image twice), so it stays
    r = _masked.refine_masked(prev, cur, truth, window=16)
    np.testing.assert_allclose(r, truth, atol=1e-6)  # float32 images: measured 1e-8 px
    # started 0.1 px off: the energy term frozen at the start leaves a small bias (measured 1.7e-4 px)
    r = _masked.refine_masked(prev, cur, (truth[0] + 0.1, truth[1] - 0.08), window=16, cache={})
    np.testing.assert_allclose(r, truth, atol=1e-3)
    # nothing that matches (the negative image: rho = -1 everywhere, no weight): declines
    assert _masked.refine_masked(prev, -cur, truth, window=16) is None


def test_thinned_set_filled_to_the_inlier_rule():
    lay, p = prepare((512, 512), EstimatorParams())
    need = min_inliers(lay.n_blocks, p)
    assert lay.n_blocks == 64 and need == 16
    even = ((lay.core_r0 // 64) % 2 == 0) & ((lay.core_c0 // 64) % 2 == 0)
    inl = np.ones(64, dtype=bool)
    np.testing.assert_array_equal(_thinned(inl, lay, need), even)  # every other row and column: 16 blocks
    # one of those 16 is an outlier: 15 of them plus one diagonal neighbour (odd row, odd column), not all 63
    inl[np.nonzero(even)[0][5]] = False
    sub = _thinned(inl, lay, need)
    odd = ((lay.core_r0 // 64) % 2 == 1) & ((lay.core_c0 // 64) % 2 == 1)
    assert sub.sum() == 16 and (sub & even).sum() == 15 and (sub & odd).sum() == 1 and not (sub & ~inl).any()
    # fewer than 32 inliers: all of them
    few = np.zeros(64, dtype=bool)
    few[:31] = True
    np.testing.assert_array_equal(_thinned(few, lay, need), few)
