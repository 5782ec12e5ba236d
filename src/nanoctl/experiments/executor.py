"""Executors: run independent tasks in order-preserving parallel maps (serial, local processes, Dask cluster).

One job: ``executor.map(fn, items, on_done=None) -> list`` with the results in the order of ``items``,
whatever the order in which they finish. ``fn`` and the items must be picklable (a module-level
function and plain data) for the process and Dask executors. Every task draws its randomness from
its own seed, so the results do not depend on the executor, the number of workers or the scheduling.

- :class:`SerialExecutor`: in this process, one after the other (the reference);
- :class:`ProcessExecutor`: a local pool of processes (``concurrent.futures``, the ``spawn`` start
  method: a clean interpreter per worker, safe beside numba's and BLAS's threads), all cores by default;
- :func:`map_local`: the experiments' own Monte Carlo loops (trials, seeds): local processes forked
  from this one, so the task function may be a closure (it is inherited, not pickled) and the compiled
  kernels come along; serial inside a sweep task (``NANOCTL_WORKERS=1``) or a daemonic process;
- :class:`DaskExecutor`: the tasks go to an existing ``dask.distributed`` cluster
  (``tcp://HOST:PORT`` of its scheduler), or to a ``Client`` given directly (needs the optional
  extra ``dask``: ``pip install nanoctl[dask]``).

:func:`make_executor` picks one from the command line's ``--workers`` / ``--scheduler``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from nanoctl.errors import ConfigError

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "default_workers",
           "map_local", "terminate_local_workers"]


class Executor(Protocol):
    """Order-preserving map over independent tasks."""

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            on_done: Callable[[int, Any], None] | None = None) -> list[Any]:
        """``[fn(item) for item in items]``; ``on_done(index, result)`` is called as each task finishes."""
        ...


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class SerialExecutor:
    """Run the tasks in this process, in order."""

    def map(self, fn, items, on_done=None):
        """See :class:`Executor`."""
        out = []
        for i, it in enumerate(items):
            r = fn(it)
            out.append(r)
            if on_done is not None:
                on_done(i, r)
        return out


class ProcessExecutor:
    """A local pool of ``workers`` processes (``spawn``), created for each :meth:`map`."""

    def __init__(self, workers: int | None = None) -> None:
        w = default_workers() if workers is None else int(workers)
        if w < 1:
            raise ConfigError(f"--workers must be >= 1, got {workers}.")
        self.workers = w

    def map(self, fn, items, on_done=None):
        """See :class:`Executor`."""
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        items = list(items)
        if not items:
            return []
        out: list[Any] = [None] * len(items)
        with ProcessPoolExecutor(max_workers=min(self.workers, len(items)), mp_context=mp.get_context("spawn")) as ex:
            futs = {ex.submit(fn, it): i for i, it in enumerate(items)}
            for f in as_completed(futs):
                i = futs[f]
                out[i] = f.result()
                if on_done is not None:
                    on_done(i, out[i])
        return out


class DaskExecutor:
    """Send the tasks to a ``dask.distributed`` cluster: its scheduler's address, or a ``Client``."""

    def __init__(self, scheduler: Any) -> None:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # optional dependency
            raise ConfigError("--scheduler needs dask.distributed: pip install 'nanoctl[dask]' "
                              "(or pip install 'dask[distributed]').") from exc
        if isinstance(scheduler, str):
            if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")):
                raise ConfigError(f"--scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}.")
            self._address, self._client = scheduler, None
        elif isinstance(scheduler, Client):
            self._address, self._client = None, scheduler
        else:
            raise ConfigError(f"DaskExecutor: need a scheduler address or a dask Client, got {type(scheduler).__name__}.")

    def map(self, fn, items, on_done=None):
        """See :class:`Executor`."""
        from dask.distributed import Client, as_completed

        items = list(items)
        if not items:
            return []
        client = self._client
        own = client is None
        if own:
            try:
                client = Client(self._address, timeout="30s")
            except OSError as exc:
                raise ConfigError(f"cannot reach the Dask scheduler at {self._address}: {exc}.") from None
        try:
            futs = client.map(fn, items, pure=False)
            index = {f.key: i for i, f in enumerate(futs)}
            out: list[Any] = [None] * len(items)
            for f in as_completed(futs):
                i = index[f.key]
                out[i] = f.result()
                if on_done is not None:
                    on_done(i, out[i])
            return out
        finally:
            if own:
                client.close()


