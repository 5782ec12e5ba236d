"""Drift measurement on constructed truth: known sub-pixel shifts, moved particles, blank frames, lattices, jumps."""

import warnings

import numpy as np
import pytest
from scipy.ndimage import fourier_shift, gaussian_filter

from nanoctl._jit import pure
from nanoctl.drift import _candidates, _cross_power, _spectra
from nanoctl.drift.estimate import PAPER_PARAMS, estimate_pair, estimate_sequence
from nanoctl.drift.simulate import DriftModel, simulate_sequence


def _texture(seed=0, n=320, sigma=1.5):
    return gaussian_filter(np.random.default_rng(seed).normal(size=(n, n)), sigma, mode="wrap")


def _shift(img, s, crop=32):
    out = np.fft.ifft2(fourier_shift(np.fft.fft2(img), s)).real
    return out[crop:-crop, crop:-crop] if crop else out


@pytest.mark.parametrize("s", [(0.25, -0.4), (3.6, 7.15), (-12.3, 20.8), (0.0, -0.5)],
                         ids=["quarter", "few_px", "tens_px", "half_px"])
def test_known_subpixel_shift_recovered(s):
    base = _texture()
    a, b = _shift(base, (0, 0)), _shift(base, s)
    rng = np.random.default_rng(1)
    b = b + 0.01 * rng.normal(size=b.shape)  # SNR ~ 20 on the height
    r = estimate_pair(a, b)
    assert r.valid
    # the target is 0.05 px; measured errors are <= 0.02 px (upsampled DFT, parabola on the fine grid,
    # one re-sampling iteration), so 0.03 px
    np.testing.assert_allclose(r.shift, s, atol=0.03)


def test_sign_convention_integer_roll():
    # features moved to larger column (+5) and smaller row (-3) -> dx = +5, dy = -3
    base = _texture(2)
    a = base[32:-32, 32:-32]
    b = np.roll(base, (-3, 5), axis=(0, 1))[32:-32, 32:-32]
    r = estimate_pair(a, b)
    np.testing.assert_allclose(r.shift, [-3.0, 5.0], atol=0.02)


def test_agrees_with_skimage_on_plain_pair():
    from skimage.registration import phase_cross_correlation

    base = _texture(3)
    # periodic (uncropped) images, where whole-image phase correlation is exact too
    a, b = _shift(base, (0, 0), 0), _shift(base, (2.3, -1.7), 0)
    ref, _, _ = phase_cross_correlation(b, a, upsample_factor=50)  # the shift that registers a onto b: +d
    ours = estimate_pair(a, b).shift
    np.testing.assert_allclose(ref, [2.3, -1.7], atol=0.03)
    np.testing.assert_allclose(ours, ref, atol=0.05)


def test_kernels_match_pure_python():
    rng = np.random.default_rng(4)
    img = rng.normal(size=(80, 90)).astype(np.float32)
    win = _spectra.raised_cosine_window((32, 32))
    r0 = np.array([0, 10, 48], dtype=np.int64)
    c0 = np.array([5, 30, 58], dtype=np.int64)
    o1 = np.empty((3, 32, 32), np.float32)
    o2 = np.empty((3, 32, 32), np.float32)
    _spectra.extract_windowed(img, r0, c0, win, o1)
    pure(_spectra.extract_windowed)(img, r0, c0, win, o2)
    np.testing.assert_allclose(o1, o2, rtol=1e-5, atol=1e-6)  # float32 sums in different order
    F = np.fft.rfft2(o1).astype(np.complex64)
    G = np.fft.rfft2(np.roll(o1, 3, axis=2)).astype(np.complex64)
    P1 = _cross_power.cross_power(F, G, np.empty_like(F))
    P2 = pure(_cross_power.cross_power)(F, G, np.empty_like(F))
    np.testing.assert_allclose(P1, P2, rtol=1e-5, atol=1e-6)
    surf = np.fft.irfft2(P1, s=(32, 32))
    res = []
    for f in (_candidates.find_candidates, pure(_candidates.find_candidates)):
        idx = np.empty((3, 4, 2), np.int64)
        val = np.empty((3, 4))
        st = np.empty((3, 2))
        f(surf, 4, idx, val, st)
        res.append((idx, val, st))
    np.testing.assert_array_equal(res[0][0], res[1][0])
    np.testing.assert_allclose(res[0][1], res[1][1], rtol=1e-6)
    assert np.all(res[0][0][:, 0] == [0, 3])  # roll by +3 columns: the highest peak at (0, 3)
    sh = np.array([[[0, 3], [1, -2]]] * 3, dtype=np.int64)
    ok = np.ones((3, 2), dtype=np.bool_)
    outs = []
    for f in (_candidates.verify_candidates, pure(_candidates.verify_candidates)):
        sc, ov = np.empty((3, 2)), np.empty((3, 2))
        f(img, img, r0, c0, 16, 16, sh, ok, True, sc, ov)
        outs.append((sc, ov))
    np.testing.assert_allclose(outs[0][0], outs[1][0], rtol=1e-6)
    np.testing.assert_allclose(outs[0][1], outs[1][1])


