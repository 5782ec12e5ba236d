"""One source for the equations: numba-compiled kernels and their pure-Python twins.

Every numerical step function of nanoctl is written once as plain Python on
NumPy arrays and decorated with :func:`kernel`, which compiles it with numba
(``nopython``, cached). :func:`pure` returns the *uncompiled* version of a
kernel, recursively replacing every kernel it calls through its module globals
by the uncompiled version too, so the readable reference runs the very same
source with no compiled code underneath. Tests compare the two; the benchmarks
report their speed ratio.

Convention: kernels call other kernels by name imported into module globals
(``from nanoctl.nn.kernels import hidden``), never as ``module.attr``, so that
:func:`pure` can swap them.
"""

from __future__ import annotations

import functools
import hashlib
import os
import types
from pathlib import Path
from typing import Any, Callable

import numba
from numba.core.registry import CPUDispatcher


def _source_hash() -> str:
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


_SOURCE_HASH = _source_hash()

# numba's on-disk cache checks only the source file of the cached function, not the kernels it calls
# in other modules: an edit there would leave stale machine code. The cache therefore lives in a folder
# named by a hash of the whole package source, so any change to any module starts a fresh cache.
# NANOCTL_NUMBA_CACHE_DIR overrides the parent folder; NUMBA_CACHE_DIR set by the user is respected.
if not os.environ.get("NUMBA_CACHE_DIR"):
    _base = Path(os.environ.get("NANOCTL_NUMBA_CACHE_DIR")
                 or Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "nanoctl" / "numba")
    numba.config.CACHE_DIR = str(_base / _SOURCE_HASH)

__all__ = ["kernel", "pure", "is_kernel", "bind", "cache_is_cold", "first_run_notice"]


def _share_scope_in_inline_copies() -> bool:
    """Make numba's IR inlining (``@kernel(inline=True)``) copy a callee's blocks with one shared memo.

    numba 0.68's ``InlineWorker.inline_ir`` copies the callee IR block by block, each block with its own
    ``copy.deepcopy`` memo; every block refers to the function's one ``Scope``, which holds every variable,
    so each block copies the whole scope again: O(blocks x variables) per inlined call, twice per call site.
    For the loops that inline a dozen kernels (the model-learning critic, the adaptive critic) that copying
    was over half of their compile time (cProfile of ``mlc_loop``: 39 of 73 s in ``deepcopy``). Here the
    blocks of one copy share one memo, so the scope is copied once, as one copy of the function (the blocks of
    the original share that scope too). Only the copy changes: the inlined IR, hence the machine code and every
    result, is the same (golden test). Applied once at import; ``NANOCTL_NUMBA_INLINE_COPY=numba`` keeps
    numba's own copy; another numba without this structure is left alone. Returns whether it applied.
    """
    import copy
    import threading

    if os.environ.get("NANOCTL_NUMBA_INLINE_COPY", "").strip().lower() == "numba":
        return False
    try:
        from numba.core import inline_closurecall as icc
        from numba.core import ir
        orig = icc.InlineWorker.inline_ir
    except (ImportError, AttributeError):
        return False
    if getattr(orig, "_nanoctl_shared_memo", False):
        return True
    if getattr(icc, "copy", None) is not copy:
        return False
    local = threading.local()

    class _BlockCopy:
        """Stands for the module ``copy`` inside ``numba.core.inline_closurecall`` (its one use: copy_ir)."""

        def __getattr__(self, name):
            return getattr(copy, name)

        @staticmethod
        def deepcopy(x, memo=None):
            stack = getattr(local, "stack", None)
            if memo is None and stack and isinstance(x, ir.Block):
                memos = stack[-1]
                entry = memos.get(id(x.scope))
                if entry is None or entry[0] is not x.scope:  # the scope is held: its id is not reused meanwhile
                    entry = memos[id(x.scope)] = (x.scope, {})
                memo = entry[1]
            return copy.deepcopy(x, memo)

    @functools.wraps(orig)
    def inline_ir(self, *args, **kwargs):
        if not hasattr(local, "stack"):
            local.stack = []
        local.stack.append({})
        try:
            return orig(self, *args, **kwargs)
        finally:
            local.stack.pop()

    inline_ir._nanoctl_shared_memo = True  # type: ignore[attr-defined]
    icc.copy = _BlockCopy()
    icc.InlineWorker.inline_ir = inline_ir
    return True


_SHARED_INLINE_COPY = _share_scope_in_inline_copies()


