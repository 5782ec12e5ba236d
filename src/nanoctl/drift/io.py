"""Reading AFM/STM image sequences through existing readers, with pixel size and frame times from metadata.

Formats (by file name ending):

- ``.asd`` (high-speed AFM): ``AFMReader.asd.load_asd``, channel ``TP`` by default; pixel size from
  ``x_nm / x_pixels`` and ``y_nm / y_pixels``, frame times from ``frame_time`` [ms].
- ``.h5-jpk`` (JPK/Bruker HS): ``AFMReader.h5_jpk.load_h5jpk``, channel ``height_trace``; times from the file.
- ``.spm`` and Bruker numbered files (``.000`` ... ``.999``): ``AFMReader.spm.load_spm``, channel ``Height``;
  AFMReader gives only the x scale, so the y pixel size (``Scan Size`` over ``Lines`` with the
  ``Aspect Ratio``) and the acquisition time (``\\Date``) are read from the file's text header.
- ``.sxm`` (Nanonis STM): ``pySPM.SXM``, channel ``Z``; pixel size from the scan range, time from
  ``REC_DATE``/``REC_TIME``.
- ``.gwy`` (Gwyddion, channel ``Height``), ``.stp`` / ``.top`` (WSxM / Nanotec, one channel), ``.topostats``
  (HDF5, key ``image``): AFMReader's loaders; square pixels of its nm-per-pixel scale, no frame time.
- ``.ibw`` (Asylum/Igor binary wave, ``HeightTracee``) and ``.jpk`` (JPK TIFF, ``height_trace``): AFMReader's
  loaders for the image; AFMReader returns one scale (``SlowScanSize`` over the wave's first dimension, which
  is the fast axis, for ``.ibw``; the fast axis only for ``.jpk``), so the ``(y, x)`` pixel size is read from
  the metadata itself: the wave note's ``SlowScanSize`` and ``FastScanSize`` over the rows and columns of the
  image (``.ibw``), the first page's Grid-vLength/Grid-jLength and Grid-uLength/Grid-iLength tags (``.jpk``).
  A ``.jpk`` frame's time is its StartDate tag (0x8003, Gwyddion's ``jpk.h``); ``.ibw``: no frame time.
- ``.tif``/``.tiff`` (single or multi-page): ``tifffile.imread``; ``.npy``: a stack ``(frames, rows, columns)``
  or one frame. No metadata and one channel: ``--channel`` is refused.

Every file is sniffed by its content (magic bytes, or the structure of a text header) before a
third-party parser sees it, so a file that is not what its extension says is refused at once; the
parsers then run in a child process with a time limit (``READ_TIMEOUT_S``), so a file that makes a
parser loop (pySPM's Bruker header loop never checks for the end of the file) cannot hang the caller.

Several single-frame files are stacked in the order given. Pixel sizes and intervals given as options
override the metadata (a calibration the user gives is taken as better); where neither exists they are
left unknown (None).
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["Stack", "load_stack", "read_file", "SUPPORTED"]

SUPPORTED = (".asd", ".gwy", ".ibw", ".jpk", ".h5-jpk", ".spm", ".000-.999 (Bruker)", ".stp", ".top", ".topostats",
             ".sxm", ".tif", ".tiff", ".npy")
READ_TIMEOUT_S = 60.0  # [s] a third-party parser still running after this is stopped and the file refused
DEFAULT_CHANNELS = {"asd": "TP", "h5-jpk": "height_trace", "spm": "Height", "sxm": "Z", "gwy": "Height",
                    "ibw": "HeightTracee", "jpk": "height_trace", "topostats": "image"}
_SINGLE_CHANNEL = ("npy", "tif", "stp", "top")


@dataclass(frozen=True, slots=True)
class Stack:
    """An image sequence with what is known about it.

    Attributes
    ----------
    frames : ndarray, shape (K, rows, cols)
        Heights in the file's unit (``height_unit``).
    pixel_size : (float, float) or None  [m]
        ``(y, x)`` pixel size.
    t : ndarray, shape (K,) or None  [s]
        Frame times relative to the first frame.
    channel : str
    sources : list of str
    height_unit : str
    notes : list of str
        Where the metadata came from.
    """

    frames: NDArray[np.float64]
    pixel_size: tuple[float, float] | None
    t: NDArray[np.float64] | None
    channel: str
    sources: list[str]
    height_unit: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def where(self) -> str:
        """What the frames are, for messages: the file, or the number of files."""
        return self.sources[0] if len(self.sources) == 1 else f"the stack of {len(self.sources)} files"


def _quiet_afmreader() -> None:
    try:
        from loguru import logger

        logger.disable("AFMReader")
    except ImportError:  # pragma: no cover - AFMReader depends on loguru
        pass


def _kind(path: Path) -> str:
    name = path.name.lower()
    if name.endswith(".h5-jpk"):
        return "h5-jpk"
    suf = path.suffix.lower()
    if suf in (".asd", ".spm", ".sxm", ".npy", ".gwy", ".ibw", ".jpk", ".stp", ".top", ".topostats"):
        return suf[1:]
    if suf in (".tif", ".tiff"):
        return "tif"
    if re.fullmatch(r"\.\d{3}", suf):
        return "spm"
    raise InputError(f"{path}: unsupported file type '{path.suffix}'; supported: {', '.join(SUPPORTED)}.")


def _spm_header(path: Path) -> dict[str, str]:
    """The first occurrence of each ``\\Key: value`` line of a Bruker file's text header."""
    raw = path.read_bytes()[:200_000]
    end = raw.find(b"\\*File list end")
    text = raw[: end if end > 0 else len(raw)].decode("latin-1", errors="replace")
    out: dict[str, str] = {}
    for m in re.finditer(r"^\\([^:\r\n]+):\s*(.*?)\s*$", text, flags=re.M):
        out.setdefault(m.group(1).strip(), m.group(2))
    return out