def test_strip_block_spectra_match_windowed_blocks():
    # spectra from the shared strip row FFTs (block mean taken off in the row spectrum) = rfft2 of the windowed blocks
    rng = np.random.default_rng(6)
    img = rng.normal(1.5, 1.0, size=(96, 80)).astype(np.float32)
    By, Bx = 32, 32
    r0 = np.array([0, 0, 16, 16, 40, 64], dtype=np.int64)
    c0 = np.array([0, 24, 0, 24, 48, 48], dtype=np.int64)
    wy, wx, Wx = _spectra._factors((By, Bx))
    st = _spectra._strips(img, r0, c0, By, wx)
    F = np.empty((6, By, Bx // 2 + 1), np.complex64)
    _spectra._block_spectra(st, 0, 6, wy, Wx, Bx, F)
    buf = np.empty((6, By, Bx), np.float32)
    _spectra.extract_windowed(img, r0, c0, _spectra.raised_cosine_window((By, Bx)), buf)
    ref = np.fft.rfft2(buf.astype(np.float64))
    assert np.abs(F - ref).max() <= 1e-6 * np.abs(ref).max()
    H, csum, sidx, roff, ka, kb = st
    o1 = np.empty_like(F)
    o2 = np.empty_like(F)
    for f, o in ((_spectra.strip_blocks, o1), (pure(_spectra.strip_blocks), o2)):
        f(H, csum, sidx, roff, ka, kb, wy, Wx.view(np.float32), Bx, o.view(np.float32))
    np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
    x = rng.normal(size=37).astype(np.float32)
    assert _candidates._row_max(x) == pure(_candidates._row_max)(x) == x.max()


def test_overlap_rule_by_hand():
    # block at the top-left corner, 16 x 16, shift (8, 4): rows 8..15 and cols 4..15 overlap -> 8*12/256 = 0.375
    img = np.random.default_rng(5).normal(size=(40, 40)).astype(np.float32)
    sc, ov = np.empty((1, 1)), np.empty((1, 1))
    _candidates.verify_candidates(img, img, np.array([0]), np.array([0]), 16, 16, np.array([[[8, 4]]]),
                         np.ones((1, 1), np.bool_), False, sc, ov)
    assert ov[0, 0] == pytest.approx(0.375)


def test_match_evidence_by_hand_and_pure():
    # the same image twice: rho = 1 at every pixel, so pos = the pixel count of each core and neg = 0; against
    # the negated image rho = -1 everywhere; the compiled kernel and its pure-Python twin agree on random images
    rng = np.random.default_rng(7)
    img = rng.normal(size=(48, 40)).astype(np.float32)
    r0, c0 = np.array([0, 16, 32], dtype=np.int64), np.array([0, 8, 24], dtype=np.int64)
    out = [np.empty(3) for _ in range(4)]
    assert _candidates.match_evidence(img, img, 0, 0, 8, r0, c0, 16, 16, *out) == 3 * 256
    np.testing.assert_allclose(out[0], 256.0)
    np.testing.assert_array_equal(out[1], 0.0)
    _candidates.match_evidence(img, -img, 0, 0, 8, r0, c0, 16, 16, *out)
    np.testing.assert_allclose(out[1], 256.0)
    np.testing.assert_array_equal(out[3], 256.0)
    # shift (3, -2): core pixels inside the overlap (rows >= 3, columns < 38) only: block 0 has 13 x 16
    other = rng.normal(size=(48, 40)).astype(np.float32)
    res = []
    for f in (_candidates.match_evidence, pure(_candidates.match_evidence)):
        o = [np.empty(3) for _ in range(4)]
        f(img, other, 3, -2, 8, r0, c0, 16, 16, *o)
        res.append(o)
    assert res[0][2][0] == 13 * 16 and res[0][2][2] == 16 * 14
    for a, b in zip(*res):
        np.testing.assert_allclose(a, b, rtol=1e-9)


@pytest.mark.parametrize("surface, manipulation, tol", [
    ("particles", "none", 0.1), ("particles", "push", 0.15), ("texture", "rewrite", 0.1), ("lattice", "none", 0.1),
    ("steps", "none", 0.1),
], ids=["particles", "pushed", "rewritten", "lattice", "steps"])
def test_simulated_sequences(surface, manipulation, tol):
    rng = np.random.default_rng(6)
    seq = simulate_sequence(rng, n_frames=5, surface=surface, manipulation=manipulation, shape=(256, 256),
                            drift=DriftModel(velocity=(0.01e-9, -0.03e-9)))
    r = estimate_sequence(seq.frames)
    assert r.valid.all()
    # each frame's own measurement, against its reference frame (keyframe or previous frame)
    step_err = np.abs(r.steps[1:] - (seq.drift_px[1:] - seq.drift_px[r.reference[1:]]))
    # frame to frame: 0.1 px on 16 blocks with noise and line offsets; 0.15 px when two particles are pushed
    # in every frame (they pull the cross-correlation of the blocks they share with static content)
    assert step_err.max() < tol, step_err
    assert np.abs(r.drift - seq.drift_px).max() < 0.25  # cumulative over 4 steps


def test_moved_particle_rejected_not_followed():
    # one block's content moves by +10 px while the frame drifts by (1.3, -0.6): that block is rejected
    base = _texture(7, n=320)
    a = _shift(base, (0, 0))
    b = _shift(base, (1.3, -0.6))
    patch_src = _shift(base, (11.3, 9.4))
    b[64:128, 64:128] = patch_src[64:128, 64:128]
    r = estimate_pair(a, b)
    assert r.n_rejected >= 1
    np.testing.assert_allclose(r.shift, [1.3, -0.6], atol=0.06)


def test_blank_frame_no_number_and_warning():
    rng = np.random.default_rng(8)
    seq = simulate_sequence(rng, n_frames=5, surface="particles", blank_frames=(2,),
                            drift=DriftModel(velocity=(0.01e-9, 0.02e-9)))
    with pytest.warns(UserWarning, match=r"no drift value.*frames 2"):
        r = estimate_sequence(seq.frames)
    assert not r.valid[2] and np.all(np.isnan(r.drift[2]))
    assert r.valid[[0, 1, 3, 4]].all()
    np.testing.assert_allclose(r.drift[[3, 4]], seq.drift_px[[3, 4]], atol=0.1)  # measured against frame 1


def test_blank_first_frame_moves_origin():
    rng = np.random.default_rng(9)
    seq = simulate_sequence(rng, n_frames=4, surface="particles", blank_frames=(0,),
                            drift=DriftModel(velocity=(0.02e-9, -0.01e-9)))
    with pytest.warns(UserWarning, match="frames 0"):
        r = estimate_sequence(seq.frames)
    assert r.origin == 1
    np.testing.assert_allclose(r.drift[3], seq.drift_px[3] - seq.drift_px[1], atol=0.1)


def test_large_jump_handled_by_coarse_stage():
    rng = np.random.default_rng(10)
    seq = simulate_sequence(rng, n_frames=3, surface="particles", shape=(256, 256), jump_px=(-20.0, 90.0),
                            jump_frame=2, margin=160, drift=DriftModel(velocity=(0.005e-9, 0.01e-9)))
    r = estimate_sequence(seq.frames)
    np.testing.assert_allclose(r.drift[2], seq.drift_px[2], atol=0.1)
    # the paper's method (search +-64 px, no coarse stage) cannot follow a 90 px jump
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's method may or may not give up on that frame
        rp = estimate_sequence(seq.frames, PAPER_PARAMS)
    assert not (rp.valid[2] and np.all(np.abs(rp.drift[2] - seq.drift_px[2]) < 1.0))


def test_paper_method_integer_mean():
    base = _texture(11, n=640)
    a, b = _shift(base, (0, 0), 64), _shift(base, (2.0, -3.0), 64)
    r = estimate_pair(a, b, PAPER_PARAMS)
    np.testing.assert_allclose(r.shift, [2.0, -3.0], atol=1e-12)  # integer shift: every block agrees
    assert r.n_blocks == 64  # 512 x 512 gradient image (first column 0), 64 x 64 blocks: 8 x 8


def test_fourier_shift_image_matches_scipy_and_is_exact_on_integers():
    from nanoctl.drift._resample import fourier_shift_image

    rng = np.random.default_rng(12)
    img = rng.normal(size=(90, 64)).astype(np.float32)
    smooth = gaussian_filter(img, 2.0, mode="wrap")  # no energy near Nyquist, where the two layouts differ
    # an integer shift (3, -2) of a periodic image is a roll: img(y - 3, x + 2)
    np.testing.assert_allclose(fourier_shift_image(img, 3.0, -2.0), np.roll(img, (3, -2), axis=(0, 1)), atol=1e-5)
    # a sub-pixel shift: scipy.ndimage.fourier_shift of the full spectrum (real part), float32 rounding
    ref = np.fft.ifft2(fourier_shift(np.fft.fft2(smooth.astype(np.float64)), (0.37, -1.61))).real
    np.testing.assert_allclose(fourier_shift_image(smooth, 0.37, -1.61), ref, atol=1e-3 * np.abs(ref).max())


def test_local_search_matches_whole_surface():
    # the local measurement (a 7 x 7 matrix DFT near the prediction, Parseval's mean and spread) gives the same
    # vectors, peaks and peak ratios as the whole inverse FFT and its candidate search, windows moved alike
    from nanoctl.drift.estimate import EstimatorParams, _grad, prepare
    from nanoctl.drift.phase_correlation import block_motion

    base = _texture(4, n=320)
    p = EstimatorParams()
    a, b = _grad(_shift(base, (0, 0)), p), _grad(_shift(base, (2.3, -5.6)) + 0.01 * np.random.default_rng(2).normal(
        size=(256, 256)), p)
    lay, p = prepare(a.shape, p)
    full = block_motion(a, b, lay, cur_offset=(2, -6))
    loc = block_motion(a, b, lay, cur_offset=(2, -6), expect=(2.0, -6.0), radius=3)
    ok = np.isfinite(full.vectors[:, 0])
    assert ok.sum() >= 12
    np.testing.assert_array_equal(loc.vectors[ok], full.vectors[ok])
    np.testing.assert_allclose(loc.peak[ok], full.peak[ok], rtol=1e-4)  # float32 matrix product vs FFT
    np.testing.assert_allclose(loc.peak_ratio[ok], full.peak_ratio[ok], rtol=0.01)  # Parseval: unit magnitudes
    np.testing.assert_allclose(loc.fine[ok], full.fine[ok], atol=1e-3)


def test_steady_fast_drift_sequence():
    # the prediction experiment's set-up: 256 px frames drifting about (4, 13) px per frame (0.03 / 0.1 nm/s every
    # 256 s, 1.95 nm/px), content leaving at the edges: beyond the local search's reach from the last value, so
    # the whole search runs. Measured (2026-12-16) 0.034 px mean / 0.078 max; a constant-velocity prediction with
    # the local measurement and no residual iteration gave 0.28 / 0.46 (and 0.033 / 0.107 with that iteration
    # where the windows at the image edge cannot follow, which the code keeps)
    px = 1.953125e-9
    model = DriftModel(kind="varying", velocity=(0.03e-9, 0.1e-9), amplitude=0.05e-9, period=14400.0)
    seq = simulate_sequence(np.random.default_rng(5), n_frames=30, interval_s=256.0, surface="texture", drift=model,
                            shape=(256, 256), pixel_size=(px, px), margin=128)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = estimate_sequence(seq.frames)
    err = np.linalg.norm(r.drift - seq.drift_px, axis=1)
    assert r.valid.all() and err.mean() <= 0.1 and err.max() <= 0.2, err
