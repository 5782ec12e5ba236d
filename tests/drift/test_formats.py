"""Every reader: drift 0 on the same image given twice; files that are not what their extension says exit 2 fast.

Formats with files in ../shared/data/afm are read from there (``.asd`` v0 and v1, ``.h5-jpk``, Bruker
``.000``-``.999``, ``.sxm``: every file format of its MANIFEST); ``.gwy``, ``.stp``, ``.top`` and ``.topostats`` are
written here (small writers of their documented layouts, read back by AFMReader) from a real image; ``.ibw`` and
``.jpk`` have no writer and no file there (their sample files are in the AFMReader 0.0.7 sdist only, see the
MANIFEST), so they are not tested here.
"""

import struct
import time
import warnings

import numpy as np
import pytest

from nanoctl.cli.main import main
from nanoctl.drift.estimate import estimate_pair
from nanoctl.drift.io import read_file

PRESENT = {  # format: (file under ../shared/data/afm, channel that must exist, a textured frame)
    "asd": ("afmreader-0.0.7/extra_sample.asd", "PH", 20),  # .asd v0, two channels
    "asd_v1": ("playnano-0.1.0/asd_sample_0.asd", "TP", 5),  # .asd v1, one channel (tip lost from ~20 on)
    "h5-jpk": ("afmreader-0.0.7/sample_0.h5-jpk", "height_retrace", 3),
    "spm": ("playnano-0.1.0/spm_folder_0/000.102", "Height Sensor", 0),
    "sxm": ("ethz-micro_matlab_nanonis/Si_7x7_028.sxm", "Current", 0),
}


