"""Accuracy on sequences made from REAL AFM images (../shared/data/afm), not from our simulator.

Each sequence is one real image moved by exact sub-pixel Fourier shifts (``scipy.ndimage.fourier_shift``),
optionally with noise and pasted patches of the same image; the truth is the commanded shift. The
reference is scikit-image's ``phase_cross_correlation`` measuring each frame against frame 0 (upsample 20).
A real high-speed AFM movie checks drift across blank and transient frames against direct measurements.
"""

import warnings

import numpy as np
import pytest
from scipy.ndimage import fourier_shift
from skimage.registration import phase_cross_correlation

from nanoctl.drift._candidates import verify_by_match
from nanoctl.drift.estimate import EstimatorParams, _grad, estimate_pair, estimate_sequence, min_inliers, prepare
from nanoctl.drift.io import read_file
from nanoctl.drift.simulate import shifted_sequence as _shifted

IMAGES = {  # name: (file, frame)
    "spm_polymer": ("playnano-0.1.0/spm_folder_0/000.102", 0),  # Bruker, 256 x 512
    "sxm_si7x7": ("ethz-micro_matlab_nanonis/Si_7x7_028.sxm", 0),  # Nanonis STM lattice, 256 x 256
    "asd_dna": ("afmreader-0.0.7/extra_sample.asd", 20),  # HS-AFM DNA minicircles, 256 x 256
    "asd_lattice": ("playnano-0.1.0/asd_sample_0.asd", 5),  # HS-AFM protein lattice, 200 x 200
}


@pytest.fixture(scope="module", params=list(IMAGES), ids=list(IMAGES))
def real_image(request, afm_dir):
    rel, k = IMAGES[request.param]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # readers' own deprecation noise
        return read_file(afm_dir / rel)[0][k]


def shifted_sequence(img, *, n=12, seed=0, noise=0.0, patches=0, step=1.5):
    """Frames ``img`` moved by a random walk of sub-pixel steps (exact Fourier shifts); truth ``(n, 2)`` [px]."""
    return _shifted(img, np.random.default_rng(seed), n, noise=noise, patches=patches, step=step)


def _skimage_each_against_first(frames):
    # phase_cross_correlation returns the shift that registers the moving image onto the reference: minus ours
    return np.array([-phase_cross_correlation(frames[0], f, upsample_factor=20)[0] for f in frames])


def test_pure_shifts_cumulative_error(real_image):
    frames, truth = shifted_sequence(real_image)
    r = estimate_sequence(frames)
    assert r.valid.all()
    err = np.linalg.norm(r.drift - truth, axis=1)
    # the goal: <= 0.05 px mean and <= 0.1 px max over 12 frames of pure shifts
    assert err.mean() <= 0.05 and err.max() <= 0.1, err


def test_noise_and_pasted_content_no_worse_than_skimage(real_image):
    frames, truth = shifted_sequence(real_image, seed=1, noise=0.03, patches=2)
    r = estimate_sequence(frames)
    assert r.valid.all()
    ours = np.linalg.norm(r.drift - truth, axis=1)
    ref = np.linalg.norm(_skimage_each_against_first(frames) - truth, axis=1)
    # the goal: no worse than scikit-image each-against-frame-0, on every image. Measured 2026-12-16,
    # ours mean / max before -> after the masked refinement (skimage): Bruker polymer 0.014 / 0.035 -> 0.0082 /
    # 0.018 (0.018 / 0.028); Si(7x7) 0.026 / 0.062 -> 0.015 / 0.064 (0.020 / 0.051); HS-AFM DNA 0.0057 / 0.011
    # -> 0.0014 / 0.0036 (0.018 / 0.027); HS-AFM lattice 0.0038 / 0.0097 -> 0.0017 / 0.0032 (0.017 / 0.027)
    # with the masked refinement's gain fit (docs/drift.md, "Precision of the pairs"): Bruker 0.0074 / 0.016, Si(7x7)
    # 0.014 / 0.046 (it was 0.064, above skimage's 0.051), HS-AFM DNA 0.0014 / 0.0037, lattice 0.0017 / 0.0032
    # the worst frame: within skimage's worst or 0.05 px, on every image
    assert ours.mean() <= ref.mean() and ours.max() <= max(ref.max(), 0.05), (ours, ref)