def _spm_meta(path: Path, shape: tuple[int, int]) -> tuple[tuple[float, float] | None, float | None, list[str]]:
    h = _spm_header(path)
    notes = []
    px = None
    m = re.match(r"([\d.eE+-]+)\s*(nm|~m|um|µm)", h.get("Scan Size", ""))
    if m:
        size = float(m.group(1)) * (1e-9 if m.group(2) == "nm" else 1e-6)
        ar = h.get("Aspect Ratio", "1:1").split(":")
        try:
            ratio = float(ar[0]) / float(ar[1])  # fast : slow scan sizes
        except (ValueError, IndexError, ZeroDivisionError):
            ratio = 1.0
        rows, cols = shape
        px = (size / ratio / rows, size / cols)
        notes.append("pixel size from the header Scan Size, Lines and Aspect Ratio")
    t = None
    if "Date" in h:
        try:
            t = _dt.datetime.strptime(h["Date"].strip(), "%I:%M:%S %p %a %b %d %Y").timestamp()
            notes.append("frame time from the header \\Date")
        except ValueError:
            pass
    return px, t, notes


_TIFF_MAGIC = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


_JPK_GRID_TAGS = {32834, 32835, 32838, 32839}  # Grid-uLength, -vLength, -iLength, -jLength (AFMReader's jpk tags)


def _first_ifd_tags(path: Path, head: bytes) -> set[int]:
    """The tag codes of a classic TIFF's first image file directory (empty if it cannot be read; BigTIFF: all JPK)."""
    if head[2:4] in (b"+\x00", b"\x00+"):  # BigTIFF: no JPK instrument writes it; leave the check to the reader
        return set(_JPK_GRID_TAGS)
    order = "little" if head[:2] == b"II" else "big"
    with open(path, "rb") as fh:
        fh.seek(int.from_bytes(head[4:8], order))
        count = int.from_bytes(fh.read(2), order)
        entries = fh.read(12 * min(count, 4096))
    return {int.from_bytes(entries[i:i + 2], order) for i in range(0, len(entries) - 11, 12)}


