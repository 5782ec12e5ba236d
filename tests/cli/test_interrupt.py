"""Ctrl-C and SIGTERM: the whole run stops within 2 s, exit 130 / 143, one line, ``status: interrupted``,
nothing after; a rerun clears what an earlier run left."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nanoctl.experiments.registry import clear_stale, is_interrupt

SRC = Path(__file__).resolve().parents[2] / "src"


def _interrupt(tmp_path: Path, wait_for: str, sig: int, delay: float, jobs: int = 1):
    out = tmp_path / "r"
    env = {**os.environ, "PYTHONPATH": str(SRC), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    p = subprocess.Popen([sys.executable, "-u", "-m", "nanoctl", "reproduce", "pendulum", "two_link", "--quick",
                          "--jobs", str(jobs), "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, cwd=tmp_path)
    seen = []
    try:
        while True:  # wait for the line that marks the point of the run to interrupt
            line = p.stdout.readline()
            seen.append(line)
            assert line, f"run ended before {wait_for!r}: {seen}"
            if wait_for in line:
                break
        time.sleep(delay)
        t0 = time.monotonic()
        p.send_signal(sig)
        rest, err = p.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    return p.returncode, took, rest, err, out


# (line to wait for, extra delay [s]): in pendulum's Python-level trial loop (threads), inside the
# compiled iLQR (numba) right after it starts, and at the start of the second experiment's trials
POINTS = [("[nanoctl] pendulum ...", 1.0, signal.SIGINT, "pendulum"),
          ("[pendulum] iLQR optimum", 0.05, signal.SIGINT, "pendulum"),
          ("[pendulum] iLQR optimum", 0.4, signal.SIGTERM, "pendulum"),
          ("[nanoctl] two_link ...", 0.1, signal.SIGINT, "two_link")]  # its trials (compiling, first time) in threads


@pytest.mark.slow
@pytest.mark.parametrize("wait_for, delay, sig, stopped", POINTS,
                         ids=["pendulum-trials", "pendulum-ilqr-compiled", "sigterm-ilqr", "two_link-start"])
def test_signal_stops_the_whole_run(tmp_path, wait_for, delay, sig, stopped):
    rc, took, rest, err, out = _interrupt(tmp_path, wait_for, sig, delay)
    assert rc == 128 + sig, (rc, err)
    assert took < 2.0, took
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nanoctl: interrupted") and "Traceback" not in err, err
    s = json.loads((out / stopped / "summary.json").read_text())
    assert s["status"] == "interrupted", s["message"]
    assert ("SIGTERM" if sig == signal.SIGTERM else "SIGINT") in s["message"]
    assert not (out / stopped / "error.txt").exists()
    if stopped == "pendulum":
        assert not (out / "two_link").exists()  # nothing after the interrupted experiment
    assert "[nanoctl] report" not in rest and ": ok in" not in rest.split(stopped)[-1]
    report = (out / "report.md").read_text()  # rewritten on the way out, by the main thread or the watchdog
    assert f"## {stopped}:" in report and "interrupted" in report


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_signal_stops_every_lane(tmp_path, sig):
    # two experiments at once (--jobs 2, what a first run does): the signal reaches this process only (as
    # SIGTERM from a scheduler does); both lanes stop, each experiment's summary says interrupted, one line
    rc, took, rest, err, out = _interrupt(tmp_path, "[nanoctl] two_link ...", sig, 0.5, jobs=2)
    assert rc == 128 + sig, (rc, err)
    assert took < 2.0, took
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nanoctl: interrupted") and "Traceback" not in err, err
    report = (out / "report.md").read_text()
    for name in ("pendulum", "two_link"):
        s = json.loads((out / name / "summary.json").read_text())
        assert s["status"] == "interrupted", (name, s["message"])
        assert f"## {name}:" in report
    assert "[nanoctl] report" not in rest


def test_keyboard_interrupt_inside_compiled_code_is_recognised():
    """Ctrl-C during a numba call surfaces as SystemError('... returned a result with an exception set')."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise SystemError("CPUDispatcher(<function ilqr>) returned a result with an exception set") from ki
    except SystemError as exc:
        assert is_interrupt(exc)
    assert not is_interrupt(SystemError("other"))
    assert not is_interrupt(ValueError("x"))


def test_rerun_clears_stale_files(tmp_path):
    d = tmp_path / "pendulum"
    d.mkdir()
    for f in ("summary.json", "error.txt", "old_figure.png"):
        (d / f).write_text("{}")
    clear_stale(d)
    assert d.is_dir() and not any(d.iterdir())
    sim = tmp_path / "run"  # a simulate folder: only the files a run writes are removed
    sim.mkdir()
    for f in ("summary.json", "error.txt", "trajectory.nc", "mine.txt"):
        (sim / f).write_text("x")
    clear_stale(sim)
    assert sorted(p.name for p in sim.iterdir()) == ["mine.txt"]
