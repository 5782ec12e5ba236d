"""Every reader: drift 0 on the same image given twice; files that are not what their extension says exit 2 fast.

Formats with files in ../shared/data/afm are read from there (``.asd`` v0 and v1, ``.h5-jpk``, Bruker
``.000``-``.999``, ``.sxm``: every file format of its MANIFEST); ``.gwy``, ``.stp``, ``.top``, ``.topostats``,
``.ibw`` and ``.jpk`` are written here (small writers of their documented layouts, read back by AFMReader) from a
real image. ``.ibw`` and ``.jpk`` are also checked on a known shift (an exact Fourier shift of a real image,
measured through the CLI), on non-square pixels, and damaged (cut, or a real header on random bytes). Their
writers were checked against the real ``sample_0.ibw`` / ``sample_0.jpk`` of the AFMReader 0.0.7 sdist (PyPI,
55 MB, not in the repository): ``test_writers_match_the_sdist_files`` runs where ``NANOCTL_AFMREADER_SDIST``
names its ``tests/resources`` folder and is skipped elsewhere.
"""
import gc
import struct
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import tifffile
from scipy.ndimage import fourier_shift

from nanoctl.cli.main import main
from nanoctl.drift.estimate import estimate_pair
from nanoctl.drift.io import load_stack, read_file
from nanoctl.errors import InputError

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


