"""Output folders of the command line: checked before anything runs, created only when all input is valid.

:func:`check_out_dir` refuses, with one line saying what, where and what is
allowed, an ``--out`` that is empty, too long, an existing file, under a file,
or in a folder that cannot be written. :func:`make_out_dir` then creates it
(and proves it writable) and :func:`remove_if_new` takes back what it created
when the command stops on bad input after all.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from nanoctl.errors import ConfigError

__all__ = ["check_out_dir", "make_out_dir", "remove_if_new"]

_NAME_MAX = 255  # bytes per path component (Linux, macOS)
_PATH_MAX = 4096  # bytes in all (Linux)


def _show(raw: str) -> str:
    r = repr(raw)
    return r if len(r) <= 70 else r[:40] + "..." + r[-20:]


def check_out_dir(raw: str | os.PathLike, *, option: str = "--out") -> Path:
    """The absolute folder ``raw`` names, or :class:`ConfigError` when it cannot be an output folder."""
    raw = os.fspath(raw)
    if not raw.strip():
        raise ConfigError(f"{option} is empty; give a folder name (e.g. {option} results).")
    if "\x00" in raw:
        raise ConfigError(f"{option} {_show(raw)} contains a NUL character; a folder name is required.")
    try:
        encoded = os.fsencode(raw)
    except UnicodeError:
        raise ConfigError(f"{option} {_show(raw)} cannot be encoded as a file name here.") from None
    if len(encoded) > _PATH_MAX or any(len(os.fsencode(part)) > _NAME_MAX for part in Path(raw).parts):
        raise ConfigError(f"{option} {_show(raw)} is too long ({len(encoded)} bytes): at most {_NAME_MAX} bytes "
                          f"per folder name and {_PATH_MAX} in all.")
    path = Path(os.path.abspath(raw))
    probe = path
    try:
        while not os.path.lexists(probe):
            probe = probe.parent
        if probe == path and not probe.is_dir():
            raise ConfigError(f"{option} {_show(raw)} is an existing file, not a folder; name a folder.")
        if not probe.is_dir():
            raise ConfigError(f"{option} {_show(raw)}: '{probe}' is a file, so no folder can be made under it.")
        if not os.access(probe, os.W_OK | os.X_OK):
            raise ConfigError(f"{option} {_show(raw)}: folder '{probe}' is not writable; name a folder you can "
                              "write to.")
        real = Path(os.path.realpath(probe))
        if real.parts[:2] in (("/", "proc"), ("/", "sys")):
            raise ConfigError(f"{option} {_show(raw)} is inside '/{real.parts[1]}', a kernel file system; "
                              "name an ordinary folder.")
    except OSError as exc:
        raise ConfigError(f"{option} {_show(raw)} cannot be used: {exc.strerror or exc}.") from None
    return path


def make_out_dir(path: Path, *, option: str = "--out") -> list[Path]:
    """Create ``path`` (checked by :func:`check_out_dir`) and prove it writable; return the folders it created."""
    created: list[Path] = []
    q = Path(path)
    missing = []
    while not os.path.lexists(q):
        missing.append(q)
        q = q.parent
    try:
        for d in reversed(missing):
            d.mkdir()
            created.append(d)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".nanoctl-probe-"):
            pass
    except OSError as exc:
        remove_if_new(created)
        raise ConfigError(f"{option} '{path}' cannot be written: {exc.strerror or exc}.") from None
    return created


def remove_if_new(created: list[Path]) -> None:
    """Remove the folders :func:`make_out_dir` created, innermost first, where they are still empty."""
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            break
