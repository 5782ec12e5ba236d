"""The ``nanoctl sweep`` command: an experiment over a grid of settings and seeds, locally or on a Dask cluster.

``nanoctl sweep EXPERIMENT --grid KEY=V1,V2 [--grid ...] [--seeds N] [--seed BASE] [--quick] [--set KEY=VALUE]
--out DIR [--workers N | --scheduler tcp://HOST:PORT]``; see :mod:`nanoctl.experiments.sweep` for the
files it writes and ``docs/sweep.md`` for a cluster.
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "register", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``sweep`` to the ``nanoctl`` subcommands."""
    s = subparsers.add_parser("sweep", help="run an experiment over a grid of settings x seeds (processes or Dask)")
    s.add_argument("experiment", help="experiment name (see `nanoctl list`)")
    s.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                   help="a dotted configuration key and its values; repeat for a multi-dimensional grid")
    s.add_argument("--seeds", type=int, default=1, help="seeds per grid point: BASE, BASE+1, ... (default 1)")
    s.add_argument("--seed", type=int, default=0, help="first seed BASE (default 0)")
    s.add_argument("--quick", action="store_true", help="start from the experiment's shortened configuration")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override for every point")
    s.add_argument("--out", required=True, help="output folder")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, help="local processes (default: all cores; 1 = in-process)")
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="address of a running dask.distributed scheduler (needs nanoctl[dask])")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=run)
    return s


register = add_parser  # the hook cli.main calls for its optional command groups


def run(args: argparse.Namespace) -> int:
    """Run the sweep; exit status 0 when every point finished, 1 when some failed (they are in sweep.csv)."""
    from tqdm import tqdm

    from nanoctl.errors import ConfigError
    from nanoctl.experiments.executor import make_executor
    from nanoctl.experiments.sweep import parse_grid, sweep

    if args.seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {args.seeds}.")
    grid = parse_grid(args.grid)
    ex = make_executor(workers=args.workers, scheduler=args.scheduler)
    n = args.seeds
    for v in grid.values():
        n *= len(v)
    with tqdm(total=n, desc=f"sweep {args.experiment}", unit="run", disable=args.quiet, dynamic_ncols=True) as bar:
        rows = sweep(args.experiment, grid, out=args.out, seeds=range(args.seed, args.seed + args.seeds),
                     quick=args.quick, fixed=args.set, executor=ex, progress=bar.update)
    failed = [r for r in rows if r["status"] != "ok"]
    if not args.quiet:
        print(f"[nanoctl] sweep {args.experiment}: {len(rows) - len(failed)}/{len(rows)} runs ok -> {args.out}/sweep.csv")
    return 1 if failed else 0
