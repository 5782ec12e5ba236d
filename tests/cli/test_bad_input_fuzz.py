"""Bad input, generated and listed: exit status 2, exactly one stderr line, no traceback, nothing written.

The CLI runs in-process (``main(argv)``) in a fresh folder; ``run_experiment`` and every
``simulate_one`` are replaced by a function that fails the test, so an input that slipped
through validation is caught at once instead of starting a run. Every case of issue 12's
list is an explicit example (``ISSUE_CASES``); Hypothesis generates the rest from the
experiments' own keys and types.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
import typing
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nanoctl.cli.main import main
from nanoctl.config import describe_fields
from nanoctl.experiments import registry

NAMES = registry.available()
GOOD_TOML = 'experiment = "pendulum"\nduration_s = 2.0\n'


class _Ran(AssertionError):
    pass


def _no_run(*a, **k):
    raise _Ran("bad input reached a run")


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) + ("/" if p.is_dir() else f":{p.stat().st_size}") for p in root.rglob("*")}


def run_cli(argv: list[str], files: dict[str, bytes] | None = None) -> tuple[int, str, str]:
    """Run ``main(argv)`` in a fresh folder holding ``files``; assert the folder is unchanged afterwards."""
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        for name, data in (files or {}).items():
            (root / name).write_bytes(data)
        (root / "a_file").write_text("x")
        before = _tree(root)
        out, err = io.StringIO(), io.StringIO()
        cwd = os.getcwd()
        patches = [mock.patch.object(registry, "run_experiment", _no_run)]
        patches += [mock.patch.object(registry.load(n), "simulate_one", _no_run) for n in NAMES
                    if hasattr(registry.load(n), "simulate_one")]
        os.chdir(root)
        try:
            with contextlib.ExitStack() as stack:
                for p in patches:
                    stack.enter_context(p)
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                    try:
                        rc = main(argv)
                    except SystemExit as exc:  # argparse
                        rc = exc.code
        finally:
            os.chdir(cwd)
        after = _tree(root)
    assert before == after, f"{argv}: wrote {sorted(after - before)}"
    return rc, out.getvalue(), err.getvalue()


def assert_refused(argv: list[str], files: dict[str, bytes] | None = None, match: str | None = None) -> str:
    rc, out, err = run_cli(argv, files)
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1, (argv, err)
    assert "Traceback" not in err and lines[0].startswith("nanoctl: error: "), (argv, err)
    if match is not None:
        assert match in err, (argv, err)
    return err


# ------------------------------------------------------------------ every case of issue 12, explicitly
LONG = "d" * 300
ISSUE_CASES = [
    # --out: an existing file, /proc/x, read-only (see test_unwritable_out), 300 characters, empty
    (["reproduce", "pendulum", "--out", "a_file"], None, "existing file"),
    (["reproduce", "pendulum", "--out", "a_file/sub"], None, "is a file"),
    (["reproduce", "pendulum", "--out", "/proc/x"], None, "/proc"),
    (["reproduce", "pendulum", "--out", LONG], None, "too long"),
    (["reproduce", "pendulum", "--out", ""], None, "empty"),
    (["reproduce", "pendulum", "--out", "   "], None, "empty"),
    (["simulate", "ok.toml", "--out", "a_file"], {"ok.toml": GOOD_TOML.encode()}, "existing file"),
    (["simulate", "ok.toml", "--out", "/proc/x"], {"ok.toml": GOOD_TOML.encode()}, "/proc"),
    (["simulate", "ok.toml", "--out", "/sys/x/y"], {"ok.toml": GOOD_TOML.encode()}, "/sys"),
    (["simulate", "ok.toml", "--out", LONG], {"ok.toml": GOOD_TOML.encode()}, "too long"),
    (["simulate", "ok.toml", "--out", ""], {"ok.toml": GOOD_TOML.encode()}, "empty"),
    # simulate: a file that is not UTF-8, noise_bound = inf, duration_s = 1e9, bad seeds
    (["simulate", "bad.toml", "--out", "o"], {"bad.toml": b'experiment = "pendulum"\n# \xff\xfe\x80\n'}, "UTF-8"),
    (["simulate", "inf.toml", "--out", "o"], {"inf.toml": b'experiment = "pendulum"\nnoise_bound = inf\n'},
     "noise_bound"),
    (["simulate", "long.toml", "--out", "o"], {"long.toml": b'experiment = "pendulum"\nduration_s = 1e9\n'}, "GiB"),
    (["simulate", "ok.toml", "--out", "o", "--seed", "-5"], {"ok.toml": GOOD_TOML.encode()}, "--seed"),
    (["simulate", "ok.toml", "--out", "o", "--seed", str(2**64)], {"ok.toml": GOOD_TOML.encode()}, "--seed"),
    (["simulate", "ok.toml", "--out", "o", "--set", "controller='bang'"], {"ok.toml": GOOD_TOML.encode()},
     "controller"),
    # reproduce: accepted-but-wrong before
    (["reproduce", "pendulum", "--out", "o", "--seed", "-1"], None, "--seed"),
    (["reproduce", "pendulum", "--out", "o", "--seed", str(2**64)], None, "--seed"),
    (["reproduce", "pendulum", "--out", "o", "--set", "duration_s=1e-9"], None, "duration_s"),
    (["reproduce", "pendulum", "--out", "o", "--set", "m=.inf"], None, "'m' = inf"),
    (["reproduce", "pendulum", "--out", "o", "--set", "noise_bound=.inf"], None, "noise_bound"),
    (["reproduce", "pendulum", "--out", "o", "--set", "trials=true"], None, "integer"),
    (["reproduce", "pendulum", "--out", "o", "--set", "trials='2'"], None, "integer"),
    (["reproduce", "pendulum", "--out", "o", "--set", "torque_bound=inf"], None, "torque_bound"),
    (["reproduce", "pendulum", "--out", "o", "--set", "observer.l2=.nan"], None, "observer.l2"),
    (["reproduce", "pendulum", "--out", "o", "--set", "torque_sweep=[.nan]"], None, "torque_sweep"),
    (["reproduce", "pendulum", "--out", "o", "--set", "two_link.trials=2"], None, "not being run"),
    (["reproduce", "pendulum", "--out", "o", "--set", "sweep_trials=1000000000"], None, "sweep_trials"),
    (["reproduce", "pendulum", "--out", "o", "--set", "sweep_trials=100000", "--set", "trials=100000", "--set",
      "duration_s=20000"], None, " h ("),  # each within its limit, together > 24 h: the time estimate refuses
    (["reproduce", "drift", "--out", "o", "--set", "prediction.hours=1e6"], None, "GiB"),
    (["reproduce", "pendulum", "--out", "o", "--set", "trails=3"], None, "did you mean 'trials'"),
    (["reproduce", "pendulm", "--out", "o"], None, "did you mean 'pendulum'"),
    (["config", "pendulm"], None, "did you mean 'pendulum'"),
    (["reproduce", "pendulum", "--out", "o", "--config", "bad.toml"], {"bad.toml": b"trials = \xff\n"}, "UTF-8"),
    (["reproduce", "pendulum", "--out", "o", "--config", "c.toml"], {"c.toml": b"trials = true\n"}, "integer"),
    (["reproduce", "pendulum", "--out", "o", "--config", "c.toml"], {"c.toml": b'experiment = "two_link"\n'},
     "not among"),
    (["list", "extra"], None, "unrecognized"),
]


@pytest.mark.parametrize("argv, files, match", ISSUE_CASES, ids=[f"{i}-{' '.join(c[0])[:50]}"
                                                                   for i, c in enumerate(ISSUE_CASES)])
def test_issue_cases_refused(argv, files, match):
    assert_refused(argv, files, match)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_unwritable_out(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert_refused(["reproduce", "pendulum", "--out", str(ro / "x")], match="not writable")
    finally:
        ro.chmod(0o755)


# ------------------------------------------------------------------ generated
def _leaf_fields(model, prefix=""):
    """(dotted key, annotation) of every leaf key of a configuration model."""
    out = []
    for name, f in model.model_fields.items():
        a = f.annotation
        if isinstance(a, type) and hasattr(a, "model_fields"):
            out += _leaf_fields(a, prefix + name + ".")
        else:
            out.append((prefix + name, a))
    return out


FIELDS = [(n, k, a) for n in NAMES for k, a in _leaf_fields(registry.load(n).Config)]
KEYS = {n: {k for k, _, _ in describe_fields(registry.load(n).Config)} for n in NAMES}


def _bad_values(annotation) -> list[str]:
    """``--set`` values (TOML/YAML text) that are not of the key's type, or not finite."""
    non_finite = [".inf", "-.inf", ".nan", "inf", "nan", "-inf"]
    if annotation is bool:
        return ["2", "0", "1.5", "'true'", "[true]", "{a = 1}"]
    if annotation is int:
        return ["true", "false", "'2'", "2.5", "1e3", "[1]", "{a = 1}"] + non_finite
    if annotation is float or annotation == (float | None):
        return ["true", "'2.0'", "'x'", "[1.0]", "{a = 1}"] + non_finite
    if annotation is str or typing.get_origin(annotation) is typing.Literal:
        return ["3", "true", "2.5", "[1]", "{a = 1}"] if annotation is str else ["3", "true", "'no_such_choice'", "[1]"]
    origin = typing.get_origin(annotation)
    if origin in (list, tuple):
        return ["3", "true", "'x'", "[[1], [2]]", "{a = 1}", "[.nan]", "[.inf, 1.0]"]
    return ["{a = 1}"]