def _sniff(path: Path, kind: str) -> None:
    """Refuse a file whose content is not what its extension says, before any third-party parser sees it.

    Magic bytes where the format has them (TIFF, HDF5, Gwyddion, NumPy, Nanonis; a ``.jpk`` is a TIFF whose
    first directory holds the JPK grid tags that AFMReader reads the scan size from); otherwise the structure of
    the first bytes: the ``.asd`` file version, the Igor binary-wave version, the ``Image header size`` line
    of ``.stp``/``.top``, and a Bruker text header that starts with ``\\*File list`` and ends with
    ``\\*File list end`` (pySPM loops for ever on a Bruker header without its end line).
    """
    with open(path, "rb") as fh:
        head = fh.read(2_000_000 if kind == "spm" else 256)
    what = {"asd": "a high-speed AFM .asd file", "h5-jpk": "an HDF5 (.h5-jpk) file", "topostats": "an HDF5 (.topostats) file",
            "spm": "a Bruker NanoScope file", "sxm": "a Nanonis .sxm file", "gwy": "a Gwyddion .gwy file",
            "ibw": "an Igor binary wave (.ibw)", "jpk": "a JPK TIFF (.jpk) file", "tif": "a TIFF file",
            "stp": "a WSxM .stp file", "top": "a .top file", "npy": "a NumPy .npy file"}[kind]
    ok = True
    if kind in ("h5-jpk", "topostats"):
        ok = head.startswith(_HDF5_MAGIC)
    elif kind == "tif":
        ok = head[:4] in _TIFF_MAGIC
    elif kind == "jpk":
        ok = head[:4] in _TIFF_MAGIC and _JPK_GRID_TAGS <= _first_ifd_tags(path, head)
    elif kind == "gwy":
        ok = head.startswith(b"GWYP")
    elif kind == "npy":
        ok = head.startswith(b"\x93NUMPY")
    elif kind == "sxm":
        ok = head.startswith(b":NANONIS_VERSION:")
    elif kind == "asd":
        ok = len(head) >= 200 and int.from_bytes(head[:4], "little") in (0, 1)  # file version 0 or 1
    elif kind == "ibw":  # the wave versions igor2 reads (TN003; 7 is 5 with a long wave name, Igor Pro 8)
        ok = len(head) >= 64 and (int.from_bytes(head[:2], "little") in (1, 2, 3, 5, 7)
                                  or int.from_bytes(head[:2], "big") in (1, 2, 3, 5, 7))
    elif kind in ("stp", "top"):
        ok = b"Image header size:" in head[:150]
    elif kind == "spm":
        first = head[:40]
        ok = first.startswith(b"\\*") and b"File list" in first and b"\\*File list end" in head
    if not ok:
        raise InputError(f"{path}: the content is not {what} (checked before parsing); give a file of that "
                         f"format or rename it to its real extension ({', '.join(SUPPORTED)}).")