def _plain_shape_errors() -> bool:
    """Give a mismatched slice assignment in a kernel numba's plain message, not the formatted one.

    Every array assignment ``a[i] = b`` in a kernel carries a shape check. On a mismatch numba 0.68's CPU target
    raises ``ValueError("cannot assign slice of shape (2, 3) from input of shape (4,)")``, and formatting
    those shapes compiles numba's whole string library (``str`` of integers, ``join``, f-string concatenation,
    code points) in every process that compiles such a kernel: in the pendulum experiment 6 s of its 9 s of
    compiling numba's own functions, a fifth of its first run (numba compile events, 2026-12-16,
    docs/architecture.md, "Cold and warm runs"). Here the check raises numba's own message for targets
    without strings, ``ValueError("cannot assign slice from input of different size")``: only that message
    changes, not when it is raised, and no correct kernel ever reaches it (a shape mismatch is a bug, and
    the pure-Python twin of the kernel names the shapes). The compiled code of every other path is the same.
    ``NANOCTL_NUMBA_SHAPE_ERRORS=numba`` keeps numba's message; another numba without this hook is left
    alone. Applied once at import, before anything compiles. Returns whether it applied.
    """
    if os.environ.get("NANOCTL_NUMBA_SHAPE_ERRORS", "").strip().lower() == "numba":
        return False
    try:
        from numba.core.extending import overload
        from numba.np import arrayobj
        original = arrayobj.raise_with_shape_context
    except (ImportError, AttributeError):
        return False
    if getattr(original, "_nanoctl_plain", False):
        return True

    def raise_with_shape_context(src_shapes, index_shape):  # the stub numba's slice assignment resolves
        raise NotImplementedError

    @overload(raise_with_shape_context)
    def _plain(src_shapes, index_shape):
        def impl(src_shapes, index_shape):
            raise ValueError("cannot assign slice from input of different size")
        return impl

    raise_with_shape_context._nanoctl_plain = True  # type: ignore[attr-defined]
    arrayobj.raise_with_shape_context = raise_with_shape_context
    return True


_PLAIN_SHAPE_ERRORS = _plain_shape_errors()

#: Measured compile time of ``nanoctl reproduce --quick`` with an empty cache minus the warm run [s], summed over
#: the lanes (docs/architecture.md, "Cold and warm runs", 2026-12-16, idle 2-core machine, two experiments at a
#: time, ``../shared`` beside the tree; sixth pass, after the small-matrix loops: 44-48 s cold against 20-23 s
#: warm, about 25 s more per lane); the notice quotes it per lane. A multiple of 5 (the notice rounds to 5 s).
COLD_EXTRA_S = 50


def cache_is_cold(folder: str | Path | None = None) -> bool:
    """True when no compiled code of this package version is on disk yet (the next runs will compile).

    ``folder`` is the cache folder to look at (default: numba's, set above for this package version).
    """
    folder = folder if folder is not None else numba.config.CACHE_DIR
    d = Path(folder) if folder else None
    return d is None or not d.is_dir() or not any(d.rglob("*.nbi"))


def first_run_notice(folder: str | Path | None = None, *, lanes: int = 1) -> str | None:
    """The one line a run prints before compiling ("compiling ..., about N s"), or None when the cache is warm.

    The CLI prints it once, before the first experiment of ``nanoctl reproduce``; ``folder`` as for
    :func:`cache_is_cold`; ``lanes`` experiments compile at once (``reproduce --jobs``), each in its own
    process: the compiling takes about ``COLD_EXTRA_S`` / lanes of the run's wall time.
    """
    if not cache_is_cold(folder):
        return None
    lanes = max(1, int(lanes))
    at_once = f", {lanes} experiments at a time" if lanes > 1 else ""
    return (f"compiling numerical kernels once, about {round(COLD_EXTRA_S / lanes / 5) * 5:.0f} s{at_once} "
            f"(later runs load them from {folder if folder is not None else numba.config.CACHE_DIR})")


def kernel(fn: Callable[..., Any] | None = None, *, inline: bool = False, numpy_errors: bool = False) -> Any:
    """Compile ``fn`` with numba in nopython mode (cached on disk when it lives in a file).

    ``@kernel(inline=True)`` marks a small step function that the compiled loops call once or more per
    sample: numba then inlines it into its callers at the IR level (``inline="always"``), which lets the
    reference-count pruning see the caller and the callee together and removes the per-call reference
    counting of every array argument (the function stays callable on its own as well).

    ``@kernel(numpy_errors=True)`` compiles with numba's NumPy error model: a float division by zero gives
    inf or nan instead of raising ``ZeroDivisionError``, as the pure reference does on NumPy scalars. With
    no raising paths left, numba can drop the reference counting of the array arguments (used for the
    integrator step, whose plant dynamics are inlined into it).
    """
    if fn is None:
        return functools.partial(kernel, inline=inline, numpy_errors=numpy_errors)
    opts: dict[str, Any] = {"nogil": True}
    if inline:
        opts["inline"] = "always"
    if numpy_errors:
        opts["error_model"] = "numpy"
    try:
        disp = numba.njit(cache=True, **opts)(fn)
    except RuntimeError:  # defined in a REPL, notebook or exec(): numba has nowhere to put the cache
        return numba.njit(cache=False, **opts)(fn)
    _stable_uuid(disp, fn)
    return disp


