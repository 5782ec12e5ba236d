"""The ``nanoctl`` command: ``list``, ``config``, ``reproduce``, ``simulate`` (and ``drift`` when present).

Only this package turns a :class:`nanoctl.errors.NanoctlError` into one stderr
line and exit status 2 (STYLE.md, Sec. 8).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import sys
from pathlib import Path

from nanoctl import __version__
from nanoctl.errors import ConfigError, NanoctlError

__all__ = ["main", "build_parser"]

# Optional command groups contributed by other parts of the package: module -> register(subparsers)
_COMMAND_GROUPS = ("nanoctl.cli.drift", "nanoctl.cli.sweep")


class _Parser(argparse.ArgumentParser):
    """argparse with errors as one line and exit status 2."""

    def error(self, message: str) -> None:  # noqa: D102
        sys.stderr.write(f"nanoctl: error: {message}\n")
        raise SystemExit(2)


def _cmd_list(args: argparse.Namespace) -> int:
    from nanoctl._catalog import CONTROLLER_NAMES, PLANT_NAMES
    from nanoctl.experiments.registry import available, load

    mods = [(name, load(name)) for name in available()]
    print("experiments:")
    for name, mod in mods:
        print(f"  {name:<12} {mod.PAPER:<8} {mod.TITLE}")
    for what in ("PLANTS", "CONTROLLERS"):
        print(f"{what.lower()} (per experiment):")
        for name, mod in mods:
            for k, v in getattr(mod, what, {}).items():
                print(f"  {name + ':' + k:<36} {v}")
    print("for your own loops (nanoctl.simulate):")
    print(f"  nanoctl.make_plant: {', '.join(PLANT_NAMES)}")
    print(f"  nanoctl.make_controller: {', '.join(CONTROLLER_NAMES)}")
    print("settings: `nanoctl config NAME` prints every key of an experiment with its default, unit and meaning;")
    print("          change them with `--set KEY=VALUE` or `--config FILE` (see `nanoctl reproduce --help`).")
    return 0


def _cmd_config(args: argparse.Namespace) -> int:
    from nanoctl.config import to_commented_toml
    from nanoctl.experiments.registry import load

    mod = load(args.name)
    title = (f"nanoctl {__version__}: every key of the '{args.name}' experiment ({mod.PAPER}, {mod.TITLE}) with its "
             f"default.\nEdit and run with `nanoctl reproduce {args.name} --config FILE`"
             + (" or `nanoctl simulate FILE --out DIR`." if hasattr(mod, "simulate_one") else "."))
    sys.stdout.write(to_commented_toml(mod.Config, header={"experiment": args.name}, title=title))
    return 0


def _unique(names: list[str]) -> list[str]:
    return list(dict.fromkeys(names))


def _check_prefixed_sets(sets: list[str], names: list[str]) -> None:
    """``NAME.key=value`` for an experiment that is not being run is an error (it would be silently ignored)."""
    from nanoctl.experiments.registry import EXPERIMENTS, load

    for item in sets:
        head = item.split("=", 1)[0].strip().split(".", 1)
        section = any(head[0] in load(n).Config.model_fields for n in names)  # e.g. pushing_rl's 'drift'
        if len(head) == 2 and head[0] in EXPERIMENTS and head[0] not in names and not section:
            raise ConfigError(f"--set {item!r}: experiment '{head[0]}' is not being run (running: "
                              f"{', '.join(names)}); add it to the names or drop the setting.")


def _config_file_for(path: str | None, names: list[str]) -> dict[str, dict]:
    """``--config FILE`` for reproduce: name -> its keys (key ``experiment`` says which, else every name)."""
    if path is None:
        return {}
    from nanoctl.config import load_config_file

    data = load_config_file(path)
    which = data.pop("experiment", None)
    if which is None:
        return {n: data for n in names}
    if not isinstance(which, str) or which not in names:
        raise ConfigError(f"configuration file '{path}': experiment = {which!r} is not among the experiments being "
                          f"run ({', '.join(names)}).")
    return {which: data}


def _present_summaries(out: Path, ran: list[dict]) -> list[dict]:
    """The summaries just made plus those of the other experiments already in ``out`` (paper order)."""
    from nanoctl.experiments.registry import EXPERIMENTS

    have = {s["experiment"]: s for s in ran}
    for name in EXPERIMENTS:
        f = out / name / "summary.json"
        if name not in have and f.is_file():
            try:
                s = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(s, dict) and s.get("experiment") == name and "paper" in s:
                # an interrupted summary is this run's (the experiment it stopped), not an earlier one
                have[name] = {**s, "from_earlier_run": s.get("status") != "interrupted"}
    return [have[n] for n in EXPERIMENTS if n in have]


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from nanoctl._jit import first_run_notice
    from nanoctl.cli._interrupt import at_forced_exit
    from nanoctl.cli._output import check_out_dir, make_out_dir
    from nanoctl.experiments.lanes import run_lanes
    from nanoctl.experiments.registry import (Progress, available, is_interrupt, load, resolve_config, run_experiment,
                                              write_failed_summary)
    from nanoctl.experiments.report import write_report

    names = _unique(args.names) or available()
    for n in names:
        load(n)
    _check_prefixed_sets(args.set, names)
    files = _config_file_for(args.config, names)
    # unknown names, invalid configurations and what cannot finish fail before anything runs
    cfgs = {n: resolve_config(load(n), quick=args.quick, overrides=args.set, file_data=files.get(n), running=names)
            for n in names}
    lanes = _lanes_for(args.jobs, names)
    out = check_out_dir(args.out)
    make_out_dir(out)
    progress = Progress(quiet=args.quiet)
    summaries: list[dict] = []
    notice = first_run_notice(lanes=lanes)
    if notice:
        progress.log(f"[nanoctl] {notice}")

    def run_one(n: str) -> dict:
        return run_experiment(n, out, quick=args.quick, seed=args.seed, overrides=args.set, progress=progress,
                              cfg=cfgs[n])

    def done(n: str, s: dict) -> None:
        progress.log(f"[nanoctl] {n}: {s['status']} in {s['wall_time_s']:.1f} s"
                     + (f" ({s['message']})" if s["message"] else ""))
        summaries.append(s)
        write_report(out, _present_summaries(out, summaries))  # keep what we have after every experiment

    def lost(n: str, message: str) -> dict:
        s = write_failed_summary(n, out, cfg=cfgs[n], seed=args.seed, quick=args.quick, message=message)
        done(n, s)
        return s

    try:
        with at_forced_exit(lambda: _write_report_quietly(out, summaries)):  # the watchdog's way out too
            if lanes > 1:  # several experiments at once (nanoctl.experiments.lanes)
                run_lanes(names, run_one, lanes=lanes, on_start=lambda n: progress.log(f"[nanoctl] {n} ..."),
                          on_done=done, on_lost=lost)
            else:
                for n in names:
                    progress.log(f"[nanoctl] {n} ...")
                    done(n, run_one(n))
    except BaseException as exc:  # an interrupt may arrive wrapped (numba's compiler, a worker thread)
        if is_interrupt(exc):
            _write_report_quietly(out, summaries)
        raise
    md, _ = write_report(out, _present_summaries(out, summaries))
    progress.log(f"[nanoctl] report: {md}")
    failed = [s["experiment"] for s in summaries if s["status"] != "ok"]
    if failed:
        sys.stderr.write(f"nanoctl: error: experiments failed: {', '.join(failed)} (see their summary.json).\n")
        return 1
    return 0


def _lanes_for(jobs: int | None, names: list[str]) -> int:
    """How many experiments ``reproduce`` runs at once: ``--jobs``, else (auto) as many as there are cores and
    experiments. numba compiles in one process at a time, and the experiments' own trial pools leave cores idle
    between their phases: on this 2-core machine two at a time took a first ``--quick`` run from 119 to 60 s, a
    warm one from 39 to 21 s and the full run from 153 to 87 s (docs/architecture.md, "Cold and warm runs").
    1 inside a sweep's task (``NANOCTL_WORKERS=1``) or without fork."""
    import multiprocessing as mp

    from nanoctl.experiments.executor import default_workers

    fork = "fork" in mp.get_all_start_methods()
    if jobs is not None:
        if jobs > 1 and not fork:
            raise ConfigError(f"--jobs {jobs} needs processes started by fork (Linux, macOS); use --jobs 1.")
        return min(jobs, max(1, len(names)))
    if len(names) < 2 or not fork or os.environ.get("NANOCTL_WORKERS", "").strip() == "1":
        return 1
    return max(1, min(len(names), default_workers()))


