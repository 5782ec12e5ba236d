"""`nanoctl drift correct` on a shifted real-texture sequence, and the CLI's small contracts (one line, exit 2)."""

import warnings

import numpy as np
import pytest
import tifffile
from scipy.ndimage import fourier_shift
from skimage.registration import phase_cross_correlation

from nanoctl.cli.main import main
from nanoctl.drift.io import read_file


@pytest.fixture(scope="module")
def real_seq(afm_dir, tmp_path_factory):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        img = read_file(afm_dir / "afmreader-0.0.7/extra_sample.asd")[0][20]
    rng = np.random.default_rng(5)
    truth = np.cumsum(np.vstack([[0, 0], rng.uniform(-2.5, 2.5, (7, 2))]), axis=0)
    F = np.fft.fft2(img)
    frames = np.array([np.fft.ifft2(fourier_shift(F, s)).real for s in truth])
    p = tmp_path_factory.mktemp("seq") / "seq.npy"
    np.save(p, frames)
    return p, frames, truth


def _err(capsys):
    return capsys.readouterr().err.strip().splitlines()


def test_correct_frames_sit_on_frame_0(real_seq, tmp_path):
    p, frames, truth = real_seq
    assert main(["drift", "correct", str(p), "--out", str(tmp_path), "--quiet"]) == 0
    st = tifffile.imread(tmp_path / "corrected.tif")
    assert st.dtype == np.float32 and st.shape[0] == 8 and np.all(np.isfinite(st))
    # the common area: the frame less the largest excursions of the drift (rounded outward) on each side
    span = np.ceil(truth.max(axis=0) - truth.min(axis=0))
    assert st.shape[1] >= 256 - span[0] - 2 and st.shape[2] >= 256 - span[1] - 2
    for k in range(1, 8):
        s, _, _ = phase_cross_correlation(st[0].astype(np.float64), st[k].astype(np.float64), upsample_factor=100)
        assert np.hypot(*s) <= 0.1, (k, s)  # the goal: on frame 0 within 0.1 px
    assert (tmp_path / "drift.csv").is_file() and (tmp_path / "drift.png").is_file()


def test_correct_reference_and_pad(real_seq, tmp_path):
    p, frames, truth = real_seq
    assert main(["drift", "correct", str(p), "--out", str(tmp_path), "--reference", "3", "--pad", "nan",
                 "--quiet"]) == 0
    st = tifffile.imread(tmp_path / "corrected.tif")
    assert st.shape == (8, 256, 256)
    ok = np.all(np.isfinite(st), axis=0)
    c = np.ix_(ok.any(axis=1), ok.any(axis=0))
    s, _, _ = phase_cross_correlation(frames[3][c], st[0][c].astype(np.float64), upsample_factor=100)
    assert np.hypot(*s) <= 0.1
    assert np.isnan(st).any()  # the full frames keep NaN where a frame had no data


def test_bad_reference_and_vector_frame_write_nothing(real_seq, tmp_path, capsys):
    p, _, _ = real_seq
    for argv in (["correct", str(p), "--reference", "99"], ["estimate", str(p), "--vector-frame", "99"],
                 ["estimate", str(p), "--vector-frame", "0"]):
        out = tmp_path / argv[0]
        rc = main(["drift", *argv, "--out", str(out)])
        err = _err(capsys)
        assert rc == 2 and len(err) == 1 and ("--reference" in err[0] or "--vector-frame" in err[0]), err
        assert not out.exists()  # nothing half-written


def test_out_naming_a_file_one_line(real_seq, tmp_path, capsys):
    p, _, _ = real_seq
    f = tmp_path / "afile"
    f.write_text("x")
    for cmd in ("estimate", "correct"):
        rc = main(["drift", cmd, str(p), "--out", str(f)])
        err = _err(capsys)
        assert rc == 2 and len(err) == 1 and "an existing file" in err[0], err
    assert f.read_text() == "x"


def test_watch_unknown_times_are_nan_and_corrected_pages(real_seq, tmp_path, capsys):
    _, frames, truth = real_seq
    for k in range(4):
        np.save(tmp_path / f"scan_{k:03d}.npy", frames[k])
    assert main(["drift", "watch", str(tmp_path), "--once", "--corrected"]) == 0
    capsys.readouterr()
    lines = (tmp_path / "drift_watch.csv").read_text().splitlines()
    rows = [ln.split(",") for ln in lines[1:]]
    assert len(rows) == 4 and all(r[1] == "nan" for r in rows)  # no interval known: time_s is nan, as in estimate
    np.testing.assert_allclose([float(r[2]) for r in rows], truth[:4, 1], atol=0.05)
    with tifffile.TiffFile(tmp_path / "corrected.tif") as tf:  # one page appended per frame as it arrived
        st = np.array([pg.asarray() for pg in tf.pages])
    assert st.shape == (4, 256, 256) and st.dtype == np.float32
    good = np.all(np.isfinite(st), axis=0)
    c = np.ix_(good.any(axis=1), good.any(axis=0))
    s, _, _ = phase_cross_correlation(st[0][c].astype(np.float64), st[3][c].astype(np.float64), upsample_factor=100)
    assert np.hypot(*s) <= 0.1