def _stable_uuid(disp: Any, fn: Callable[..., Any]) -> None:
    """Give a cached kernel a UUID that is the same in every process.

    numba keys a cached overload by its argument types; a kernel passed as an argument (the plant dynamics
    given to the integrator and the closed loops, ``u_ref`` given to the optimum) has the type
    ``Dispatcher(kernel)``, which numba pickles into the cache index through the dispatcher's UUID. That UUID
    is random per process (``numba.core.dispatcher._MemoMixin``), so the key never matched in a new
    process: every run recompiled those loops (seconds each) and appended one more copy to the cache
    (numba issues #6264, #2956). A UUID made of the module, the qualified name and the hash of the package
    source is stable across processes, and unpickling the index then finds this very dispatcher
    (``Dispatcher._rebuild`` looks the UUID up first), so the key matches and the machine code is loaded.

    Only kernels of the nanoctl package get one: the package source hash in the UUID changes with any edit
    of the package, so a UUID never stands for two versions of a function. A user's kernel (its own plant
    dynamics) keeps numba's random UUID, since nothing here would notice an edit of the user's files: loops
    given it recompile once per process, which is numba's own behaviour and always correct. So do kernels
    made inside a function (closures, factories: ``<locals>`` in the name) and a second kernel under a name
    already taken.
    """
    if (not fn.__module__.startswith("nanoctl.") or "<locals>" in fn.__qualname__
            or fn.__closure__ is not None):
        return
    u = f"nanoctl:{_SOURCE_HASH}:{fn.__module__}.{fn.__qualname__}"
    memo = getattr(type(disp), "_memo", None)
    if memo is None or u in memo:
        return
    try:
        disp._set_uuid(u)
    except (AttributeError, AssertionError):  # another numba, or the UUID already drawn: keep numba's
        pass


def is_kernel(obj: Any) -> bool:
    """True when ``obj`` is a compiled kernel (a numba CPU dispatcher)."""
    return isinstance(obj, CPUDispatcher)


@functools.cache
def _pure_of(disp: Any) -> Callable[..., Any]:
    py = disp.py_func
    g = dict(py.__globals__)
    fn = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    fn.__doc__ = py.__doc__
    fn.__wrapped_kernel__ = disp  # type: ignore[attr-defined]
    # Replace kernels referenced by name with their pure versions (after creating fn,
    # so recursion through mutually referencing kernels terminates).
    for name in py.__code__.co_names:
        val = g.get(name)
        if is_kernel(val):
            g[name] = _pure_of(val)
    return fn


def pure(fn: Any) -> Callable[..., Any]:
    """Return the uncompiled reference of a kernel (identity for plain functions)."""
    return _pure_of(fn) if is_kernel(fn) else fn


_BOUND: dict = {}


def bind(template: Callable[..., Any], **kernels: Any) -> Any:
    """A compiled copy of the plain function ``template`` with the module globals ``kernels`` bound in.

    Written once, compiled per binding: ``bind(_closed_loop, _STEP=critic_step)`` or
    ``bind(_rk4_template, _F=dynamics)``. Inside the copy the bound kernels are globals, so numba calls (and,
    with ``@kernel(inline=True)``, inlines) them directly; a kernel passed as a value instead cannot be cached
    when the caller is itself a cached kernel, and costs reference counting per call. Each copy gets its own
    name (template + bound kernels), hence its own disk cache; a binding to a kernel from outside the package
    compiles once per process (nothing here tracks the user's file). Copies are memoised per binding.
    """
    key = (template, tuple(sorted(kernels.items(), key=lambda kv: kv[0])))
    try:
        return _BOUND[key]
    except (KeyError, TypeError):
        pass
    g = dict(template.__globals__)
    g.update(kernels)
    fn = types.FunctionType(template.__code__, g, template.__name__, template.__defaults__, template.__closure__)
    tags = []
    outside = False
    for name, k in sorted(kernels.items()):
        inner = getattr(k, "py_func", k)
        outside = outside or not inner.__module__.startswith("nanoctl.")
        tags.append(f"{inner.__module__}.{inner.__qualname__}".replace(".", "_").replace("<", "").replace(">", ""))
    fn.__qualname__ = fn.__name__ = f"{template.__name__}__{'__'.join(tags)}"
    fn.__doc__ = template.__doc__
    compiled = numba.njit(cache=False, nogil=True)(fn) if outside else kernel(fn)
    _BOUND[key] = compiled
    return compiled