@pytest.fixture(scope="module")
def shifted_pair(afm_dir):
    """The same real 128 x 128 area twice, the second moved by an exact Fourier shift of (dy, dx) = SHIFT px.

    The shift is applied to a 160 x 160 area and both frames are cut 16 px inside it, so the moved frame has no
    wrapped-around border.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        big = read_file(afm_dir / "afmreader-0.0.7/extra_sample.asd")[0][20, :160, :160]
    moved = np.fft.ifft2(fourier_shift(np.fft.fft2(big), SHIFT)).real
    return big[16:144, 16:144], moved[16:144, 16:144]


SHIFT = (1.25, -0.75)  # [px] (dy, dx) of the known-shift pair
PX_YX = (3.90625e-9, 1.953125e-9)  # [m] non-square pixels of the written .ibw / .jpk: y twice x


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


def write_ibw(path, channels, *, fast_m, slow_m):
    """Igor binary wave version 5 as Asylum Research writes an image (Igor TN003; read by igor2 as AFMReader does).

    ``channels`` maps a layer label (``HeightTracee``, ...) to an image ``(rows, cols)`` in nm. Layout: version
    (int16) and BinHeader5 (64 bytes), WaveHeader5 (320 bytes), the float32 data in Igor's column-major order
    with dimensions (fast x, slow y, layer), the note, then the layer labels (32 bytes each, the first one the
    label of the layer dimension itself). The note carries the ``Key: value`` lines that AFMReader reads
    (``FastScanSize``, ``SlowScanSize`` in m), separated by ``\\r``. AFMReader returns
    ``flipud(wData[:, :, k].T) * 1e9``, so layer k holds ``flipud(image).T * 1e-9``.

    Checked by hand on 2026-12-16 against the AFMReader 0.0.7 sdist's ``tests/resources/sample_0.ibw``
    (``test_writers_match_the_sdist_files`` repeats it where ``NANOCTL_AFMREADER_SDIST`` names that folder):
    the fields set here are those the real file has non-zero apart from the ones TN003 marks "used in memory
    only, write zero" (``next``, ``dFolder``, ``dimLabels``, ``waveNoteH``, ``whUnused``, ``aModified``,
    ``wModified``, ``swModified``, ``depID``, ``whpad4``): bin header ``checksum`` (the int16 sum of the first
    384 bytes is 0 in both), ``wfmSize`` = 320 + data bytes, ``noteSize``, ``dimLabelsSize`` = (0, 0, 32 (n + 1),
    0); wave header ``creationDate``, ``modDate``, ``npnts``, ``type`` 2 (float32), ``whVersion`` 1, ``bname``,
    ``nDim`` = (cols, rows, n, 0), ``sfA`` = (FastScanSize / (cols - 1), SlowScanSize / (rows - 1), 1, 1) (the
    real file: 8e-7 / 511 = 1.5656e-9), ``dimUnits`` ``m`` for x and y; little-endian. Rewriting the real file's
    8 layers with this writer gives the same channel list, bit-identical images and the same 1.5625 nm/px
    through AFMReader.
    """
    names = list(channels)
    rows, cols = next(iter(channels.values())).shape
    data = np.stack([np.flipud(np.asarray(channels[k], float)).T * 1e-9 for k in names], axis=2).astype("<f4")
    note = (f"ScanSize: {float(fast_m)!r}\rFastScanSize: {float(fast_m)!r}\rSlowScanSize: {float(slow_m)!r}\r"
            f"ScanPoints: {cols}\r"
            f"ScanLines: {rows}\rImagingMode: 1\r").encode()
    labels = b"".join(k.encode().ljust(32, b"\0") for k in ["", *names])
    head = bytearray(384)
    struct.pack_into("<hhiiii4i4i", head, 0, 5, 0, 320 + data.nbytes, 0, len(note), 0, 0, 0, 0, 0,
                     0, 0, len(labels), 0)  # version, checksum, wfmSize, formulaSize, noteSize, dataEUnitsSize,
    # dimEUnitsSize[4], dimLabelsSize[4]; then sIndicesSize and the two optionsSizes stay 0
    w = 64  # WaveHeader5 (TN003 offsets)
    stamp = 3_850_000_000  # [s since 1904] Igor's DateTime
    struct.pack_into("<IIih", head, w + 4, stamp, stamp, data.size, 2)  # creationDate, modDate, npnts, NT_FP32
    struct.pack_into("<h32s", head, w + 26, 1, path.stem.encode()[:31])  # whVersion, bname
    struct.pack_into("<4i4d", head, w + 68, cols, rows, len(names), 0, fast_m / (cols - 1), slow_m / (rows - 1),
                     1.0, 1.0)  # nDim, sfA (sfB stays 0)
    head[w + 152] = head[w + 156] = ord("m")  # dimUnits of x and y
    # checksum: the 16-bit words of the bin and wave headers sum to 0 (TN003)
    struct.pack_into("<H", head, 2, -int(np.frombuffer(bytes(head), "<u2").sum(dtype=np.int64)) % 65536)
    path.write_bytes(bytes(head) + data.tobytes(order="F") + note + labels)


_JPK_SLOTS = (  # (slot, calibration, parent, description, unit) of a JPK height page, as in the real file
    ("raw", "AbsoluteCalibration", None, "Raw data", None), ("volts", "RelativeCalibration", "raw", "Volts", "V"),
    ("nominal", "RelativeCalibration", "volts", "Nominal height", "m"),
    ("calibrated", "RelativeCalibration", "nominal", "Calibrated height", "m"))


def write_jpk(path, channels, *, fast_m, slow_m, start=None):
    """JPK TIFF (big-endian): a thumbnail page with the scan grid, then one int32 page per channel.

    ``channels`` maps AFMReader's channel names (``height_trace``, ``height_retrace``, ...) to images
    ``(rows, cols)`` in nm. Tags, as AFMReader 0.0.7's ``default_config.yaml`` names them: page 0 Grid-uLength
    32834, Grid-vLength 32835 (double, m), Grid-iLength 32838, Grid-jLength 32839 (int32, px); each channel page
    channel name 32848, trace (0) / retrace (1) 32849 (int16), the number of slots 32896 (int32), the default
    slot 32897, and per slot ``s`` (tags ``32912 + 48 s`` on): name (+0), calibration (+1), parent slot (+2),
    description (+16), encoder (+17), unit (+18), scaling type (+19), multiplier (+20) and offset (+21,
    double). AFMReader maps the page's raw int32 through the default slot's multiplier and offset, flips the rows and turns m into
    nm for height, so the page holds ``round((flipud(image) 1e-9 - offset) / multiplier)``, with the
    multiplier that spreads the image over the int32 range: it reads back within 2e-10 of its range.

    Checked by hand on 2026-12-16 against the AFMReader 0.0.7 sdist's ``tests/resources/sample_0.jpk``
    (``test_writers_match_the_sdist_files`` repeats it where ``NANOCTL_AFMREADER_SDIST`` names that folder):
    the real file is a big-endian classic TIFF with a 64 x 64 uint8 thumbnail page carrying these grid tags
    with these TIFF types, and 10 int32 channel pages (5 channels, retrace then trace) whose height pages have
    these four slots (raw, volts, nominal, calibrated; default calibrated) with these tag numbers and types;
    rewriting its height and measuredHeight pages with this writer, AFMReader gives the same channel names,
    the same 1.2770 nm/px and the same images within 2e-10 of their range. ``start`` (a string such as the real
    file's ``2017-01-16 16:00:32.334 GMT``) is written as the StartDate tag 32771 of page 0, where the real file has it.
    """
    rows, cols = next(iter(channels.values())).shape
    grid = [(32834, 12, 1, fast_m, True), (32835, 12, 1, slow_m, True), (32838, 9, 1, cols, True),
            (32839, 9, 1, rows, True), (32848, 2, 0, "thumbnail", True)]
    if start is not None:
        grid.append((32771, 2, 0, start, True))
    with tifffile.TiffWriter(path, byteorder=">") as tw:
        tw.write(np.zeros((64, 64), np.uint8), photometric="minisblack", metadata=None, software=False,
                 extratags=grid)
        for name, img in channels.items():
            ch, direction = name.rsplit("_", 1)
            z = np.flipud(np.asarray(img, float)) * 1e-9  # [m]
            offset = (z.max() + z.min()) / 2
            mult = max(z.max() - z.min(), 1e-30) / (2 ** 32 - 2)
            raw = np.round((z - offset) / mult).astype(">i4")
            tags = [(32848, 2, 0, ch, True), (32849, 8, 1, int(direction == "retrace"), True),
                    (32850, 2, 0, ch.capitalize(), True), (32851, 2, 0, f"channel.name : {ch}", True),
                    (32896, 9, 1, len(_JPK_SLOTS), True), (32897, 2, 0, _JPK_SLOTS[-1][0], True)]
            for s, (slot, calib, parent, what, unit) in enumerate(_JPK_SLOTS):
                base = 32912 + 48 * s
                tags += [(base, 2, 0, slot, True), (base + 1, 2, 0, calib, True)]
                tags += [] if parent is None else [(base + 2, 2, 0, parent, True)]
                tags += [(base + 16, 2, 0, what, True), (base + 17, 2, 0, "SignedInteger", True)]
                tags += [] if unit is None else [(base + 18, 2, 0, unit, True)]
                if s == 0:
                    tags += [(base + 19, 2, 0, "NullScaling", True)]
                else:  # only the default slot's pair matters to AFMReader; the others are kept consistent
                    m_s, o_s = (mult, offset) if s == len(_JPK_SLOTS) - 1 else (1.0, 0.0)
                    tags += [(base + 19, 2, 0, "LinearScaling", True), (base + 20, 12, 1, m_s, True),
                             (base + 21, 12, 1, o_s, True)]
            tw.write(raw, photometric="minisblack", metadata=None, software=False, extratags=tags)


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


WRITERS = {"ibw": (write_ibw, "HeightTracee", "ZSensorRetrace"), "jpk": (write_jpk, "height_trace", "height_retrace")}


def _write(kind, path, img, other=None):
    """Write ``img`` as the default channel of ``kind`` (and ``other``, or a copy, as the second), pixels PX_YX."""
    write, default, second = WRITERS[kind]
    rows, cols = img.shape
    write(path, {default: img, second: img if other is None else other}, fast_m=cols * PX_YX[1],
          slow_m=rows * PX_YX[0])


def _afmreader(kind, path, channel):
    """AFMReader's own loader, in this process (its .jpk loader leaves the TIFF open: a ResourceWarning)."""
    from AFMReader.ibw import load_ibw
    from AFMReader.jpk import load_jpk
    from loguru import logger

    logger.disable("AFMReader")  # its INFO lines
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResourceWarning)
        img, nm_px = (load_ibw if kind == "ibw" else load_jpk)(path, channel=channel)
        gc.collect()
    return np.asarray(img), float(nm_px)