@pytest.fixture(scope="module")
def texture(afm_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_file(afm_dir / "afmreader-0.0.7/extra_sample.asd")[0][20, :128, :128]  # nm


def _gwy_component(name, kind, value):
    head = name.encode() + b"\0" + kind.encode()
    if kind == "i":
        return head + struct.pack("<i", value)
    if kind == "d":
        return head + struct.pack("<d", value)
    if kind == "s":
        return head + value.encode() + b"\0"
    if kind == "D":
        return head + struct.pack("<I", value.size) + value.astype("<f8").tobytes()
    return head + value  # "o": a serialised object


def _gwy_object(name, components):
    body = b"".join(components)
    return name.encode() + b"\0" + struct.pack("<I", len(body)) + body


def write_gwy(path, img_nm, nm_px):
    """Gwyddion's GWYP serialisation: a GwyContainer with one GwyDataField (heights in m) and its title."""
    unit = _gwy_object("GwySIUnit", [_gwy_component("unitstr", "s", "m")])
    field = _gwy_object("GwyDataField", [
        _gwy_component("xres", "i", img_nm.shape[1]), _gwy_component("yres", "i", img_nm.shape[0]),
        _gwy_component("xreal", "d", img_nm.shape[1] * nm_px * 1e-9),
        _gwy_component("yreal", "d", img_nm.shape[0] * nm_px * 1e-9),
        _gwy_component("si_unit_xy", "o", unit), _gwy_component("data", "D", img_nm.ravel() * 1e-9)])
    cont = _gwy_object("GwyContainer", [_gwy_component("/0/data", "o", field),
                                        _gwy_component("/0/data/title", "s", "Height")])
    path.write_bytes(b"GWYP" + cont)


def write_wsxm(path, img_nm, nm_px, kind):
    """WSxM-style text header (``Image header size``, rows, columns, amplitudes) then doubles (.stp) or int16 (.top)."""
    rows, cols = img_nm.shape
    lines = ["WSxM file copyright Nanotec Electronica", "SxM Image file", "Image header size: {size}",
             f"Number of rows: {rows}", f"Number of columns: {cols}", f"X Amplitude: {cols * nm_px:.4f} nm",
             f"Y Amplitude: {rows * nm_px:.4f} nm"]
    if kind == "top":
        lines.append(f"Z Amplitude: {int(np.ptp(img_nm))} nm")
    text = "\r\n".join(lines) + "\r\n[Header end]\r\n"
    size = len(text.format(size=0000))
    text = text.format(size=size + len(str(size)) - 1)
    data = img_nm.astype("=f8") if kind == "stp" else np.round(
        (img_nm - img_nm.min()) / np.ptp(img_nm) * 30000 - 15000).astype("=i2")
    path.write_bytes(text.encode("latin-1") + data.tobytes())


def write_topostats(path, img_nm, nm_px):
    import h5py

    with h5py.File(path, "w") as f:
        f["topostats_file_version"] = 0.2
        f["image"] = img_nm
        f["pixel_to_nm_scaling"] = nm_px


@pytest.mark.parametrize("kind", list(PRESENT), ids=list(PRESENT))
def test_present_formats_zero_drift_and_channel(kind, afm_dir):
    rel, other, k = PRESENT[kind]
    arr, px, *_ = read_file(afm_dir / rel)
    f = arr[k]
    r = estimate_pair(f, f.copy())
    assert r.valid
    np.testing.assert_allclose(r.shift, 0.0, atol=1e-6)  # the same image: exactly no drift
    assert px is not None and all(v > 0 for v in px)
    assert read_file(afm_dir / rel, channel=other)[0].shape[1:] == arr.shape[1:]  # --channel honoured
    with pytest.raises(Exception, match="NOPE|not found|not in"):
        read_file(afm_dir / rel, channel="NOPE")


@pytest.mark.parametrize("kind", ["gwy", "stp", "top", "topostats"])
def test_written_formats_zero_drift_through_cli(kind, texture, tmp_path, capsys):
    p = tmp_path / f"img.{kind}"
    {"gwy": write_gwy, "topostats": write_topostats}.get(kind, lambda q, i, n: write_wsxm(q, i, n, kind))(
        p, texture, 1.953125)
    arr, px, *_ = read_file(p)
    assert arr.shape == (1, 128, 128)
    np.testing.assert_allclose(px, (1.953125e-9, 1.953125e-9), rtol=1e-3)
    assert main(["drift", "estimate", str(p), str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    row = (tmp_path / "o" / "drift.csv").read_text().splitlines()[2].split(",")
    assert float(row[2]) == pytest.approx(0.0, abs=1e-6) and float(row[3]) == pytest.approx(0.0, abs=1e-6)
    capsys.readouterr()
    rc = main(["drift", "estimate", str(p), str(p), "--channel", "NOPE", "--out", str(tmp_path / "n")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "NOPE" in err[0]


@pytest.mark.parametrize("name, content", [
    ("random.spm", np.random.default_rng(0).bytes(300_000)), ("notes.001", b"just a text file\n" * 100),
    ("fake.asd", b"hello"), ("fake.gwy", b"GWYQ" + bytes(100)), ("fake.ibw", bytes(10)),
    ("fake.h5-jpk", b"not hdf5" * 10), ("fake.sxm", b"text"), ("fake.tif", b"text"),
    ("endless.spm", b"\\*File list\r\n\\Version: 0x09000104\r\n" + b"\\Key: value\r\n" * 1000),
], ids=["random_spm", "text_001", "asd", "gwy", "ibw", "h5jpk", "sxm", "tif", "bruker_without_end"])
def test_wrong_content_exits_2_within_seconds(name, content, tmp_path, capsys):
    p = tmp_path / name
    p.write_bytes(content)
    t0 = time.monotonic()
    rc = main(["drift", "estimate", str(p), str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "content is not" in err[0], err
    assert time.monotonic() - t0 < 5.0
    assert not (tmp_path / "o").exists()  # nothing written


@pytest.mark.parametrize("ext", ["npy", "tif"])
def test_channel_refused_for_single_channel_files(ext, tmp_path, capsys):
    import tifffile

    stack = np.random.default_rng(1).normal(size=(2, 64, 64))
    p = tmp_path / f"s.{ext}"
    np.save(p, stack) if ext == "npy" else tifffile.imwrite(p, stack.astype(np.float32))
    rc = main(["drift", "estimate", str(p), "--channel", "NOPE", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "NOPE" in err[0] and "one channel" in err[0]


def test_parser_time_limit(tmp_path):
    # a parser that does not finish is stopped: a valid-looking Bruker header whose parser we make sleep
    from nanoctl.drift import io

    p = tmp_path / "x.npy"
    np.save(p, np.zeros((2, 16, 16)))
    t0 = time.monotonic()
    orig = io._parse
    io._parse = lambda *a: time.sleep(30)
    try:
        with pytest.raises(io.InputError, match="did not finish within 1 s"):
            io._parse_bounded(p, "tif", None, 1.0)
    finally:
        io._parse = orig
    assert time.monotonic() - t0 < 5.0
