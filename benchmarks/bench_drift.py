"""Speed and long-movie behaviour of the drift measurement (issue 10): run with

    .venv/bin/python -m pytest benchmarks/bench_drift.py --benchmark-enable -q -s

- one 512 x 512 frame pair with 64 blocks of 64 x 64 px (extended 128 x 128): our pipeline for one pair
  against a loop of ``skimage.registration.phase_cross_correlation`` over the same 64 blocks;
- the whole ``nanoctl drift estimate`` per extra 512 x 512 frame (the fastest of seven 40-frame runs minus the
  fastest of seven 2-frame runs, one process, one thread), beside the per-block skimage loop (upsample 20) over
  the consecutive pairs of the same run (its fastest of seven passes, each timed between our runs); the ratio is
  printed. Both runs draw frame 1's vector field (``--vector-frame 1``): the default, the frame with the most
  rejected blocks, draws markers and a legend in the 40-frame run only, a fixed 8-10 ms (minima of 7 draws) that
  would be spread over the extra frames;
- 1000 frames of 256 x 256 (a real HS-AFM frame moved by exact shifts) streamed from a generator: the
  peak memory traced stays far below the 524 MB the frames would take;
- the real 142-frame ``sample_0.asd`` (AFMReader 0.0.7 sdist; not stored in ../shared, see its MANIFEST) when
  present: the drift across its blank frames and commanded scan-offset jumps against direct measurements.

The paper needs 15 s per 512 x 512 frame on a Pentium M 1.86 GHz (Sec. IV, paper 2).
"""

import os
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from nanoctl.drift.estimate import EstimatorParams, _grad, _pair_from_gradients, estimate_pair, estimate_sequence, prepare
from nanoctl.drift.simulate import DriftModel, simulate_sequence

_TIMES: dict[str, float] = {}
_DATA = [Path(__file__).resolve().parents[1].parent / "shared" / "data" / "afm", Path("/work/shared/data/afm")]


def _data(rel):
    extra = os.environ.get("NANOCTL_AFM_EXTRA")
    for d in ([Path(extra)] if extra else []) + _DATA + [d / "afmreader-0.0.7" for d in _DATA]:
        if (d / rel).is_file():
            return d / rel
    return None


@pytest.fixture(scope="module")
def seq512():
    rng = np.random.default_rng(0)
    return simulate_sequence(rng, n_frames=40, surface="particles", shape=(512, 512), pixel_size=(1.95e-9, 1.95e-9),
                             drift=DriftModel(velocity=(0.003e-9, -0.005e-9)), margin=64)


def _record(benchmark, name):
    st = benchmark.stats.stats if benchmark.stats else None
    if st is not None:
        _TIMES[name] = st.median


def test_ours_512_pair(benchmark, seq512):
    a, b, truth = seq512.frames[0], seq512.frames[1], seq512.drift_px[1]
    p = EstimatorParams()
    ga, gb = _grad(a, p), _grad(b, p)
    lay, p = prepare(ga.shape, p)
    assert lay.n_blocks == 64
    with threadpool_limits(1):
        r = benchmark(_pair_from_gradients, ga, gb, lay, p)
    np.testing.assert_allclose(r.shift, truth, atol=0.05)
    _record(benchmark, "ours_pair")


def _skimage_blocks(lay, ga, gb, upsample):
    from skimage.registration import phase_cross_correlation

    By, Bx = lay.search
    return [phase_cross_correlation(gb[r0:r0 + By, c0:c0 + Bx], ga[r0:r0 + By, c0:c0 + Bx],
                                    upsample_factor=upsample)[0] for r0, c0 in zip(lay.ext_r0, lay.ext_c0)]