def _parse(path: Path, kind: str, channel: str | None) -> tuple:
    """Run the third-party reader of ``kind``: ``(arr, px [m] or None, t [s] or None, channel, unit, notes)``."""
    notes: list[str] = []
    ch = channel or DEFAULT_CHANNELS.get(kind, "")
    px = t = None
    unit = "nm"
    if kind == "tif":
        import tifffile

        arr, unit = tifffile.imread(path), ""
    elif kind == "asd":
        from AFMReader.asd import load_asd

        _quiet_afmreader()
        arr, _, meta = load_asd(path, ch)
        px = (meta["y_nm"] / meta["y_pixels"] * 1e-9, meta["x_nm"] / meta["x_pixels"] * 1e-9)
        t = np.arange(arr.shape[0]) * meta["frame_time"] * 1e-3
        notes.append("pixel size and frame time from the .asd header")
    elif kind == "h5-jpk":
        from AFMReader.h5_jpk import load_h5jpk

        _quiet_afmreader()
        arr, nm_px, times = load_h5jpk(path, channel=ch)
        px = (float(nm_px) * 1e-9, float(nm_px) * 1e-9)
        t = np.array([float(times[k]) for k in sorted(times, key=lambda s: int(s.split()[-1]))])
        notes.append("square pixels and frame times from the .h5-jpk file")
    elif kind == "spm":
        from AFMReader.spm import load_spm

        _quiet_afmreader()
        img, nm_px_x = load_spm(path, channel=ch)
        arr = np.asarray(img)
        px, t0, n = _spm_meta(path, arr.shape)
        if px is None:
            px = (float(nm_px_x) * 1e-9, float(nm_px_x) * 1e-9)
            n = ["square pixels of AFMReader's x scale (no header Scan Size)"]
        notes += n
        t = None if t0 is None else np.array([t0])
    elif kind in ("gwy", "ibw", "jpk", "stp", "top"):
        import importlib

        _quiet_afmreader()
        mod = importlib.import_module(f"AFMReader.{kind}")
        load = getattr(mod, f"load_{kind}")
        img, nm_px = load(path) if kind in ("stp", "top") else load(path, channel=ch)
        arr = np.asarray(img)
        px = None
        if kind == "ibw":
            px = _ibw_pixel(path, arr.shape)
        elif kind == "jpk":
            px, t0 = _jpk_meta(path, arr.shape)
            if t0 is not None:
                t = np.array([t0])
                notes.append("frame time from the StartDate tag")
        if px is not None:
            notes.append("pixel size from the wave note's SlowScanSize and FastScanSize" if kind == "ibw" else
                         "pixel size from the Grid-u/v/i/jLength tags")
        else:
            px = (float(nm_px) * 1e-9, float(nm_px) * 1e-9)
            notes.append(f"square pixels of AFMReader's .{kind} scale")
    elif kind == "topostats":
        from AFMReader.topostats import load_topostats

        _quiet_afmreader()
        data = load_topostats(path)
        if ch not in data or not isinstance(data[ch], np.ndarray):
            arrays = sorted(k for k, v in data.items() if isinstance(v, np.ndarray) and v.ndim == 2)
            raise InputError(f"{path}: channel {ch!r} not in the .topostats file; image keys: {', '.join(arrays)}.")
        arr = np.asarray(data[ch])
        nm_px = float(data["pixel_to_nm_scaling"])
        px = (nm_px * 1e-9, nm_px * 1e-9)
        notes.append("square pixels from pixel_to_nm_scaling")
    else:  # sxm
        import pySPM

        s = pySPM.SXM(str(path))
        img = s.get_channel(ch)
        arr = np.asarray(img.pixels, dtype=float)
        size = img.size["real"]
        px = (size["y"] / arr.shape[0], size["x"] / arr.shape[1])
        try:
            stamp = " ".join(s.header["REC_DATE"][0]) + " " + " ".join(s.header["REC_TIME"][0])
            t = np.array([_dt.datetime.strptime(stamp, "%d.%m.%Y %H:%M:%S").timestamp()])
            notes.append("frame time from REC_DATE/REC_TIME")
        except (KeyError, IndexError, ValueError):
            pass
        unit = "m"
        notes.append("pixel size from the scan range")
    return np.asarray(arr), px, t, ch, unit, notes


def _ibw_pixel(path: Path, shape: tuple[int, int]) -> tuple[float, float] | None:
    """``(SlowScanSize / rows, FastScanSize / columns)`` [m] from an Asylum wave note (None without both keys).

    AFMReader 0.0.7 returns ``SlowScanSize`` over the wave's first dimension, which in Igor is the fast axis
    (AFMReader transposes it to columns): right only for square scans of square pixels.
    """
    from igor2 import binarywave

    note = bytes(binarywave.load(path)["wave"]["note"]).decode("latin-1", errors="replace")
    keys = dict(line.split(":", 1) for line in note.replace("\n", "\r").split("\r") if ":" in line)
    try:
        slow, fast = float(keys["SlowScanSize"]), float(keys["FastScanSize"])
    except (KeyError, ValueError):
        return None
    return (slow / shape[0], fast / shape[1]) if slow > 0 and fast > 0 else None


def _jpk_meta(path: Path, shape: tuple[int, int]) -> tuple[tuple[float, float] | None, float | None]:
    """``(Grid-vLength / Grid-jLength, Grid-uLength / Grid-iLength)`` [m] of the first page, where they fit the image,
    and the scan's start time [s since the epoch] from its StartDate tag (or None).

    AFMReader 0.0.7 returns the fast-axis (u / i) scale only, and no time. StartDate is JPK's TIFF tag 0x8003
    (32771; Gwyddion's ``jpk.h`` names it), written as ``2017-01-16 16:00:32.334 GMT``.
    """
    import tifffile

    with tifffile.TiffFile(path) as tif:
        tags = tif.pages[0].tags
        u, v, i, j = (tags[c].value for c in (32834, 32835, 32838, 32839))
        start = tags[32771].value if 32771 in tags else None
    t0 = None
    if isinstance(start, str):
        stamp = start.strip().removesuffix("GMT").removesuffix("UTC").strip()
        for fmt in ("%Y-%m-%d %H:%M:%S.%f", "%Y-%m-%d %H:%M:%S"):
            try:
                t0 = _dt.datetime.strptime(stamp, fmt).replace(tzinfo=_dt.timezone.utc).timestamp()
                break
            except ValueError:
                continue
    if (int(j), int(i)) != tuple(shape) or not (u > 0 and v > 0):
        return None, t0
    return (float(v) / int(j), float(u) / int(i)), t0