@st.composite
def bad_set(draw):
    name, key, ann = draw(st.sampled_from(FIELDS))
    value = draw(st.sampled_from(_bad_values(ann)))
    if ann is typing.Any:  # nothing is wrong for an untyped key
        value = "{a = 1}"
    return name, f"{key}={value}"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=bad_set(), prefixed=st.booleans(), seed=st.integers(0, 2**63 - 1))
def test_generated_wrong_type_or_non_finite_set_is_refused(case, prefixed, seed):
    name, item = case
    assert_refused(["reproduce", name, "--out", "o", "--seed", str(seed), "--set",
                    f"{name}.{item}" if prefixed else item])


def _misspell(draw, key: str) -> str:
    leaf = key.rsplit(".", 1)[-1]
    i = draw(st.integers(0, len(leaf) - 1))
    how = draw(st.sampled_from(["drop", "double", "swap", "upper"]))
    if how == "drop" and len(leaf) > 1:
        leaf2 = leaf[:i] + leaf[i + 1:]
    elif how == "swap" and i + 1 < len(leaf):
        leaf2 = leaf[:i] + leaf[i + 1] + leaf[i] + leaf[i + 2:]
    elif how == "upper":
        leaf2 = leaf[:i] + leaf[i].swapcase() + leaf[i + 1:]
    else:
        leaf2 = leaf[:i] + leaf[i] + leaf[i:]
    return key[: len(key) - len(leaf)] + leaf2


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_generated_misspelt_key_is_refused_with_a_suggestion(data):
    name, key, _ = data.draw(st.sampled_from(FIELDS))
    bad = _misspell(data.draw, key)
    if bad in KEYS[name]:
        return  # the edit made another valid key (e.g. Q -> q is not, but L1 -> l1 in observers is)
    err = assert_refused(["reproduce", name, "--out", "o", "--set", f"{bad}=1"])
    assert "unknown configuration key" in err or "is a value, not a section" in err or "section" in err


