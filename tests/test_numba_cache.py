"""The on-disk numba cache is reused across processes, also for kernels that take a kernel argument."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import numpy as np
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics
from nanoctl.sim.integrators import rk4_zoh
x = rk4_zoh(pendulum_dynamics, 0.0, np.array([0.1, 0.0]), np.array([0.0]), PendulumParams().as_array(), 0.05, 2)
print(repr(float(x[0])))
"""


def _run(cache: Path) -> str:
    env = dict(os.environ, NANOCTL_NUMBA_CACHE_DIR=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return res.stdout.strip()


def test_second_process_loads_the_kernel_with_a_kernel_argument(tmp_path):
    first = _run(tmp_path)
    second = _run(tmp_path)
    assert first == second
    # one machine-code file for rk4_zoh: the second process found the first one's entry (before the stable
    # dispatcher UUIDs of nanoctl._jit, every process appended a new one)
    files = sorted(p.name for p in tmp_path.rglob("integrators.rk4_zoh-*.nbc"))
    assert len(files) == 1, files


def test_only_package_kernels_get_a_stable_uuid(tmp_path, monkeypatch):
    from nanoctl.plants.pendulum import pendulum_dynamics

    assert pendulum_dynamics._uuid.endswith("nanoctl.plants.pendulum.pendulum_dynamics")
    (tmp_path / "user_plant.py").write_text(
        "from nanoctl._jit import kernel\n\n@kernel\ndef my_dynamics(t, x, u, p):\n    return -x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import user_plant

    # a user's kernel keeps numba's random UUID: nothing here tracks edits of the user's files
    assert not user_plant.my_dynamics._uuid.startswith("nanoctl:")


def test_first_run_notice_says_compiling_when_the_cache_is_empty(tmp_path):
    from nanoctl import _jit

    d = tmp_path / "empty"
    assert _jit.cache_is_cold(d)  # no folder yet
    d.mkdir()
    (d / "sim").mkdir()
    (d / "sim" / "x.py").write_text("")  # a folder with no cache index is still cold
    assert _jit.cache_is_cold(d)
    assert _jit.first_run_notice(d) == (f"compiling numerical kernels once, about {_jit.COLD_EXTRA_S} s "
                                        f"(later runs load them from {d})")
    half = round(_jit.COLD_EXTRA_S / 2 / 5) * 5  # two experiments compiling at once (reproduce --jobs 2)
    assert _jit.first_run_notice(d, lanes=2) == (f"compiling numerical kernels once, about {half} s, "
                                                 f"2 experiments at a time (later runs load them from {d})")
    (d / "sim" / "x.nbi").write_bytes(b"")
    assert not _jit.cache_is_cold(d) and _jit.first_run_notice(d) is None


@pytest.mark.parametrize("cold", [True, False], ids=["cold", "warm"])
def test_reproduce_prints_the_notice_once_before_the_first_experiment(tmp_path, capsys, monkeypatch, cold):
    import numba

    from nanoctl import _jit
    from nanoctl.cli.main import main
    from nanoctl.experiments import registry, report

    cache = tmp_path / "cache"
    (cache / "sim").mkdir(parents=True)
    if not cold:
        (cache / "sim" / "x.nbi").write_bytes(b"")
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(cache))

    def fake_run(name, out, **kw):  # no experiment runs: only the order of the lines is tested
        print(f"running {name}")
        return {"experiment": name, "status": "ok", "wall_time_s": 0.0, "message": ""}

    monkeypatch.setattr(registry, "run_experiment", fake_run)
    monkeypatch.setattr(report, "write_report", lambda out, summaries: (out / "report.md", None))
    assert main(["reproduce", "pendulum", "two_link", "--quick", "--jobs", "1", "--out", str(tmp_path / "r")]) == 0
    lines = capsys.readouterr().out.splitlines()
    notes = [ln for ln in lines if "compiling numerical kernels once" in ln]
    if cold:
        want = (f"[nanoctl] compiling numerical kernels once, about {_jit.COLD_EXTRA_S} s "
                f"(later runs load them from {cache})")
        assert notes == [want]
        assert lines.index(notes[0]) < lines.index("running pendulum")
    else:
        assert notes == []



@pytest.mark.parametrize("names, cores, jobs, env, want", [
    (["pendulum", "two_link"], 2, None, None, 2),  # both cores
    (["pendulum", "two_link", "pickup"], 8, None, None, 3),  # no more lanes than experiments
    (["pendulum"], 2, None, None, 1),
    (["pendulum", "two_link"], 2, None, "1", 1),  # inside a sweep's task: already spread over the cores
    (["pendulum", "two_link"], 2, 1, None, 1),  # --jobs decides
    (["pendulum", "two_link", "pickup"], 2, 3, None, 3),
], ids=["two-cores", "eight-cores", "one-experiment", "sweep-task", "jobs-1", "jobs-3"])
def test_reproduce_runs_as_many_experiments_at_once_as_there_are_cores(monkeypatch, names, cores, jobs, env, want):
    from nanoctl.cli.main import _lanes_for
    from nanoctl.experiments import executor

    monkeypatch.setattr(executor, "default_workers", lambda: cores)
    if env is None:
        monkeypatch.delenv("NANOCTL_WORKERS", raising=False)
    else:
        monkeypatch.setenv("NANOCTL_WORKERS", env)
    assert _lanes_for(jobs, names) == want


INLINE_SCRIPT = """
import hashlib, re, sys
sys.path.insert(0, sys.argv[1])
import nanoctl._jit as J
import inl
inl.outer(3.0)
asm = inl.outer.inspect_asm(inl.outer.signatures[0])
asm = "\\n".join(l for l in asm.splitlines() if not l.lstrip().startswith((".file", ".ident", ".section")))
print(J._SHARED_INLINE_COPY, hashlib.sha256(asm.encode()).hexdigest(), repr(inl.outer(3.0)))
"""

INLINE_MODULE = '''
import numpy as np
import numba

@numba.njit(inline="always")
def a(x, v):
    for i in range(v.shape[0]):
        v[i] = np.sin(x + i) if i % 2 else np.cos(x * i)
    return v.sum()

@numba.njit(inline="always")
def b(x, v):
    s = a(x, v)
    if s > 0.0:
        s += a(2.0 * x, v)
    return s * x

@numba.njit
def outer(x):
    v = np.empty(5)
    t = 0.0
    for k in range(7):
        t += b(x + k, v) - a(x - k, v)
    return t
'''


def test_shared_memo_inline_copy_gives_the_same_machine_code(tmp_path):
    """The faster copy of inlined IR (nanoctl._jit._share_scope_in_inline_copies) compiles to the same code."""
    (tmp_path / "inl.py").write_text(INLINE_MODULE)
    out = {}
    for mode in ("shared", "numba"):
        env = dict(os.environ, NANOCTL_NUMBA_INLINE_COPY=mode, NUMBA_CACHE_DIR=str(tmp_path / mode))
        res = subprocess.run([sys.executable, "-c", INLINE_SCRIPT, str(tmp_path)], env=env, check=False,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr
        out[mode] = res.stdout.split()
    assert out["shared"][0] == "True" and out["numba"][0] == "False"  # applied, and switched off on request
    assert out["shared"][1:] == out["numba"][1:]  # same assembly (hash) and the same result


SHAPE_SCRIPT = r'''
import numpy as np
import nanoctl._jit as j
from nanoctl._jit import kernel

@kernel
def put(a, b):
    a[0] = b
    return a[0, 0]

print(j._PLAIN_SHAPE_ERRORS)
print(put(np.zeros((2, 3)), np.arange(3.0)))  # a correct assignment: the same result either way
try:
    put(np.zeros((2, 3)), np.ones(4))
except ValueError as e:
    print("ValueError:", e)
'''


def test_plain_shape_error_message_in_kernels(tmp_path):
    """nanoctl._jit._plain_shape_errors: a mismatched slice assignment still raises ValueError, plain message."""
    out = {}
    for mode in ("plain", "numba"):
        env = dict(os.environ, NANOCTL_NUMBA_SHAPE_ERRORS=mode, NUMBA_CACHE_DIR=str(tmp_path / mode))
        res = subprocess.run([sys.executable, "-c", SHAPE_SCRIPT], env=env, check=False,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr
        out[mode] = res.stdout.splitlines()
    assert out["plain"] == ["True", "0.0", "ValueError: cannot assign slice from input of different size"]
    assert out["numba"] == ["False", "0.0",
                            "ValueError: cannot assign slice of shape (3,) from input of shape (4,)"]
