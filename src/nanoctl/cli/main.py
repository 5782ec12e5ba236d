"""The ``nanoctl`` command: ``list``, ``reproduce``, ``simulate`` (and ``drift`` when present).

Only this package turns a :class:`nanoctl.errors.NanoctlError` into one stderr
line and exit status 2 (STYLE.md, Sec. 8).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
from pathlib import Path

from nanoctl import __version__
from nanoctl.errors import NanoctlError

__all__ = ["main", "build_parser"]

# Optional command groups contributed by other parts of the package: module -> register(subparsers)
_COMMAND_GROUPS = ("nanoctl.cli.drift", "nanoctl.cli.sweep")


class _Parser(argparse.ArgumentParser):
    """argparse with errors as one line and exit status 2."""

    def error(self, message: str) -> None:  # noqa: D102
        sys.stderr.write(f"nanoctl: error: {message}\n")
        raise SystemExit(2)


def _cmd_list(args: argparse.Namespace) -> int:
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
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from nanoctl.experiments.registry import Progress, available, load, resolve_config, run_experiment
    from nanoctl.experiments.report import write_report

    names = args.names or available()
    for n in names:  # unknown names and invalid configurations fail before anything runs
        resolve_config(load(n), quick=args.quick, overrides=args.set)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    progress = Progress(quiet=args.quiet)
    summaries = []
    for n in names:
        progress.log(f"[nanoctl] {n} ...")
        s = run_experiment(n, out, quick=args.quick, seed=args.seed, overrides=args.set, progress=progress)
        progress.log(f"[nanoctl] {n}: {s['status']} in {s['wall_time_s']:.1f} s" + (f" ({s['message']})" if s["message"] else ""))
        summaries.append(s)
        write_report(out, summaries)  # keep what we have after every experiment
    md, _ = write_report(out, summaries)
    progress.log(f"[nanoctl] report: {md}")
    failed = [s["experiment"] for s in summaries if s["status"] != "ok"]
    if failed:
        sys.stderr.write(f"nanoctl: error: experiments failed: {', '.join(failed)} (see their summary.json).\n")
        return 1
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from nanoctl.config import apply_overrides, load_config_file
    from nanoctl.errors import ConfigError
    from nanoctl.experiments.registry import Progress, load, resolve_simulate_config, to_jsonable
    from nanoctl.sim.trajectory import provenance

    data = apply_overrides(load_config_file(args.config), args.set)
    name = data.pop("experiment", None)
    if not isinstance(name, str):
        raise ConfigError(f"configuration file '{args.config}': key 'experiment' (an experiment name) is required.")
    mod = load(name)
    if not hasattr(mod, "simulate_one"):
        raise ConfigError(f"experiment '{name}' has no single-run simulation; use `nanoctl reproduce {name}`.")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    resolved = resolve_simulate_config(mod, data)  # the configuration with every default, as the run sees it
    with provenance(config={"experiment": name, **resolved}, seed=args.seed):
        summary = mod.simulate_one(data, out, seed=args.seed, progress=Progress(quiet=args.quiet))
    with open(out / "summary.json", "w") as fh:
        json.dump(to_jsonable({"experiment": name, "seed": args.seed, "version": __version__, "config": resolved,
                               **summary}), fh, indent=2)
    if not args.quiet:
        print(f"[nanoctl] {name}: {summary.get('status', 'ok')} -> {out / 'summary.json'}")
    return 0 if summary.get("status", "ok") == "ok" else 1


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nanoctl``."""
    p = _Parser(prog="nanoctl", description="Neural-network control for micro/nano robotics (Q. Yang's dissertation).")
    p.add_argument("--version", action="version", version=f"nanoctl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("list", help="name every experiment, plant and controller")
    s.set_defaults(func=_cmd_list)

    s = sub.add_parser("reproduce", help="run experiments and write summaries, figures and the report")
    s.add_argument("names", nargs="*", help="experiments to run (all when none is named)")
    s.add_argument("--out", default="results", help="output folder (default: results)")
    s.add_argument("--quick", action="store_true", help="shortened configurations for smoke tests")
    s.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a configuration value by dotted key; NAME.KEY=VALUE for one experiment only")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=_cmd_reproduce)

    s = sub.add_parser("simulate", help="run one configured closed loop from a TOML/YAML file")
    s.add_argument("config", help="configuration file (.toml, .yaml); key 'experiment' picks the set-up")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_simulate)

    for modname in _COMMAND_GROUPS:
        if importlib.util.find_spec(modname) is not None:
            importlib.import_module(modname).register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except NanoctlError as exc:
        sys.stderr.write(f"nanoctl: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("nanoctl: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