def make_executor(*, workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor of ``--workers N`` (local processes; 1 = in this process) or ``--scheduler ADDRESS``."""
    if scheduler is not None and workers is not None:
        raise ConfigError("give either --workers or --scheduler, not both.")
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if workers == 1:
        return SerialExecutor()
    return ProcessExecutor(workers)


_FORKED: tuple[Any, list[Any]] | None = None  # (fn, items) inherited by the forked workers of map_local


def _call_forked(i: int) -> Any:
    fn, items = _FORKED  # type: ignore[misc]
    return fn(items[i])


def map_local(fn: Callable[[Any], Any], items: Sequence[Any], *, workers: int | None = None,
              on_done: Callable[[int, Any], None] | None = None) -> list[Any]:
    """``[fn(item) for item in items]`` on up to ``workers`` local processes, results in order.

    The processes are forked from this one (Linux, macOS with fork): ``fn`` and ``items`` are inherited,
    so closures over configurations and compiled kernels work; only the results travel back (pickled).
    Runs in this process when ``workers <= 1``, there is one item, the environment sets
    ``NANOCTL_WORKERS=1`` (a sweep's tasks do: they are already spread over the cores), the process is
    daemonic, or fork is not available. Every item carries its own seed, so the results do not depend
    on the number of workers.

    Interrupts: the workers ignore SIGINT (a terminal's Ctrl-C reaches the whole process group; this
    process decides) and die with this process; an exception or KeyboardInterrupt here terminates them
    at once (:func:`terminate_local_workers`), so nothing keeps running, or keeps the output pipes open,
    after the command stopped.
    """
    import multiprocessing as mp
    import queue

    global _FORKED
    items = list(items)
    w = default_workers() if workers is None else int(workers)
    env_w = os.environ.get("NANOCTL_WORKERS")
    if env_w is not None and env_w.strip().isdigit():
        w = min(w, int(env_w))
    w = min(w, len(items), default_workers())
    if w <= 1 or mp.current_process().daemon or "fork" not in mp.get_all_start_methods() or _FORKED is not None:
        return SerialExecutor().map(fn, items, on_done)

    out: list[Any] = [None] * len(items)
    done: queue.SimpleQueue = queue.SimpleQueue()
    _FORKED = (fn, items)
    pool = mp.get_context("fork").Pool(w, initializer=_worker_init)
    _POOLS.append(pool)
    ok = False
    try:
        for i in range(len(items)):
            pool.apply_async(_call_forked, (i,), callback=lambda r, i=i: done.put((i, r, None)),
                             error_callback=lambda e, i=i: done.put((i, None, e)))
        for _ in range(len(items)):
            i, r, err = done.get()  # interruptible: a signal's KeyboardInterrupt lands here
            if err is not None:
                raise err
            out[i] = r
            if on_done is not None:
                on_done(i, r)
        ok = True
    finally:
        _FORKED = None
        _POOLS.remove(pool)
        if ok:
            pool.close()
        else:
            pool.terminate()
        pool.join()
    return out


_POOLS: list[Any] = []  # the live worker pools of map_local (for terminate_local_workers)


def terminate_local_workers() -> None:
    """Terminate the worker processes of every running :func:`map_local` (before ``os._exit``)."""
    for pool in list(_POOLS):
        try:
            pool.terminate()
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass


def _worker_init() -> None:
    """A forked worker: SIGINT is the parent's to handle, SIGTERM ends it, and it dies with the parent."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:  # Linux: SIGTERM when the parent dies (prctl PR_SET_PDEATHSIG = 1)
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass
