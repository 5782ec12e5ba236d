"""Ctrl-C and SIGTERM for the command line: stop the whole run within a second or two.

:func:`handle_signals` installs handlers (main thread only) that record the
signal for :mod:`nanoctl.experiments.registry` (which checks it at every
progress step) and raise :class:`KeyboardInterrupt` in the main thread. When
the main thread cannot stop in time (it waits for worker threads still inside
compiled code or numba's compiler), a watchdog writes the interrupted
experiment's summary and ends the process after ``GRACE_S``. A second signal
ends it at once. Exit status: 130 for SIGINT, 143 for SIGTERM (128 + signal).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = ["handle_signals", "exit_status", "claim_exit", "at_forced_exit", "GRACE_S"]

#: Seconds the main thread gets to stop by itself before the watchdog ends the process.
GRACE_S = 1.2
_WATCHDOG: dict[str, threading.Timer | None] = {"timer": None}


_AT_FORCED_EXIT: list = []  # what the watchdog still writes before it ends the process (e.g. the report)


@contextlib.contextmanager
def at_forced_exit(write) -> Iterator[None]:
    """While the block runs, a forced exit (the watchdog) calls ``write()`` after the interrupted summary."""
    _AT_FORCED_EXIT.append(write)
    try:
        yield
    finally:
        _AT_FORCED_EXIT.remove(write)


_QUIET_EXIT = {"on": False}  # a lane of `reproduce` (nanoctl.experiments.lanes): its parent prints the one line
_EXIT_LOCK = threading.Lock()
_EXITING = {"claimed": False}


def claim_exit() -> bool:
    """True for the first caller only: the one path (main thread or watchdog) that reports and exits."""
    with _EXIT_LOCK:
        if _EXITING["claimed"]:
            return False
        _EXITING["claimed"] = True
        return True


def _force_exit(signum: int) -> None:
    from nanoctl.experiments.executor import terminate_local_workers
    from nanoctl.experiments.lanes import stop_lanes
    from nanoctl.experiments.registry import write_interrupted_summary

    if not claim_exit():
        return
    with contextlib.suppress(Exception):
        terminate_local_workers()  # forked trial workers: stop them, and their hold on our output pipes
    with contextlib.suppress(Exception):
        stop_lanes(wait_s=0.6)  # experiments running in lanes: one SIGTERM each, time to record themselves

    with contextlib.suppress(Exception):
        write_interrupted_summary()
    for write in list(_AT_FORCED_EXIT):  # e.g. the report of what ran, with the interrupted experiment
        with contextlib.suppress(Exception):
            write()
    with contextlib.suppress(Exception):
        if not _QUIET_EXIT["on"]:
            sys.stderr.write(f"nanoctl: interrupted ({'SIGTERM' if signum == signal.SIGTERM else 'Ctrl-C'}); "
                             "the stopped experiment's summary says status: interrupted\n")
        sys.stderr.flush()
        sys.stdout.flush()
    os._exit(128 + signum)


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
    timer = threading.Timer(GRACE_S, _force_exit, args=(signum,))
    timer.daemon = True
    _WATCHDOG["timer"] = timer
    timer.start()
    raise KeyboardInterrupt


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Install the SIGINT/SIGTERM handlers for the duration of a command (no-op outside the main thread)."""
    from nanoctl.experiments import registry

    registry._INTERRUPT["signal"] = None
    _EXITING["claimed"] = False
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in old:
        signal.signal(s, _handler)
    old_hook = sys.unraisablehook

    def hook(unraisable) -> None:
        # The KeyboardInterrupt landed in a weakref/GC callback, where Python only prints it: stay quiet,
        # the recorded signal still stops the run at its next step (or the watchdog does).
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            return
        old_hook(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        timer = _WATCHDOG["timer"]
        if timer is not None:
            timer.cancel()  # an in-process caller (tests) must never be ended later
            _WATCHDOG["timer"] = None
        sys.unraisablehook = old_hook
        for s, h in old.items():
            signal.signal(s, h)