def _child(conn, path: Path, kind: str, channel: str | None) -> None:  # pragma: no cover - runs in the child
    import os
    import sys

    # The readers log to stderr (tifffile's warnings on a damaged TIFF, igor2 printing the whole data buffer it
    # could not reshape): silence the child so that a bad file gives the caller's one error line only.
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    sys.stdout = sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - lives as long as the child
    try:
        conn.send(("ok", _parse(path, kind, channel)))
    except InputError as exc:
        conn.send(("input", str(exc)))
    except BaseException as exc:  # noqa: BLE001 - any reader failure is an unreadable input
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _parse_bounded(path: Path, kind: str, channel: str | None, timeout_s: float) -> tuple:
    """:func:`_parse` in a forked child process, stopped after ``timeout_s`` (in-process where fork is missing)."""
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():  # pragma: no cover - not on Linux/macOS
        try:
            return _parse(path, kind, channel)
        except InputError:
            raise
        except Exception as exc:  # noqa: BLE001
            return _fail(path, kind, channel, f"{type(exc).__name__}: {exc}")
    _preload(kind)
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, path, kind, channel), daemon=True)
    proc.start()
    send.close()
    try:
        if not recv.poll(timeout_s):
            raise InputError(f"{path}: the {kind} reader did not finish within {timeout_s:g} s; the file is not a "
                             f"readable {kind} file (or is too large).")
        try:
            status, payload = recv.recv()
        except EOFError:
            return _fail(path, kind, channel, f"the reader process died (exit code {proc.exitcode})")
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        recv.close()
    if status == "ok":
        return payload
    if status == "input":
        raise InputError(payload)
    return _fail(path, kind, channel, payload)


def _preload(kind: str) -> None:
    """Import the reader's package here, once, so that each forked child does not import it again."""
    import importlib

    name = {"tif": "tifffile", "sxm": "pySPM", "h5-jpk": "AFMReader.h5_jpk"}.get(kind, f"AFMReader.{kind}")
    try:
        importlib.import_module(name)
        if name.startswith("AFMReader"):
            _quiet_afmreader()
    except ImportError:  # the child reports it as an unreadable input, with the reason
        pass


_WHY_CHARS = 400  # a reader's message is cut here: some quote the file's bytes


def _fail(path: Path, kind: str, channel: str | None, why: str):
    why = " ".join(why.split())
    if len(why) > _WHY_CHARS:
        why = why[:_WHY_CHARS] + f"... ({len(why)} characters)"
    raise InputError(f"{path}: cannot read as {kind} (channel {channel or DEFAULT_CHANNELS.get(kind, 'default')}): "
                     f"{why}")


