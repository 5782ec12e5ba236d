"""Lanes: run whole experiments several at a time, each in a process forked from this one.

One job: ``run_lanes(names, run_one, lanes=..., on_start=..., on_done=...)`` calls ``run_one(name)`` for
every name, ``lanes`` at a time, and hands each result (the experiment's summary) to ``on_done`` as it
arrives. ``nanoctl reproduce`` runs its experiments so, as many at a time as there are cores: numba compiles
one function at a time in one process, so a first run in one process left the other cores idle for most of
its time, and a warm run's trial pools leave them idle between phases (``docs/architecture.md``, "Cold and
warm runs"). Every experiment draws its randomness from its
own seed, and a lane runs its experiment's trials in the lane itself (``NANOCTL_WORKERS=1``, so
:func:`nanoctl.experiments.executor.map_local` stays serial there): the summaries are the same as in one
process, in any order of completion. A lane is not daemonic: the file readers of the drift experiment run
their parsers in a child process of their own (so that none can hang).

Interrupts: a lane ignores SIGINT (a terminal's Ctrl-C reaches the whole process group; this process
decides, as for the trial workers) and keeps the command line's SIGTERM handler, so on an interrupt this
process sends each lane one SIGTERM and the lane's experiment records ``status: interrupted`` as in one
process. A lane dies with this process (Linux: ``PR_SET_PDEATHSIG``). A lane that dies without reporting
(killed, out of memory) ends its experiment as failed, with the exit code in the message.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["run_lanes", "stop_lanes"]

_LIVE: list[Any] = []  # the lane processes now running (for stop_lanes on the way out)
_SIGNALLED: set[int] = set()  # pids already sent SIGTERM: a second signal would end a lane at once


def _lane(run_one: Callable[[str], Any], names: Sequence[str], tasks: Any, writer: Any, lock: Any) -> None:
    def tell(msg: tuple) -> None:  # written before the next step (no feeder thread): the parent sees every start
        with lock:
            writer.send(msg)

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _LIVE.clear()  # the parent's list of its lanes, inherited: not this process's to stop
    _SIGNALLED.clear()
    os.environ["NANOCTL_WORKERS"] = "1"  # the experiment's trials run in the lane (the lanes share the cores)
    with contextlib.suppress(OSError, AttributeError):  # Linux: SIGTERM when the parent dies
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)
    from nanoctl.cli import _interrupt

    _interrupt._AT_FORCED_EXIT.clear()  # the parent's report and its one line are the parent's to write
    _interrupt._QUIET_EXIT["on"] = True
    while True:
        i = tasks.get()
        if i is None:
            return
        tell(("start", i, os.getpid()))
        try:
            r = run_one(names[i])
        except BaseException:  # noqa: BLE001 - interrupted: the experiment wrote its summary; end quietly
            tell(("stopped", i, None))
            return
        tell(("done", i, r))


def run_lanes(names: Sequence[str], run_one: Callable[[str], Any], *, lanes: int,
              on_start: Callable[[str], None] | None = None,
              on_done: Callable[[str, Any], None] | None = None,
              on_lost: Callable[[str, str], Any] | None = None) -> dict[str, Any]:
    """``{name: run_one(name)}`` for every name, ``lanes`` experiments at a time (in the order given).

    ``on_start(name)`` when a lane starts an experiment, ``on_done(name, result)`` as each one finishes
    (in this process), ``on_lost(name, message)`` when a lane died inside it (its return value is taken as
    the result). Forked processes: ``run_one`` may be a closure. On KeyboardInterrupt the lanes are sent
    SIGTERM, given :data:`nanoctl.cli._interrupt.GRACE_S` plus a little to record their experiments as
    interrupted, and the interrupt propagates.
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    tasks = ctx.SimpleQueue()
    reader, writer = ctx.Pipe(duplex=False)
    lock = ctx.Lock()
    for i in range(len(names)):
        tasks.put(i)
    procs = [ctx.Process(target=_lane, args=(run_one, list(names), tasks, writer, lock))
             for _ in range(max(1, min(int(lanes), len(names))))]
    for _ in procs:
        tasks.put(None)
    out: dict[str, Any] = {}
    running: dict[int, int] = {}  # lane pid -> index of the experiment it runs
    ok = False
    try:
        for p in procs:
            p.start()
            _LIVE.append(p)
        while len(out) < len(names):
            if not reader.poll(0.5):
                if not any(p.is_alive() for p in procs) and not running:  # every lane gone, work left
                    for n in names:
                        if n not in out:
                            out[n] = _lost(on_lost, n, "no process was left to run it")
                for p in procs:  # a lane that died inside an experiment without a word (its words are sent in step)
                    if p.pid in running and not p.is_alive():
                        i = running.pop(p.pid)
                        out[names[i]] = _lost(on_lost, names[i], f"its process ended (exit code {p.exitcode}) "
                                                                "before the experiment finished")
                continue
            kind, i, r = reader.recv()
            if kind == "start":
                running[r] = i
                if on_start is not None:
                    on_start(names[i])
                continue
            _forget(running, i)
            if kind == "done":
                out[names[i]] = r
                if on_done is not None:
                    on_done(names[i], r)
                continue
            from nanoctl.experiments.registry import interrupt_requested  # "stopped": the lane was interrupted

            if interrupt_requested() is not None:
                raise KeyboardInterrupt
            out[names[i]] = _lost(on_lost, names[i], "its process was stopped by a signal")
        ok = True
    except BaseException:
        stop_lanes()
        raise
    finally:
        for p in procs:
            p.join(timeout=5.0 if ok else 0.1)
            if p in _LIVE:
                _LIVE.remove(p)
        reader.close()
        writer.close()
    return out


def _lost(on_lost: Callable[[str, str], Any] | None, name: str, message: str) -> Any:
    return on_lost(name, message) if on_lost is not None else None


def _forget(running: dict[int, int], i: int) -> None:
    for pid, j in list(running.items()):
        if j == i:
            del running[pid]


def stop_lanes(wait_s: float | None = None) -> None:
    """Send every live lane one SIGTERM and wait up to ``wait_s`` (default GRACE_S + 0.4 s) for them to end."""
    from nanoctl.cli._interrupt import GRACE_S

    live = [p for p in list(_LIVE) if p.is_alive()]
    for p in live:
        if p.pid not in _SIGNALLED:
            _SIGNALLED.add(p.pid)
            with contextlib.suppress(OSError):
                os.kill(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + (GRACE_S + 0.4 if wait_s is None else wait_s)
    for p in live:
        p.join(timeout=max(0.0, deadline - time.monotonic()))
