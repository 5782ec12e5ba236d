"""The masked sub-pixel refinement (``nanoctl.drift._masked``) and the block set that starts it."""

import numpy as np
import pytest
from scipy.ndimage import fourier_shift

from nanoctl._jit import pure
from nanoctl.drift import _masked
from nanoctl.drift.estimate import EstimatorParams, _fused, _thinned, min_inliers, prepare
from nanoctl.errors import InputError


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


def _vertical_pair(rng, truth, offsets):
    # heights of a band-limited texture and their exact Fourier shift, as vertical gradients h(y) - h(y - 1); with
    # ``offsets`` each frame gets its own z offset per scan line (row), as an AFM's line-to-line jumps
    h = _texture(rng).astype(np.float64)
    h2 = np.fft.ifft2(fourier_shift(np.fft.fft2(h), truth)).real
    if offsets:
        h = h + 0.5 * rng.standard_normal((h.shape[0], 1))
        h2 = h2 + 0.5 * rng.standard_normal((h.shape[0], 1))

    def vg(x):
        g = np.zeros_like(x)
        g[1:] = x[1:] - x[:-1]
        return g.astype(np.float32)
    return vg(h), vg(h2)


def test_refine_rows_blind_to_scan_line_offsets():
    truth = (0.3, -0.7)
    start = (truth[0] + 0.2, truth[1] - 0.15)
    clean = _vertical_pair(np.random.default_rng(1), truth, offsets=False)
    lined = _vertical_pair(np.random.default_rng(1), truth, offsets=True)  # the same texture, with line offsets
    r0 = _masked.refine_rows(*clean, start, window=16)
    r1 = _masked.refine_rows(*lined, start, window=16)
    # recovered from 0.2 px off (the energy term frozen at the start: measured 1.1e-4 px), and the offsets, half
    # the texture's RMS, change it by float32 rounding only (measured 1e-9 px)
    np.testing.assert_allclose(r0, truth, atol=1e-3)
    np.testing.assert_allclose(r1, r0, atol=1e-6)
    # the plain masked refinement on the same images is pulled by them (measured -0.22 px in y)
    assert abs(_masked.refine_masked(*lined, start, window=16)[0] - truth[0]) > 0.05


def test_refine_rows_same_image_twice_gives_exactly_zero():
    # (the moved reference is the float32 round trip irfft2(rfft2(prev)): measured 9e-9 px)
    va, _ = _vertical_pair(np.random.default_rng(2), (0.0, 0.0), offsets=True)
    np.testing.assert_allclose(_masked.refine_rows(va, va, (0.0, 0.0), window=16), (0.0, 0.0), atol=1e-7)
    # with a ramp of row offsets added to one copy: absorbed but for float32 rounding of values up to 285 (3e-7 px)
    ramp = va + np.float32(3.0) * np.arange(va.shape[0], dtype=np.float32)[:, None]
    np.testing.assert_allclose(_masked.refine_rows(va, ramp, (0.0, 0.0), window=16), (0.0, 0.0), atol=1e-5)


def test_match_weights_writes_the_weights_themselves():
    rng = np.random.default_rng(3)
    A = _texture(rng)
    B = (A + 0.5 * _texture(rng)).astype(np.float32)
    W2, W3 = np.empty((2,) + A.shape, np.float32), np.empty((3,) + A.shape, np.float32)
    total = _masked.match_weights(A, B, 16, 3, W2)
    assert _masked.match_weights(A, B, 16, 3, W3) == total
    np.testing.assert_array_equal(W3[:2], W2)  # the third plane changes nothing else
    np.testing.assert_allclose(W3[2] * B, W2[0], rtol=1e-6, atol=1e-7)  # W[0] = w cur
    np.testing.assert_allclose(W3[2].sum(dtype=np.float64), total, rtol=1e-5)
    assert W3[2, :3].max() == 0 and W3[2].min() >= 0 and W3[2].max() <= 1


def test_fused_combines_y_by_variance_keeps_x():
    # y: variances 0.01^2 and 0.02^2 -> weights 4 : 1, (4 * 0.10 + 1 * 0.20) / 5 = 0.12; x from the first
    ih = np.linalg.inv(np.diag([0.01 ** 2, 0.001 ** 2]))
    iv = np.linalg.inv(np.diag([0.02 ** 2, 0.0001 ** 2]))  # however precise its x, it is not used
    np.testing.assert_allclose(_fused((0.10, -0.5), ih, (0.20, -0.9), iv), (0.12, -0.5), rtol=1e-12)
    # correlated x and y: the y variance is the inverse's entry, I_xx / det (here 2 / (2 * 3 - 1) = 0.4)
    ic = np.array([[3.0, 1.0], [1.0, 2.0]])
    np.testing.assert_allclose(np.linalg.inv(ic)[0, 0], 0.4)
    np.testing.assert_allclose(_fused((0.0, 0.0), ic, (1.0, 5.0), np.diag([1 / 0.4, 1.0])), (0.5, 0.0), rtol=1e-12)
    # an information matrix that is singular or not positive definite: the horizontal result, no error
    assert _fused((0.1, -0.5), np.zeros((2, 2)), (0.2, -0.9), iv) == (0.1, -0.5)
    assert _fused((0.1, -0.5), ih, (0.2, -0.9), np.array([[1.0, 2.0], [2.0, 1.0]])) == (0.1, -0.5)


def test_rms_ratio_of_a_frame_without_vertical_texture():
    from nanoctl.drift.estimate import _rms_ratio

    assert _rms_ratio(2.0, 0.5) == 4.0
    assert _rms_ratio(2.0, 0.0) == 1.0  # no division by zero: the refinement finds nothing to match there


def test_vertical_below_is_validated():
    with pytest.raises(InputError, match="vertical_below must be in"):
        EstimatorParams(vertical_below=1.5)
