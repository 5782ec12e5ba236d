"""Ctrl-C and SIGTERM for the command line: stop the whole run within a second or two.

:func:`handle_signals` installs handlers (main thread only) that record the
signal for :mod:`nanoctl.experiments.registry` (which checks it at every
progress step) and raise :class:`KeyboardInterrupt` in the main thread. A
second signal while the first is handled ends the process at once. Exit
status: 130 for SIGINT, 143 for SIGTERM (128 + signal number).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = ["handle_signals", "exit_status"]


def exit_status() -> int:
    """128 + the number of the signal that stopped the run (130 when none was recorded)."""
    from nanoctl.experiments.registry import interrupt_requested

    return 128 + (interrupt_requested() or signal.SIGINT)


def _handler(signum, frame) -> None:  # noqa: ARG001 - the signal module's signature
    from nanoctl.experiments import registry

    if registry._INTERRUPT["signal"] is not None:  # second signal: stop now
        with contextlib.suppress(Exception):
            sys.stderr.write("nanoctl: interrupted again; stopping now\n")
            sys.stderr.flush()
        os._exit(128 + signum)
    registry._INTERRUPT["signal"] = signum
    raise KeyboardInterrupt


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Install the SIGINT/SIGTERM handlers for the duration of a command (no-op outside the main thread)."""
    from nanoctl.experiments import registry

    registry._INTERRUPT["signal"] = None
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in old:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