def _jobs(text: str) -> int:
    """argparse type of ``--jobs``: a whole number >= 1."""
    try:
        v = int(text.strip(), 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _write_report_quietly(out: Path, summaries: list[dict]) -> None:
    """The report of what ran before an interrupt (with the interrupted experiment's summary)."""
    from nanoctl.experiments.report import write_report

    try:
        write_report(out, _present_summaries(out, summaries))
    except Exception:  # noqa: BLE001 - best effort on the way out; the summaries are already written
        pass


def _sim_config_class(mod):
    for attr in ("SimConfig", "SimulateConfig"):
        if hasattr(mod, attr):
            return getattr(mod, attr)
    return mod.Config


def _cmd_simulate(args: argparse.Namespace) -> int:
    from nanoctl.cli._output import check_out_dir, make_out_dir, remove_if_new
    from nanoctl.config import apply_overrides, load_config_file, validate
    from nanoctl.experiments.registry import Progress, check_budget, clear_stale, config_notes, load, to_jsonable
    from nanoctl.sim.trajectory import provenance

    data = apply_overrides(load_config_file(args.config), args.set)
    name = data.pop("experiment", None)
    if not isinstance(name, str):
        raise ConfigError(f"configuration file '{args.config}': key 'experiment' (an experiment name) is required.")
    mod = load(name)
    if not hasattr(mod, "simulate_one"):
        raise ConfigError(f"experiment '{name}' has no single-run simulation; use `nanoctl reproduce {name}`.")
    try:
        cfg = validate(_sim_config_class(mod), data)
        check_budget(name, cfg, single=True)
    except ConfigError as exc:
        raise ConfigError(f"configuration file '{args.config}': {exc}") from None
    resolved = cfg.model_dump(mode="json")  # the configuration with every default, as the run sees it
    out = check_out_dir(args.out)
    created = make_out_dir(out)
    clear_stale(out)
    if not args.quiet:
        for note in config_notes(name, cfg):
            print(f"[nanoctl] note: {note}")
    try:
        with provenance(config={"experiment": name, **resolved}, seed=args.seed):
            summary = mod.simulate_one(data, out, seed=args.seed, progress=Progress(quiet=args.quiet))
    except NanoctlError:
        if not any(out.iterdir()):
            remove_if_new(created)
        raise
    with open(out / "summary.json", "w") as fh:
        json.dump(to_jsonable({"experiment": name, "seed": args.seed, "version": __version__, "config": resolved,
                               **summary}), fh, indent=2, allow_nan=False)
    if not args.quiet:
        print(f"[nanoctl] {name}: {summary.get('status', 'ok')} -> {out / 'summary.json'}")
    return 0 if summary.get("status", "ok") == "ok" else 1


_SEED_MAX = 2**63 - 1


def _seed(text: str) -> int:
    """argparse type of ``--seed``: an integer in 0..2**63-1."""
    try:
        v = int(text.strip(), 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer in 0..{_SEED_MAX} (2**63-1), got {text!r}") from None
    if not 0 <= v <= _SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be in 0..{_SEED_MAX} (2**63-1), got {v}")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nanoctl``."""
    p = _Parser(prog="nanoctl", description="Neural-network control for micro/nano robotics (Q. Yang's dissertation).")
    p.add_argument("--version", action="version", version=f"nanoctl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("list", help="name every experiment, plant and controller")
    s.set_defaults(func=_cmd_list)

    s = sub.add_parser("config", help="print every configuration key of an experiment, with its default, as TOML",
                       description="Print every key of an experiment's configuration with its default as TOML, "
                                   "each line commented with its unit and meaning. Save it, edit it and pass it "
                                   "to `nanoctl reproduce NAME --config FILE` (or `nanoctl simulate FILE`); "
                                   "single keys can also be changed with `--set KEY=VALUE`.")
    s.add_argument("name", help="experiment (see `nanoctl list`)")
    s.set_defaults(func=_cmd_config)

    s = sub.add_parser("reproduce", help="run experiments and write summaries, figures and the report")
    s.add_argument("names", nargs="*", help="experiments to run (all when none is named)")
    s.add_argument("--out", default="results", help="output folder (default: results)")
    s.add_argument("--quick", action="store_true", help="shortened configurations for smoke tests")
    s.add_argument("--seed", type=_seed, default=0, help="base seed, 0..2**63-1 (default 0)")
    s.add_argument("--config", default=None, metavar="FILE",
                   help="configuration file (TOML/YAML), e.g. from `nanoctl config NAME`")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a configuration value by dotted key (keys: `nanoctl config NAME`); "
                        "NAME.KEY=VALUE for one experiment only")
    s.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                   help="experiments run at once, each in its own process (default: as many as there are cores "
                        "and experiments; 1 runs them one after the other in this process)")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=_cmd_reproduce)

    s = sub.add_parser("simulate", help="run one configured closed loop from a TOML/YAML file")
    s.add_argument("config", help="configuration file (.toml, .yaml); key 'experiment' picks the set-up")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--seed", type=_seed, default=0, help="seed, 0..2**63-1 (default 0)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the file (keys: `nanoctl config NAME`)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_simulate)

    for modname in _COMMAND_GROUPS:
        if importlib.util.find_spec(modname) is not None:
            importlib.import_module(modname).register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 bad input, 130 Ctrl-C, 143 SIGTERM).

    Run from the command line (``argv`` None), an interrupt ends the process at once after its one line,
    without waiting for worker threads still inside compiled code.
    """
    from nanoctl.cli._interrupt import claim_exit, exit_status, handle_signals
    from nanoctl.experiments.registry import is_interrupt

    parser = build_parser()
    args = parser.parse_args(argv)
    if hasattr(args, "seed") and (type(args.seed) is not int):  # argparse drops a value '--' without calling type
        parser.error(f"argument --seed: must be an integer in 0..{_SEED_MAX} (2**63-1), got {args.seed!r}")
    with handle_signals():
        try:
            return int(args.func(args) or 0)
        except NanoctlError as exc:
            sys.stderr.write(f"nanoctl: error: {exc}\n")
            return 2
        except BrokenPipeError:  # the reader went away (`nanoctl list | head`): stop quietly, as cat does
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes stdout at exit
            return 141  # 128 + SIGPIPE, the shell's status for a command ended by a closed pipe
        except BaseException as exc:
            if not is_interrupt(exc):
                raise
            if not claim_exit():  # the watchdog is already reporting and ending the process
                import time

                time.sleep(10)
            code = exit_status()
            sys.stderr.write(f"nanoctl: interrupted ({'SIGTERM' if code == 143 else 'Ctrl-C'}); "
                             "the stopped experiment's summary says status: interrupted\n")
            if argv is None:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
            return code


if __name__ == "__main__":
    raise SystemExit(main())