_BAD_SEEDS = st.one_of(st.integers(max_value=-1), st.integers(min_value=2**63), st.sampled_from(
    ["1.5", "abc", "", "0x10", "1e3", "--", "nan", "∞"]))


@settings(max_examples=60, deadline=None)
@given(seed=_BAD_SEEDS, cmd=st.sampled_from(["reproduce", "simulate"]))
def test_generated_bad_seed_is_refused(seed, cmd):
    head = ["reproduce", "pendulum"] if cmd == "reproduce" else ["simulate", "ok.toml"]
    assert_refused(head + ["--out", "o", f"--seed={seed}"], {"ok.toml": GOOD_TOML.encode()}, "--seed")


_BAD_OUT = st.one_of(
    st.sampled_from(["", " ", "\t", "a_file", "a_file/x", "a_file/x/y", "/proc/x", "/proc/self/x", "/sys/x"]),
    st.integers(256, 600).map(lambda n: "o" * n),
    st.integers(256, 400).map(lambda n: "ok/" + "p" * n + "/q"),
    st.integers(1100, 1500).map(lambda n: "/".join(["abc"] * n)),  # > 4096 bytes in all
)


@settings(max_examples=60, deadline=None)
@given(out=_BAD_OUT, cmd=st.sampled_from(["reproduce", "simulate"]))
def test_generated_bad_out_is_refused(out, cmd):
    head = ["reproduce", "pendulum"] if cmd == "reproduce" else ["simulate", "ok.toml"]
    assert_refused(head + ["--out", out], {"ok.toml": GOOD_TOML.encode()})


_BAD_FILES = st.one_of(
    st.binary(min_size=1, max_size=40).map(lambda b: b'experiment = "pendulum"\n# ' + b"\xff" + b + b"\n"),
    st.sampled_from([b"experiment = ", b"[[[", b"experiment = 3\n", b'experiment = "nosuch"\n', b"a = 1\n",
                     b'experiment = "pendulum"\ntrials = "2"\n', b'experiment = "pendulum"\nm = nan\n',
                     b'experiment = "pendulum"\ndt = -inf\n', b'experiment = "pendulum"\nduration_s = 1e300\n',
                     b'experiment = "pendulum"\nobserver = 3\n', b'experiment = "pendulum"\ntrials = 1.0\n',
                     b'experiment = "pickup"\n[sim]\nseeds = true\n', b'experiment = "drift"\n',
                     b'experiment = "pickup"\n[sim]\nduration = 1e9\n']),
)