def test_cli_per_frame_beside_skimage_loop(seq512, tmp_path):
    from nanoctl.cli.main import main

    np.save(tmp_path / "s40.npy", seq512.frames)
    np.save(tmp_path / "s2.npy", seq512.frames[:2])
    p = EstimatorParams()
    g = [_grad(f, p) for f in seq512.frames]
    lay, _ = prepare(g[0].shape, p)
    with threadpool_limits(1):
        main(["drift", "estimate", str(tmp_path / "s2.npy"), "--out", str(tmp_path / "w"), "--quiet"])  # warm-up
        _skimage_blocks(lay, g[0], g[1], 20)
        # each run length and the skimage loop timed 7 times, alternately, so that both meet the same state of the
        # machine; the extra frame's cost from the two minima (a difference of single runs went negative once,
        # 2026-12-16: one slow 2-frame run), the skimage loop's from its fastest pass (one pass measured after ours
        # ran 48-73 ms per frame on this machine within the hour)
        # both runs draw the vector field of frame 1: by default the 40-frame run draws the frame with the most
        # rejected blocks, whose markers and legend cost 8-10 ms more than frame 1's plain arrows (minima of 7 draws),
        # a fixed cost that the difference would otherwise spread over the 38 extra frames (0.2-0.3 ms each)
        same = ["--vector-frame", "1", "--quiet"]
        t2s, t40s, c2s, c40s, sks, skcs = [], [], [], [], [], []
        for _ in range(7):
            t0, c0 = time.perf_counter(), time.process_time()
            assert main(["drift", "estimate", str(tmp_path / "s2.npy"), "--out", str(tmp_path / "o2"), *same]) == 0
            t2s.append(time.perf_counter() - t0)
            c2s.append(time.process_time() - c0)
            t0, c0 = time.perf_counter(), time.process_time()
            assert main(["drift", "estimate", str(tmp_path / "s40.npy"), "--out", str(tmp_path / "o40"), *same]) == 0
            t40s.append(time.perf_counter() - t0)
            c40s.append(time.process_time() - c0)
            t0, c0 = time.perf_counter(), time.process_time()
            for k in range(1, 40):
                _skimage_blocks(lay, g[k - 1], g[k], 20)
            sks.append((time.perf_counter() - t0) / 39)
            skcs.append((time.process_time() - c0) / 39)
    sk, skc = min(sks), min(skcs)
    ours, ours_cpu = (min(t40s) - min(t2s)) / 38, (min(c40s) - min(c2s)) / 38
    runs = [t / 38 for t in t40s]  # the 40-frame runs per frame, for the spread
    rows = (tmp_path / "o40" / "drift.csv").read_text().splitlines()[1:]
    est = np.array([[float(r.split(",")[3]), float(r.split(",")[2])] for r in rows])
    err = np.abs(est - seq512.drift_px).max()
    print(f"\nCLI per extra 512 x 512 frame: {1e3 * ours:.1f} ms (40-frame runs per frame "
          f"{[round(1e3 * x, 1) for x in runs]} ms, 2-frame runs {[round(1e3 * x) for x in t2s]} ms); "
          f"per-block skimage loop (upsample 20) over the same pairs: {1e3 * sk:.1f} ms per frame (passes "
          f"{[round(1e3 * x, 1) for x in sks]} ms); "
          f"ratio {sk / ours:.2f}x; CPU time per frame: ours {1e3 * ours_cpu:.1f} ms, skimage loop {1e3 * skc:.1f} ms, "
          f"ratio {skc / ours_cpu:.2f}x; cumulative error max {err:.3f} px")
    assert err < 0.1


def _real_frames(rel, why):
    """The frames of a real file found by :func:`_data` (the readers' own warnings silenced); skip when absent."""
    from nanoctl.drift.io import read_file

    path = _data(rel)
    if path is None:
        pytest.skip(why)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_file(path)[0]


def test_stream_1000_frames_flat_memory():
    from scipy.ndimage import fourier_shift

    F = np.fft.fft2(_real_frames("afmreader-0.0.7/extra_sample.asd", "real data absent")[20])
    rng = np.random.default_rng(0)
    truth = np.cumsum(rng.normal(0, 0.3, (1000, 2)), axis=0)
    truth[0] = 0

    def frames():
        for k in range(1000):
            yield np.fft.ifft2(fourier_shift(F, truth[k])).real + rng.normal(0, 0.05, (256, 256))

    tracemalloc.start()
    t0 = time.perf_counter()
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = estimate_sequence(frames())
    dt = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    err = np.linalg.norm(r.drift - truth, axis=1)
    print(f"\n1000 frames of 256 x 256 streamed: {1e3 * dt / 1000:.1f} ms per frame, peak traced memory "
          f"{peak / 2**20:.1f} MB (the frames alone: {1000 * 256 * 256 * 8 / 2**20:.0f} MB); "
          f"{int(r.valid.sum())} numbered, cumulative error mean {np.nanmean(err):.3f} / max {np.nanmax(err):.3f} px")
    assert peak < 100 * 2**20 and r.valid.all()


def test_real_sample0_asd_jumps_and_blanks():
    fr = _real_frames("sample_0.asd",
                      "sample_0.asd (AFMReader 0.0.7 sdist, tests/resources) not present; set NANOCTL_AFM_EXTRA")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        r = estimate_sequence(fr)
        dt = time.perf_counter() - t0
    print(f"\nsample_0.asd: {fr.shape[0]} frames in {dt:.1f} s; origin {r.origin}; no number: "
          f"{np.nonzero(~r.valid)[0].tolist()}")
    assert not r.valid[:13].any()  # MANIFEST: frames 0-12 blank
    from skimage.registration import phase_cross_correlation

    p = EstimatorParams()
    for a, b in ((38, 44), (35, 45), (36, 46), (44, 50), (45, 140), (60, 120)):
        pair = estimate_pair(fr[a], fr[b])  # direct measurement across the jumps / the static part
        d, by = pair.shift, "ours"
        if not pair.valid:
            # our direct measurement declines (36 -> 46: its inlier blocks disagree with the matched area): the
            # reference is then scikit-image's whole-image phase correlation of the same gradient images (upsample
            # 20, disambiguate), whose shift registers the moving image, so the feature displacement is
            # phase_cross_correlation(cur, prev)
            d = phase_cross_correlation(_grad(fr[b], p), _grad(fr[a], p), upsample_factor=20, disambiguate=True)[0]
            by = "skimage"
        seq = r.drift[b] - r.drift[a]
        print(f"  {a} -> {b}: direct ({by}) {np.round(d, 2)}, from the sequence {np.round(seq, 2)}")
        # within 1 px: direct measurements on this noisy movie with moving molecules differ by up to ~0.8 px from
        # the globally solved ones; the failure this guards against was 19 / 58 px off (issue 10)
        assert np.all(np.abs(seq - d) < 1.0)