def test_inlier_rule_holds(afm_dir):
    # 512 x 512, 64 blocks; real texture in one 24 x 24 patch only (the rest faint noise): at most the 4 extended
    # blocks around it see it, fewer than max(3, 25 % of 64) = 16 -> no number
    img = read_file(afm_dir / IMAGES["asd_dna"][0])[0][20]
    rng = np.random.default_rng(3)
    a = np.zeros((512, 512))
    a[244:268, 244:268] = img[100:124, 100:124]
    b = np.fft.ifft2(fourier_shift(np.fft.fft2(a), (0.4, -0.7))).real
    a, b = a + rng.normal(0, 1e-3, a.shape), b + rng.normal(0, 1e-3, a.shape)  # independent noise: no texture
    p = EstimatorParams()
    assert min_inliers(64, p) == 16
    r = estimate_pair(a, b, p)
    assert r.n_blocks == 64 and r.n_used < 16 and not r.valid and np.all(np.isnan(r.shift))


@pytest.fixture(scope="module")
def asd_movie(afm_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_file(afm_dir / "afmreader-0.0.7/extra_sample.asd")[0]


def test_real_asd_every_number_meets_inlier_rule(asd_movie):
    with pytest.warns(UserWarning, match="no drift value"):
        r = estimate_sequence(asd_movie)
    need = min_inliers(16, r.params)
    for i, j, _, w in r.edges:
        assert w >= need  # weight = inlier blocks of that measurement
    # MANIFEST: frames 0-2 blank, 3-4 transient, 63 blank: no number
    assert not r.valid[[0, 1, 2, 63]].any() and r.valid[7:63].all()


def test_real_asd_drift_across_blank_and_transient_frames(asd_movie):
    good = asd_movie[7:63]  # the textured frames of the real movie
    seq = good.copy()
    seq[14:20] = asd_movie[0]  # a run of 6 blank frames (frame 0 of the movie is blank)
    seq[30] = asd_movie[3]  # and a transient frame
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r0 = estimate_sequence(good)
        r = estimate_sequence(seq)
    assert not r.valid[14:20].any() and not r.valid[30]
    ok = r.valid
    assert ok.sum() == len(seq) - 7
    # the frames after the gaps are linked by direct measurement, not by a stale sum: the same drift as without gaps
    np.testing.assert_allclose(r.drift[ok], r0.drift[ok], atol=0.1)
    # and across the gap it agrees with a direct measurement by scikit-image on the same gradient images
    # (0.3 px: the two methods differ by that much on this noisy movie with moving molecules)
    p = EstimatorParams()
    for a, b in ((13, 20), (13, 31), (0, 55)):
        direct = -phase_cross_correlation(_grad(good[a], p), _grad(good[b], p), upsample_factor=50)[0]
        tol = 0.3 if b - a < 30 else 0.5
        np.testing.assert_allclose(r.drift[b] - r.drift[a], direct, atol=tol)


def manipulated_sequence(img, *, n=12, seed=0, keep=0.3, cell=32, noise=0.03):
    """70 % of the sample's 32 px cells rewritten in every frame (content pasted from elsewhere in the image), on
    the sample itself, which then drifts by exact sub-pixel shifts: ``keep`` of the area stays unchanged."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(-1.5, 1.5, (n, 2))
    steps[0] = 0
    truth = np.cumsum(steps, axis=0)
    R, C = img.shape
    gy, gx = R // cell, C // cell
    changed = np.ones(gy * gx, bool)
    changed[rng.permutation(gy * gx)[:int(np.ceil(keep * gy * gx))]] = False
    changed = changed.reshape(gy, gx)
    frames = []
    for k in range(n):
        sample = img.copy()
        for i, j in zip(*np.nonzero(changed)) if k else ():
            r2, c2 = rng.integers(0, R - cell), rng.integers(0, C - cell)
            sample[i * cell:(i + 1) * cell, j * cell:(j + 1) * cell] = img[r2:r2 + cell, c2:c2 + cell]
        f = np.fft.ifft2(fourier_shift(np.fft.fft2(sample), truth[k])).real
        frames.append(f + rng.normal(0, noise * img.std(), img.shape))
    return np.array(frames), truth, 1 - changed.mean()


_HEAVY = ([(n, s) for s in (0, 1, 2) for n in ("asd_dna", "asd_lattice", "sxm_si7x7", "spm_polymer")]
          + [(n, s) for s in (3, 4, 5) for n in ("sxm_si7x7", "spm_polymer")])


@pytest.mark.parametrize("name, seed", _HEAVY, ids=[f"{n}-seed{s}" for n, s in _HEAVY])
def test_heavy_manipulation_30_percent_unchanged(name, seed, afm_dir):
    # the issue's goal: a number for every frame, within 0.1 px. Measured 2026-12-16 (docs/drift.md, "Precision of
    # the pairs"), mean / max px, before -> after the masked refinement's gain fit and restart: HS-AFM DNA and
    # lattice 0.0034-0.0072 / 0.0074-0.014 on seeds 0-5 (both unchanged to 0.002); Bruker polymer seeds 0-5 0.037 /
    # 0.067, 0.034 / 0.065, 0.027 / 0.060, 0.026 / 0.101, 0.036 / 0.075, 0.033 / 0.077 -> 0.027 / 0.053, 0.013 /
    # 0.027, 0.025 / 0.073, 0.028 / 0.079, 0.033 / 0.063, 0.021 / 0.041 (skimage each against frame 0: 0.044 /
    # 0.076 at seed 0); Si(7x7) 0.034 / 0.060, 0.038 / 0.064, 0.080 / 0.128, 0.055 / 0.111, 0.076 / 0.125, 0.053 /
    # 0.118 -> 0.031 / 0.062, 0.033 / 0.070, 0.079 / 0.116, 0.062 / 0.142, 0.079 / 0.100, 0.033 / 0.058. Then with
    # the weak pairs' y refined on the vertical gradient too (row-offset-blind): Si(7x7) 0.026 / 0.038, 0.020 /
    # 0.029, 0.068 / 0.091, 0.045 / 0.074, 0.054 / 0.072, 0.022 / 0.035 (seeds 2-4 now within the goal, 3 and 4
    # with 0.016 px or more to spare, so all are run); Bruker 0.027 / 0.053, 0.012 / 0.025, 0.0093 / 0.018,
    # 0.027 / 0.079, 0.029 / 0.060, 0.020 / 0.040 (its worst frames are off in x, which stays Eq. (2)'s)
    rel, k = IMAGES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        img = read_file(afm_dir / rel)[0][k]
    frames, truth, kept = manipulated_sequence(img, seed=seed)
    assert kept >= 0.3
    r = estimate_sequence(frames)
    assert r.valid.all()  # every frame gets a number
    err = np.linalg.norm(r.drift - truth, axis=1)
    assert err.max() <= 0.1, err


def cropped_sequence(img, *, n=12, seed=2, step=1.5):
    """Frames cut from a fixed window of ``img`` moved by exact Fourier shifts: new content enters at the edges.

    The window leaves a margin of 1/8 of each side, more than the walk ever reaches, so what the periodic
    Fourier shift wraps around never enters the window (the frames are not circular shifts of each other).
    """
    rng = np.random.default_rng(seed)
    steps = rng.uniform(-step, step, (n, 2))
    steps[0] = 0
    truth = np.cumsum(steps, axis=0)
    my, mx = img.shape[0] // 8, img.shape[1] // 8
    assert np.abs(truth[:, 0]).max() < my - 2 and np.abs(truth[:, 1]).max() < mx - 2
    F = np.fft.fft2(img)
    frames = [np.fft.ifft2(fourier_shift(F, t)).real[my:-my, mx:-mx] for t in truth]
    return np.array(frames), truth


def test_cropped_shifts_cumulative_error(real_image):
    frames, truth = cropped_sequence(real_image)
    r = estimate_sequence(frames)
    assert r.valid.all()
    ours = np.linalg.norm(r.drift - truth, axis=1)
    ref = np.linalg.norm(_skimage_each_against_first(frames) - truth, axis=1)
    print(f"\ncropped, ours mean {ours.mean():.3f} max {ours.max():.3f}; skimage mean {ref.mean():.3f} "
          f"max {ref.max():.3f} px")
    # the goal on sequences whose edges bring new content: <= 0.05 px mean and <= 0.1 px max; measured
    # (2026-12-16) ours 0.003-0.004 px mean on the four images before the masked refinement, 0.002-0.003 after,
    # scikit-image's whole-image correlation 0.019-0.52 px mean (the content entering at the edges pulls it)
    assert ours.mean() <= 0.05 and ours.max() <= 0.1, (ours, ref)
    assert ours.mean() <= ref.mean(), (ours, ref)


def test_masked_refinement_on_heavy_manipulation_polymer(afm_dir):
    # the block estimate alone (EstimatorParams(masked_refine=False)) against the refinement on the pixels that
    # still match, on the Bruker polymer with 70 % of the cells rewritten in every frame; measured 2026-12-16:
    # 0.125 / 0.371 px (mean / max) -> 0.037 / 0.067 (the goal: 0.1 px per frame)
    rel, k = IMAGES["spm_polymer"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        img = read_file(afm_dir / rel)[0][k]
    frames, truth, _ = manipulated_sequence(img)
    base = np.linalg.norm(estimate_sequence(frames, EstimatorParams(masked_refine=False)).drift - truth, axis=1)
    ref = np.linalg.norm(estimate_sequence(frames).drift - truth, axis=1)
    assert base.max() > 0.2 and ref.mean() <= 0.5 * base.mean() and ref.max() <= 0.1, (base, ref)


def test_verify_by_match_rejects_lattice_alias(afm_dir):
    # the real Si(7x7) lattice (period about (-3, 15) and (16, 7) px), moved by an exact integer shift, with 70 % of
    # its 32 px cells replaced by pieces of itself at random places and 3 % noise: the true shift has the largest
    # matched area among itself, two lattice periods away and a random shift, moved back to it by the climb from a
    # pixel off; its blocks pass the null test, those of the aliases do not
    rel, k = IMAGES["sxm_si7x7"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        img = read_file(afm_dir / rel)[0][k]
    frames, truth, _ = manipulated_sequence(img, n=2, seed=1)
    p = EstimatorParams()
    ga, gb = _grad(frames[0], p), _grad(frames[1], p)
    lay, p = prepare(ga.shape, p)
    d = tuple(int(x) for x in np.round(truth[1]))
    args = (lay.core_r0, lay.core_c0, lay.block, 16)
    best, matched, m = verify_by_match(ga, gb, [(d[0] + 13, d[1] - 33), (d[0] + 16, d[1] + 7), (40, 40),
                                                            d], *args)
    assert best == d and matched.sum() >= min_inliers(lay.n_blocks, p) and m > 0
    for alias in [(d[0] + 13, d[1] - 33), (d[0] + 16, d[1] + 7)]:
        assert verify_by_match(ga, gb, [alias], *args)[1].sum() == 0
    assert verify_by_match(ga, gb, [(d[0] + 1, d[1] + 1)], *args, climb=True)[0] == d
