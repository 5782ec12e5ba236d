"""`nanoctl drift estimate/predict/watch` and the readers, on simulated stacks and the real files in ../shared."""

import csv
import os
from pathlib import Path

import numpy as np
import pytest

from nanoctl.cli.main import main
from nanoctl.drift.simulate import DriftModel, simulate_sequence

COLUMNS = ["frame", "time_s", "dx_px", "dy_px", "dx_nm", "dy_nm", "valid_blocks", "rejected_blocks", "quality",
           "residual_px"]


def _data_dir() -> Path:
    env = os.environ.get("NANOCTL_AFM_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2].parent / "shared" / "data" / "afm"


def _real(rel: str) -> Path:
    p = _data_dir() / rel
    if not p.exists():
        pytest.skip(f"real AFM file {p} is absent (set NANOCTL_AFM_DATA to the folder with MANIFEST.md)")
    return p


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return rows


@pytest.fixture(scope="module")
def sim_stack(tmp_path_factory):
    rng = np.random.default_rng(20)
    seq = simulate_sequence(rng, n_frames=6, surface="particles", shape=(192, 256), pixel_size=(2e-9, 1e-9),
                            drift=DriftModel(velocity=(0.02e-9, -0.01e-9)))
    d = tmp_path_factory.mktemp("sim")
    np.save(d / "stack.npy", seq.frames)
    return d / "stack.npy", seq


def test_estimate_npy_csv_contract(sim_stack, tmp_path, capsys):
    path, seq = sim_stack
    rc = main(["drift", "estimate", str(path), "--pixel-size-nm", "1,2", "--interval-s", "256", "--out",
               str(tmp_path), "--registered"])
    assert rc == 0
    rows = _read(tmp_path / "drift.csv")
    assert list(rows[0].keys()) == COLUMNS
    assert len(rows) == 6
    dx = np.array([float(r["dx_px"]) for r in rows])
    dy = np.array([float(r["dy_px"]) for r in rows])
    # sign convention: features displaced by +drift (simulate) -> dx_px = drift_x
    np.testing.assert_allclose(dx, seq.drift_px[:, 1], atol=0.15)
    np.testing.assert_allclose(dy, seq.drift_px[:, 0], atol=0.15)
    # nm columns use the anisotropic pixel: x 1 nm, y 2 nm
    np.testing.assert_allclose([float(r["dy_nm"]) for r in rows], 2 * dy, rtol=1e-5)
    np.testing.assert_allclose([float(r["time_s"]) for r in rows], 256.0 * np.arange(6))
    for f in ("drift.png", "vectors.png", "registered.npy"):
        assert (tmp_path / f).is_file()


def test_predict_and_watch(sim_stack, tmp_path, capsys):
    path, seq = sim_stack
    assert main(["drift", "estimate", str(path), "--pixel-size-nm", "1,2", "--interval-s", "256", "--out",
                 str(tmp_path), "--quiet"]) == 0
    assert main(["drift", "predict", str(tmp_path / "drift.csv"), "--out", str(tmp_path), "--quiet"]) == 0
    rows = _read(tmp_path / "predictions.csv")
    assert len(rows) == 6
    # constant velocity is exact up to measurement error for constant drift: -2.56 nm per frame in x
    cv = float(rows[-1]["constant_velocity_dx_nm"])
    assert cv == pytest.approx(float(rows[-1]["dx_nm"]), abs=0.4)
    assert (tmp_path / "prediction.png").is_file() and (tmp_path / "reconstruction.png").is_file()
    # watch --once over single-frame files
    folder = tmp_path / "live"
    folder.mkdir()
    for k in range(4):
        np.save(folder / f"scan_{k:03d}.npy", seq.frames[k])
    capsys.readouterr()
    assert main(["drift", "watch", str(folder), "--once", "--pixel-size-nm", "1,2", "--interval-s", "256"]) == 0
    out = capsys.readouterr().out
    assert out.count("frame ") == 4
    wr = _read(folder / "drift_watch.csv")
    np.testing.assert_allclose([float(r["dx_px"]) for r in wr], seq.drift_px[:4, 1], atol=0.15)


def _err(capsys):
    return capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("make, match", [
    (lambda d: np.save(d / "x.npy", np.zeros((3, 4, 5, 6))), "expected a 2-D frame"),
    (lambda d: np.save(d / "x.npy", np.full((3, 64, 64), np.nan)), "NaN"),
    # refused as the measurement reaches it (the stack is read once): the file and the frame named, nothing written
    (lambda d: np.save(d / "x.npy", np.where(np.arange(4)[:, None, None] == 2, np.inf, np.random.default_rng(0).normal(
        size=(4, 64, 64)))), "x.npy: frame 2 contains NaN or inf"),
    (lambda d: np.save(d / "x.npy", np.zeros((1, 64, 64))), "only one frame"),
    (lambda d: np.save(d / "x.npy", np.random.default_rng(0).normal(size=(3, 6, 6))), "too small"),
    (lambda d: (d / "x.npy").write_bytes(b"\x93NUMPY garbage"), "cannot read"),
    (lambda d: (d / "x.npy").write_text("hello"), "content is not"),
], ids=["4d", "nan", "inf_frame_2", "one_frame", "tiny", "truncated", "not_npy"])
def test_bad_input_exit_2(make, match, tmp_path, capsys):
    make(tmp_path)
    rc = main(["drift", "estimate", str(tmp_path / "x.npy"), "--out", str(tmp_path / "o")])
    err = _err(capsys)
    assert rc == 2 and len(err) == 1 and match in err[0], err
    assert not (tmp_path / "o").exists()


def test_mismatched_files_and_unknown_type(tmp_path, capsys):
    np.save(tmp_path / "a.npy", np.zeros((64, 64)))
    np.save(tmp_path / "b.npy", np.zeros((64, 80)))
    assert main(["drift", "estimate", str(tmp_path / "a.npy"), str(tmp_path / "b.npy")]) == 2
    assert "do not match" in _err(capsys)[0]
    (tmp_path / "c.xyz").write_text("1")
    assert main(["drift", "estimate", str(tmp_path / "c.xyz")]) == 2
    assert "unsupported file type" in _err(capsys)[0]
    assert main(["drift", "estimate", str(tmp_path / "missing.npy")]) == 2
    assert "no such file" in _err(capsys)[0]
    assert main(["drift", "estimate", str(tmp_path / "a.npy"), "--pixel-size-nm", "-1"]) == 2
    assert "--pixel-size-nm" in _err(capsys)[0]


def test_image_smaller_than_block(tmp_path, capsys):
    np.save(tmp_path / "s.npy", np.random.default_rng(1).normal(size=(3, 40, 40)))
    assert main(["drift", "estimate", str(tmp_path / "s.npy"), "--block", "64", "--out", str(tmp_path)]) == 2
    assert "smaller than one extended block" in _err(capsys)[0]


def test_predict_bad_csv(tmp_path, capsys):
    (tmp_path / "d.csv").write_text("a,b\n1,2\n")
    assert main(["drift", "predict", str(tmp_path / "d.csv")]) == 2
    assert "missing columns" in _err(capsys)[0]


# ---------------------------------------------------------------- real data (skipped when absent)

@pytest.mark.parametrize("rel, n, px_nm", [
    ("afmreader-0.0.7/sample_0.h5-jpk", 4, (1.171875, 1.171875)),
    ("playnano-0.1.0/asd_sample_0.asd", 32, (0.5, 0.5)),
], ids=["h5jpk", "asd_lattice"])
def test_real_files_metadata(rel, n, px_nm):
    from nanoctl.drift.io import load_stack

    s = load_stack(_real(rel))
    assert s.frames.shape[0] == n
    np.testing.assert_allclose(np.array(s.pixel_size) * 1e9, px_nm, rtol=1e-6)
    assert s.t is not None and np.all(np.diff(s.t) > 0)


def test_real_spm_anisotropic_pixels_and_times(tmp_path):
    from nanoctl.drift.io import load_stack

    files = [_real(f"playnano-0.1.0/spm_folder_0/000.{k}") for k in (102, 103, 104, 105)]
    s = load_stack(files)
    # header Scan Size 1 um, 256 lines x 512 samples: 3.906 nm (y) x 1.953 nm (x)
    np.testing.assert_allclose(np.array(s.pixel_size) * 1e9, [1000 / 256, 1000 / 512], rtol=1e-6)
    np.testing.assert_allclose(s.t, [0, 11, 21, 32])  # header \Date 13:59:45, :56, 14:00:06, :17


def test_real_si7x7_pair_large_lattice_shift(tmp_path):
    a = _real("ethz-micro_matlab_nanonis/Si_7x7_028.sxm")
    b = _real("ethz-micro_matlab_nanonis/Si_7x7_032.sxm")
    assert main(["drift", "estimate", str(a), str(b), "--out", str(tmp_path), "--quiet"]) == 0
    r = _read(tmp_path / "drift.csv")[1]
    # MANIFEST: skimage's registration shift 028 -> 032 is (-55.75, -10.75) px (confirmed by exhaustive NCC);
    # that is the shift undoing the motion, so the features moved by (+55.75, +10.75) px. A lattice cell
    # is ~13.6 px, so a wrong candidate would be off by >= 13 px.
    assert float(r["dy_px"]) == pytest.approx(55.75, abs=0.5)
    assert float(r["dx_px"]) == pytest.approx(10.75, abs=0.5)


def test_real_asd_blank_frames_reported(tmp_path, capsys):
    p = _real("afmreader-0.0.7/extra_sample.asd")
    assert main(["drift", "estimate", str(p), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "no drift value" in out
    rows = _read(tmp_path / "drift.csv")
    assert len(rows) == 64
    # MANIFEST: frames 0-2 blank, 63 blank -> no number
    assert all(rows[k]["dx_px"] == "nan" for k in (0, 1, 2, 63))
    assert sum(r["dx_px"] != "nan" for r in rows) >= 55


def test_predict_with_temperature_file(sim_stack, tmp_path):
    path, seq = sim_stack
    assert main(["drift", "estimate", str(path), "--interval-s", "256", "--pixel-size-nm", "1,2", "--out",
                 str(tmp_path), "--quiet"]) == 0
    tf = tmp_path / "temp.csv"
    tf.write_text("time_s,temperature_K\n" + "\n".join(f"{256 * k},{295 + 0.01 * k}" for k in range(6)) + "\n")
    assert main(["drift", "predict", str(tmp_path / "drift.csv"), "--temperature", str(tf), "--out",
                 str(tmp_path), "--quiet"]) == 0
    rows = _read(tmp_path / "predictions.csv")
    assert "nn_temperature_dx_nm" in rows[0]
    (tmp_path / "bad.csv").write_text("1\n2\n")  # 2 temperatures for 6 frames
    assert main(["drift", "predict", str(tmp_path / "drift.csv"), "--temperature", str(tmp_path / "bad.csv"),
                 "--out", str(tmp_path)]) == 2


def test_estimate_multipage_tiff_and_single_frame_files(sim_stack, tmp_path):
    import tifffile

    path, seq = sim_stack
    tifffile.imwrite(tmp_path / "stack.tif", seq.frames.astype(np.float32))
    assert main(["drift", "estimate", str(tmp_path / "stack.tif"), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    ra = _read(tmp_path / "a" / "drift.csv")
    for k in range(3):
        np.save(tmp_path / f"f{k}.npy", seq.frames[k])
    assert main(["drift", "estimate", *(str(tmp_path / f"f{k}.npy") for k in range(3)), "--out", str(tmp_path / "b"),
                 "--quiet"]) == 0
    rb = _read(tmp_path / "b" / "drift.csv")
    np.testing.assert_allclose([float(r["dx_px"]) for r in ra[:3]], [float(r["dx_px"]) for r in rb], atol=0.02)
    np.testing.assert_allclose([float(r["dx_px"]) for r in ra], seq.drift_px[:, 1], atol=0.15)
    assert ra[1]["dx_nm"] == "nan"  # no pixel size in a plain TIFF and none given