def read_file(path: str | Path, *, channel: str | None = None, timeout_s: float | None = None
              ) -> tuple[NDArray, tuple | None, NDArray | None, str, str, list[str]]:
    """Read one file: ``(frames (K, rows, cols), pixel_size [m] or None, times [s] or None, channel, unit, notes)``.

    Parameters
    ----------
    path : path
    channel : str, optional
        The channel (default per format, ``DEFAULT_CHANNELS``); refused for single-channel formats.
    timeout_s : float, optional  [s]
        Time limit of the third-party parser (default ``READ_TIMEOUT_S``).

    Raises
    ------
    InputError
        Missing, unreadable, truncated or mis-named file, a parser that does not finish, or an unknown channel.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file.")
    kind = _kind(path)
    if channel is not None and kind in _SINGLE_CHANNEL:
        raise InputError(f"--channel {channel}: {path.name} (.{kind}) holds one channel only; leave --channel out.")
    _sniff(path, kind)
    if kind == "npy":
        try:
            # memory-mapped: frames are read as the measurement reaches them, no copy of the whole stack
            arr = np.load(path, allow_pickle=False, mmap_mode="r")
        except Exception as exc:  # noqa: BLE001 - any reader failure is an unreadable input
            _fail(path, kind, channel, f"{type(exc).__name__}: {exc}")
        px = t = None
        ch, unit, notes = "", "", []
    else:
        arr, px, t, ch, unit, notes = _parse_bounded(path, kind, channel,
                                                     READ_TIMEOUT_S if timeout_s is None else float(timeout_s))
    arr = np.asarray(arr)
    if arr.dtype.kind not in "fiu":
        raise InputError(f"{path}: expected numeric image data, got dtype {arr.dtype}.")
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[0] == 0:
        raise InputError(f"{path}: expected a 2-D frame or a (frames, rows, columns) stack, got shape {arr.shape}.")
    return arr.astype(np.float64, copy=False), px, t, ch, unit, notes


def load_stack(paths: list[str | Path] | str | Path, *, channel: str | None = None,
               pixel_size_nm: tuple[float, float] | float | None = None, interval_s: float | None = None,
               check_finite: bool = True) -> Stack:
    """Load one multi-frame file or several single-frame files in acquisition order.

    Parameters
    ----------
    paths : path or list of paths
    channel : str, optional
        Reader channel (default per format: ``DEFAULT_CHANNELS``; refused for single-channel formats).
    pixel_size_nm : float or (y, x), optional  [nm]
        Pixel size; overrides the metadata.
    interval_s : float, optional  [s]
        Frame interval; overrides the metadata.
    check_finite : bool
        Refuse NaN or inf values here (reads every frame). False leaves that to the caller:
        :func:`~nanoctl.drift.estimate.estimate_sequence` (and ``track``) refuse them frame by frame from the
        gradient's own pass, so a memory-mapped ``.npy`` stack is read once, not twice.

    Returns
    -------
    Stack

    Raises
    ------
    InputError
        Unreadable files, frames of different sizes, NaNs (with ``check_finite``), or a single frame in total.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise InputError("no input files given.")
    frames, times, pxs, notes = [], [], [], []
    ch = unit = ""
    for p in paths:
        arr, px, t, ch, unit, n = read_file(p, channel=channel)
        if frames and arr.shape[1:] != frames[0].shape[1:]:
            raise InputError(f"{p}: frames of {arr.shape[1]} x {arr.shape[2]} px do not match "
                             f"{frames[0].shape[1]} x {frames[0].shape[2]} px of {paths[0]}.")
        if check_finite and not np.all(np.isfinite(arr)):
            bad = int(np.argmax(~np.all(np.isfinite(arr), axis=(1, 2))))
            raise InputError(f"{p}: frame {bad} contains NaN or inf values.")
        frames.append(arr)
        times.append(t)
        pxs.append(px)
        notes += [f"{Path(p).name}: {x}" for x in n]
    stack = frames[0] if len(frames) == 1 else np.concatenate(frames, axis=0)  # one file: no copy
    if stack.shape[0] < 2:
        raise InputError(f"{paths[0]}: only one frame; drift needs a multi-frame file or several files.")
    # pixel size
    px = pxs[0]
    if pixel_size_nm is not None:
        v = np.atleast_1d(np.asarray(pixel_size_nm, dtype=float))
        if v.size not in (1, 2) or np.any(~np.isfinite(v)) or np.any(v <= 0):
            raise InputError(f"--pixel-size-nm must be one or two values > 0 (Y,X or X=Y), got {pixel_size_nm!r}.")
        # "X[,Y]": one value means square pixels; two values are x then y
        px = (float(v[-1]) * 1e-9, float(v[0]) * 1e-9) if v.size == 2 else (float(v[0]) * 1e-9,) * 2
        notes.append("pixel size from --pixel-size-nm")
    # times
    t = None
    if interval_s is not None:
        if not (np.isfinite(interval_s) and interval_s > 0):
            raise InputError(f"--interval-s must be > 0 s, got {interval_s}.")
        t = np.arange(stack.shape[0]) * float(interval_s)
        notes.append("frame times from --interval-s")
    elif all(x is not None for x in times):
        t = np.concatenate(times).astype(float)
        t = t - t[0]
        if np.any(np.diff(t) <= 0):
            notes.append("frame times from metadata are not ascending; ignored")
            t = None
    return Stack(stack, px, t, ch, [str(p) for p in paths], unit, notes)