@settings(max_examples=60, deadline=None)
@given(content=_BAD_FILES, suffix=st.sampled_from([".toml", ".toml", ".yaml", ".txt"]))
def test_generated_bad_simulate_file_is_refused(content, suffix):
    if suffix == ".yaml":
        content = content.replace(b" = ", b": ")
    assert_refused(["simulate", f"c{suffix}", "--out", "o"], {f"c{suffix}": content})


@settings(max_examples=40, deadline=None)
@given(name=st.text(min_size=1, max_size=20).filter(lambda s: s not in NAMES and not s.startswith("-")),
       cmd=st.sampled_from(["reproduce", "config"]))
def test_generated_unknown_experiment_is_refused(name, cmd):
    assert_refused([cmd, name] + (["--out", "o"] if cmd == "reproduce" else []))


@settings(max_examples=30, deadline=None)
@given(other=st.sampled_from(NAMES), run=st.sampled_from(NAMES))
def test_generated_set_for_an_experiment_not_run_is_refused(other, run):
    if other == run:
        return
    # pushing and pushing_rl have a section named 'drift': there, drift.x is their own (unknown) key
    section = other in registry.load(run).Config.model_fields
    assert_refused(["reproduce", run, "--out", "o", "--set", f"{other}.x=1"],
                   match="unknown configuration key 'drift.x'" if section else "not being run")


# ------------------------------------------------------------------ drift commands (issue 10), explicitly
def _npy_bytes() -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.save(buf, np.random.default_rng(0).normal(size=(3, 64, 64)))
    return buf.getvalue()


def _tif_bytes() -> bytes:
    import numpy as np
    import tifffile

    buf = io.BytesIO()
    tifffile.imwrite(buf, np.random.default_rng(0).normal(size=(3, 64, 64)).astype(np.float32), photometric="minisblack")
    return buf.getvalue()


_RANDOM = bytes(range(256)) * 8 + b"\x00\xff" * 512  # not any AFM format
NPY = {"s.npy": _npy_bytes()}
TIF = {"s.tif": _tif_bytes()}
DRIFT_CASES = [
    (["drift", cmd, "s.npy", "--out", out], NPY, m)
    for cmd in ("estimate", "correct")
    for out, m in (("a_file", "existing file"), ("a_file/sub", "is a file"), ("/proc/x", "/proc"),
                   (LONG, "too long"), ("", "empty"))
] + [
    (["drift", "estimate", "s.npy", "--out", "o", "--vector-frame", v], NPY, "--vector-frame") for v in ("0", "3", "-1")
] + [
    (["drift", "estimate", "s.npy", "--out", "o", "--vector-frame", "x"], NPY, "invalid int"),
    (["drift", "estimate", "s.npy", "--out", "o", "--channel", "NOPE"], NPY, "one channel only"),
    (["drift", "correct", "s.tif", "--out", "o", "--channel", "NOPE"], TIF, "one channel only"),
    (["drift", "estimate", "r.spm", "--out", "o"], {"r.spm": _RANDOM}, "r.spm"),
    (["drift", "correct", "t.001", "--out", "o"], {"t.001": b"just some text\nnot a Bruker file\n" * 20}, "t.001"),
    (["drift", "watch", ".", "--once", "--poll-s", "-1"], NPY, "--poll-s"),
    (["drift", "watch", ".", "--poll-s", "nan"], NPY, "--poll-s"),
    (["drift", "watch", ".", "--once", "--csv", "a_file/x.csv"], NPY, "existing file"),
    (["drift", "watch", ".", "--once", "--csv", "/proc/x/d.csv"], NPY, "/proc"),
    (["drift", "watch", ".", "--once", "--csv", LONG + ".csv"], NPY, "too long"),
    (["drift", "watch", ".", "--once"], {"r.spm": _RANDOM}, "r.spm"),
    (["drift", "watch", ".", "--once", "--channel", "NOPE"], NPY, "one channel only"),
]


@pytest.mark.parametrize("argv, files, match", DRIFT_CASES, ids=[f"{i}-{' '.join(c[0])[:50]}"
                                                                   for i, c in enumerate(DRIFT_CASES)])
def test_drift_cases_refused(argv, files, match):
    assert_refused(argv, files, match)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
@pytest.mark.parametrize("cmd", ["estimate", "correct"])
def test_drift_unwritable_out(tmp_path, cmd):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert_refused(["drift", cmd, str(ro / "s.npy"), "--out", str(ro / "x")], match="not writable")
    finally:
        ro.chmod(0o755)
