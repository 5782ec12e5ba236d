"""The block stage's whitening, local surfaces and the gradient's finiteness flag against plain numpy references."""

import numpy as np
import pytest

from nanoctl._jit import pure
from nanoctl.drift import _cross_power, _motion
from nanoctl.drift.estimate import EstimatorParams, _gradient, estimate_sequence
from nanoctl.drift.gradient import gradient_image, unit_gradient
from nanoctl.errors import InputError


def _spectra(rng, shape):
    return (rng.normal(size=shape) + 1j * rng.normal(size=shape)).astype(np.complex64)


def test_whiten_on_float_views_matches_numpy_and_pure_twin():
    rng = np.random.default_rng(0)
    Fa, Fb = _spectra(rng, (3, 16, 9)), _spectra(rng, (3, 16, 9))
    Fa[1, 2, 3] = 0.0  # a vanishing cross-power: 0 there, and nothing added to the magnitude
    cross = Fb.astype(np.complex128) * np.conj(Fa.astype(np.complex128))  # Eq. (8), paper 2
    a = np.abs(cross)
    want = np.where(a > 0, cross / np.where(a > 0, a, 1.0), 0.0)  # Eq. (9), paper 2
    for f in (_cross_power.whiten, pure(_cross_power.whiten)):
        white, mag = np.empty_like(Fa), np.empty(3)
        f(Fa.view(np.float32), Fb.view(np.float32), white.view(np.float32), mag)
        np.testing.assert_allclose(white, want, atol=2e-6)
        np.testing.assert_allclose(mag, a.mean(axis=(1, 2)), rtol=1e-6)
        assert white[1, 2, 3] == 0


def test_local_surfaces_with_clipped_windows_match_irfft2():
    # blocks of one batch with different centres (windows clipped at the image edge): the ramp re-phasing gives the
    # same surface values as the whole inverse transform (Eq. (11), paper 2) sampled on each block's own grid
    rng = np.random.default_rng(1)
    By, Bx, radius = 32, 24, 3
    white = _spectra(rng, (5, By, Bx // 2 + 1))
    centres = np.array([[1, -2], [1, -2], [1, -2], [4, 0], [-3, -2]], dtype=np.int64)
    full = np.fft.irfft2(white.astype(np.complex128), s=(By, Bx))  # (5, By, Bx)
    g = np.arange(-radius, radius + 1)
    want = np.stack([full[b][np.ix_((centres[b, 0] + g) % By, (centres[b, 1] + g) % Bx)] for b in range(5)])
    out = np.empty((5, 2 * radius + 1, 2 * radius + 1))
    _motion._local_surfaces(white.copy(), centres, radius, Bx, out)
    np.testing.assert_allclose(out, want, atol=2e-7 * np.abs(want).max() * By * Bx / 8)
    # the peak of a block whose surface is a delta lands where it was put, whatever its batch's middle centre
    d = np.zeros((5, By, Bx))
    for b in range(5):
        d[b, (centres[b, 0] + 1) % By, (centres[b, 1] - 2) % Bx] = 1.0
    out2 = np.empty_like(out)
    _motion._local_surfaces(np.fft.rfft2(d).astype(np.complex64), centres, radius, Bx, out2)
    assert all(np.unravel_index(out2[b].argmax(), out2[b].shape) == (radius + 1, radius - 2) for b in range(5))


@pytest.mark.parametrize("vertical", [False, True])
def test_unit_gradient_rms_flags_every_non_finite_pixel(vertical):
    rng = np.random.default_rng(2)
    h = rng.normal(size=(9, 11))
    rms = np.empty(1)
    g = unit_gradient(h, vertical, np.empty(h.shape, np.float32), rms)
    ref = gradient_image(h, "vertical" if vertical else "horizontal", dtype=np.float64)
    assert rms[0] == pytest.approx(np.sqrt(np.mean(ref**2)), rel=1e-12)
    np.testing.assert_allclose(g, ref / rms[0], rtol=1e-6)
    for pos in [(0, 0), (8, 10), (4, 0), (0, 5)]:  # corners and edges too: every pixel enters a difference
        for bad in (np.nan, np.inf, -np.inf):
            hb = h.copy()
            hb[pos] = bad
            unit_gradient(hb, vertical, np.empty(h.shape, np.float32), rms)
            assert not np.isfinite(rms[0]), (pos, bad)


def test_non_finite_frame_refused_by_name_and_huge_finite_frame_measured():
    rng = np.random.default_rng(3)
    frames = rng.normal(size=(3, 32, 32))
    frames[2, 5, 0] = np.nan
    with pytest.raises(InputError, match=r"^scan\.npy: frame 2 contains NaN or inf values\.$"):
        estimate_sequence(frames, where="scan.npy")
    # squares that overflow give an inf RMS for a finite frame: the frame itself is then checked, and passes
    big = rng.normal(size=(32, 32)) * 1e200
    _, rms = _gradient(big, EstimatorParams())
    assert not np.isfinite(rms)
    from nanoctl.drift.estimate import _check_finite

    _check_finite(big, rms, 0, "x")  # no error: the frame is finite
    with pytest.raises(InputError, match="frame 4"):
        _check_finite(np.full((8, 8), np.inf), np.inf, 4, "x")