@pytest.mark.parametrize("kind", list(WRITERS))
def test_ibw_jpk_writers_read_back_exactly(kind, texture, tmp_path):
    img = texture[:96]  # 96 rows x 128 columns: the axes cannot be swapped unnoticed
    other = 0.5 * img[::-1] + 3.0
    p = tmp_path / f"img.{kind}"
    _write(kind, p, img, other)
    _, default, second = WRITERS[kind]
    a, nm_px = _afmreader(kind, p, default)
    b, _ = _afmreader(kind, p, second)
    if kind == "ibw":  # float32 in m: two float32 roundings (write, and AFMReader's * 1e9)
        np.testing.assert_allclose(a, img, rtol=3e-7, atol=0)
        np.testing.assert_allclose(b, other, rtol=3e-7, atol=0)
        # AFMReader's own scale: SlowScanSize over the wave's first (fast) dimension, 96 * 3.906 / 128 nm
        assert nm_px == pytest.approx(96 * 3.90625 / 128, rel=1e-12)
    else:  # int32 over the image's range: half a step, ptp / (2^32 - 2) / 2 = 1.2e-10 ptp
        np.testing.assert_allclose(a, img, rtol=0, atol=2e-10 * np.ptp(img))
        np.testing.assert_allclose(b, other, rtol=0, atol=2e-10 * np.ptp(other))
        assert nm_px == pytest.approx(1.953125, rel=1e-12)  # AFMReader's own scale: the fast axis only
    # ours: (y, x) from the metadata itself
    arr, px, *_ = read_file(p)
    assert arr.shape == (1, 96, 128)
    np.testing.assert_allclose(px, PX_YX, rtol=1e-12)
    np.testing.assert_array_equal(read_file(p, channel=second)[0][0], b)  # --channel honoured
    with pytest.raises(InputError, match=f"'NOPE' not in .{kind} channel list: .*{second}"):
        read_file(p, channel="NOPE")


def _csv_row(out, k=1):
    row = (out / "drift.csv").read_text().splitlines()[1 + k].split(",")
    return float(row[2]), float(row[3])  # dx_px, dy_px


@pytest.mark.parametrize("kind", list(WRITERS))
def test_ibw_jpk_zero_drift_and_known_shift_through_cli(kind, shifted_pair, tmp_path, capsys):
    a, b = shifted_pair
    pa, pb = tmp_path / f"a.{kind}", tmp_path / f"b.{kind}"
    _write(kind, pa, a)
    _write(kind, pb, b)
    assert main(["drift", "estimate", str(pa), str(pa), "--out", str(tmp_path / "same"), "--quiet"]) == 0
    assert _csv_row(tmp_path / "same") == (pytest.approx(0.0, abs=1e-6), pytest.approx(0.0, abs=1e-6))
    assert main(["drift", "estimate", str(pa), str(pb), "--out", str(tmp_path / "moved"), "--quiet"]) == 0
    dx, dy = _csv_row(tmp_path / "moved")
    assert abs(dy - SHIFT[0]) <= 0.05 and abs(dx - SHIFT[1]) <= 0.05, (dy, dx)
    row = (tmp_path / "moved" / "drift.csv").read_text().splitlines()[2].split(",")
    assert float(row[4]) == pytest.approx(dx * 1.953125, rel=1e-5)  # dx_nm (6 digits): the x pixel
    assert float(row[5]) == pytest.approx(dy * 3.90625, rel=1e-5)  # dy_nm: the y pixel, twice as long
    capsys.readouterr()
    rc = main(["drift", "estimate", str(pa), str(pb), "--channel", "NOPE", "--out", str(tmp_path / "n")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "NOPE" in err[0]


def test_jpk_frame_times_from_start_date(shifted_pair, tmp_path):
    # a folder of single-frame .jpk files: each frame's time is its StartDate tag (AFMReader reads none), written
    # here 12.5 s and 40.25 s after the first (milliseconds in the string, as in the real sdist file)
    a, b = shifted_pair
    paths = []
    for k, (img, start) in enumerate([(a, "2017-01-16 16:00:32.334 GMT"), (b, "2017-01-16 16:00:44.834 GMT"),
                                      (a, "2017-01-16 16:01:12.584 GMT")]):
        paths.append(tmp_path / f"f{k}.jpk")
        write_jpk(paths[-1], {"height_trace": img, "height_retrace": img}, fast_m=img.shape[1] * PX_YX[1],
                  slow_m=img.shape[0] * PX_YX[0], start=start)
    st = load_stack(paths)
    np.testing.assert_allclose(st.t, [0.0, 12.5, 40.25], atol=1e-6)
    assert "f1.jpk: frame time from the StartDate tag" in st.notes
    assert main(["drift", "estimate", *map(str, paths), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    times = [float(r.split(",")[1]) for r in (tmp_path / "o" / "drift.csv").read_text().splitlines()[1:]]
    assert times == pytest.approx([0.0, 12.5, 40.25], abs=1e-3)
    write_jpk(tmp_path / "none.jpk", {"height_trace": a, "height_retrace": a}, fast_m=a.shape[1] * PX_YX[1],
              slow_m=a.shape[0] * PX_YX[0])
    assert read_file(tmp_path / "none.jpk")[2] is None  # no StartDate: no time


def _sdist_resources():
    """The AFMReader 0.0.7 sdist's ``tests/resources`` folder, named by ``NANOCTL_AFMREADER_SDIST`` (else skip)."""
    import os

    d = os.environ.get("NANOCTL_AFMREADER_SDIST")
    if not d or not (Path(d) / "sample_0.ibw").is_file():
        pytest.skip("set NANOCTL_AFMREADER_SDIST to the AFMReader 0.0.7 sdist's tests/resources (see the MANIFEST)")
    return Path(d)


MEMORY_ONLY = {"next", "dFolder", "dimLabels", "waveNoteH", "whUnused", "aModified", "wModified", "swModified",
               "depID", "whpad4"}  # WaveHeader5 fields TN003 marks "used in memory only; write zero"


def _nonzero(header):
    return {k for k, v in header.items() if np.any(np.asarray(v) != (b"" if np.asarray(v).dtype.kind == "S" else 0))}


def test_writers_match_the_sdist_files(tmp_path):
    # by hand, with the sdist (PyPI, 55 MB, not in the repository): the real sample_0.ibw and sample_0.jpk
    # give drift 0 on the same image given twice and honour --channel; each writer, fed the real file's
    # images and scan size, sets the header fields / tags the real file has and AFMReader reads both alike
    from igor2 import binarywave

    res = _sdist_resources()
    real_ibw, real_jpk = res / "sample_0.ibw", res / "sample_0.jpk"
    for p, other, shape, px in [(real_ibw, "ZSensorRetrace", (512, 512), 1.5625e-9),
                                (real_jpk, "height_retrace", (256, 256), 3.2691651420070083e-07 / 256)]:
        arr, got_px, *_ = read_file(p)
        assert arr.shape == (1, *shape)
        np.testing.assert_allclose(got_px, (px, px), rtol=1e-12)
        r = estimate_pair(arr[0], arr[0].copy())
        assert r.valid
        np.testing.assert_allclose(r.shift, 0.0, atol=1e-6)  # measured: below 1e-9 px
        assert read_file(p, channel=other)[0].shape == arr.shape
        with pytest.raises(InputError, match="'NOPE' not in"):
            read_file(p, channel="NOPE")
    # .ibw: the real file's 8 layers rewritten
    wave = binarywave.load(real_ibw)["wave"]
    labels = [x.decode() for x in wave["labels"][2] if x]
    layers = {k: _afmreader("ibw", real_ibw, k)[0] for k in labels}
    mine_p = tmp_path / "sample_0.ibw"
    write_ibw(mine_p, layers, fast_m=8e-7, slow_m=8e-7)  # the note's FastScanSize and SlowScanSize
    mine = binarywave.load(mine_p)["wave"]
    for part in ("bin_header", "wave_header"):
        assert _nonzero(mine[part]) == _nonzero(wave[part]) - MEMORY_ONLY, part
    for part, key in [("bin_header", "wfmSize"), ("bin_header", "dimLabelsSize"), ("wave_header", "nDim"),
                      ("wave_header", "type"), ("wave_header", "dimUnits")]:
        np.testing.assert_array_equal(mine[part][key], wave[part][key])
    np.testing.assert_allclose(mine["wave_header"]["sfA"], wave["wave_header"]["sfA"], rtol=1e-15)  # 8e-7 / 511
    assert mine["labels"] == wave["labels"]
    for k in labels:
        a, pa = _afmreader("ibw", real_ibw, k)
        b, pb = _afmreader("ibw", mine_p, k)
        np.testing.assert_array_equal(a, b)
        assert pa == pb == 1.5625
    # .jpk: its height and measuredHeight pages rewritten
    import tifffile as tf

    names = ["height_trace", "height_retrace", "measuredHeight_trace", "measuredHeight_retrace"]
    pages = {k: _afmreader("jpk", real_jpk, k)[0] for k in names}
    with tf.TiffFile(real_jpk) as t:
        u, v = t.pages[0].tags[32834].value, t.pages[0].tags[32835].value
        real_tags = [{g.code: g.dtype for g in pg.tags} for pg in t.pages]
        real_order = t.byteorder
    mine_p = tmp_path / "sample_0.jpk"
    write_jpk(mine_p, pages, fast_m=u, slow_m=v)
    with tf.TiffFile(mine_p) as t:
        mine_tags = [{g.code: g.dtype for g in pg.tags} for pg in t.pages]
        assert t.byteorder == real_order == ">" and not t.is_bigtiff
    baseline = {282, 283, 296}  # X/YResolution, ResolutionUnit: tifffile always writes them; AFMReader ignores them
    for c in (*sorted(_JPK_GRID), 32848):
        assert mine_tags[0][c] == real_tags[0][c], c
    assert set(mine_tags[2]) - baseline == set(real_tags[1])  # height retrace: the same tags of the same types
    assert all(mine_tags[2][c] == real_tags[1][c] for c in real_tags[1])
    for k in names:
        a, pa = _afmreader("jpk", real_jpk, k)
        b, pb = _afmreader("jpk", mine_p, k)
        np.testing.assert_allclose(b, a, rtol=0, atol=2e-10 * np.ptp(a))
        assert pa == pb


_JPK_GRID = (32834, 32835, 32838, 32839)


def _tiff_bytes(**kw):
    import io

    buf = io.BytesIO()
    tifffile.imwrite(buf, np.zeros((2, 32, 32), np.float32), **kw)
    return buf.getvalue()


@pytest.mark.parametrize("name, content", [
    ("random.spm", np.random.default_rng(0).bytes(300_000)), ("notes.001", b"just a text file\n" * 100),
    ("fake.asd", b"hello"), ("fake.gwy", b"GWYQ" + bytes(100)), ("fake.ibw", bytes(10)),
    ("fake.h5-jpk", b"not hdf5" * 10), ("fake.sxm", b"text"), ("fake.tif", b"text"),
    ("endless.spm", b"\\*File list\r\n\\Version: 0x09000104\r\n" + b"\\Key: value\r\n" * 1000),
    ("plain_tiff.jpk", _tiff_bytes()), ("tiff_as.ibw", _tiff_bytes()), ("text.jpk", b"text" * 100),
    ("random.ibw", np.random.default_rng(1).bytes(10_000)),
], ids=["random_spm", "text_001", "asd", "gwy", "ibw", "h5jpk", "sxm", "tif", "bruker_without_end",
        "jpk_plain_tiff", "ibw_tiff", "jpk_text", "ibw_random"])
def test_wrong_content_exits_2_within_seconds(name, content, tmp_path, capsys):
    p = tmp_path / name
    p.write_bytes(content)
    t0 = time.monotonic()
    rc = main(["drift", "estimate", str(p), str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "content is not" in err[0], err
    assert time.monotonic() - t0 < 5.0
    assert not (tmp_path / "o").exists()  # nothing written


DAMAGE = {"truncated": lambda b: b[: len(b) // 2], "truncated_1k": lambda b: b[:1000],
          "random_body": lambda b: b[:384] + np.random.default_rng(2).bytes(len(b) // 2)}


def _damaged(kind, damage, img, path):
    _write(kind, path, img)
    path.write_bytes(DAMAGE[damage](path.read_bytes()))
    return path


@pytest.mark.parametrize("kind, damage", [
    ("ibw", "truncated"), ("ibw", "random_body"), ("jpk", "truncated"), ("jpk", "truncated_1k"),
])
def test_damaged_ibw_jpk_exit_2_within_seconds(kind, damage, texture, tmp_path, capsys):
    # the file passes the content check (a real header) and fails in the reader
    p = _damaged(kind, damage, texture, tmp_path / f"bad.{kind}")
    t0 = time.monotonic()
    rc = main(["drift", "estimate", str(p), str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and f"cannot read as {kind}" in err[0], err
    assert time.monotonic() - t0 < 5.0
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kind, damage", [("ibw", "random_body"), ("jpk", "truncated_1k")])
def test_damaged_file_gives_the_user_one_short_line(kind, damage, texture, tmp_path):
    # as a user runs it, in a fresh interpreter: the readers log to stderr (igor2 the whole data buffer it
    # could not reshape, 290 kB on one line; tifffile 68 warnings on the cut TIFF), which an in-process test
    # does not see (pytest's own logging handlers take the records)
    import os
    import subprocess
    import sys

    p = _damaged(kind, damage, texture, tmp_path / f"bad.{kind}")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src"), "OMP_NUM_THREADS": "1"}
    res = subprocess.run([sys.executable, "-m", "nanoctl", "drift", "estimate", str(p), str(p), "--out",
                          str(tmp_path / "o")], capture_output=True, text=True, env=env, timeout=60, check=False)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and res.stdout == "", res.stdout
    assert len(lines) == 1 and lines[0].startswith("nanoctl: error:") and len(lines[0]) < 700, res.stderr[:2000]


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
