"""Sweeps: grid parsing, the table's contents, failures recorded, and identical results on every executor
(in-process, a local process pool, a real dask.distributed LocalCluster of 2 worker processes)."""

import csv
import json
import warnings

import numpy as np
import pytest

from nanoctl.errors import ConfigError
from nanoctl.experiments.executor import DaskExecutor, ProcessExecutor, SerialExecutor
from nanoctl.experiments.sweep import SweepTask, flatten_numeric, is_timing_key, parse_grid, run_task, sweep

# a two-link run of about a second: one trial, 0.2 s, 2 iLQR iterations
FIXED = ("trials=1", "duration_s=0.2", "optimum_max_iter=2")
GRID = {"torque_bound": [60.0, 100.0]}


def test_parse_grid_values_lists_and_errors():
    g = parse_grid(["a.b=1,2.5", "c=x,y", "torque_sweep=[2.0, 5.0],[0.0]"])
    assert g == {"a.b": [1, 2.5], "c": ["x", "y"], "torque_sweep": [[2.0, 5.0], [0.0]]}
    with pytest.raises(ConfigError, match="KEY=V1,V2"):
        parse_grid(["novalue"])
    with pytest.raises(ConfigError, match="non-empty"):
        parse_grid(["a=1,,2"])


def test_flatten_numeric_leaves():
    assert flatten_numeric({"a": {"b": 1.5, "c": [True, None, "s"]}, "d": 2}) == {"a.b": 1.5, "a.c.0": 1, "d": 2}


def _read(path):
    with open(path) as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    rows = sweep("two_link", GRID, out=out, seeds=[0, 1], quick=True, fixed=FIXED, executor=SerialExecutor())
    return out, rows


def test_sweep_table_holds_grid_seed_status_and_results(serial):
    out, rows = serial
    table = _read(out / "sweep.csv")
    assert table[0][:4] == ["torque_bound", "seed", "status", "message"]
    assert [r[:3] for r in table[1:]] == [["60.0", "0", "ok"], ["60.0", "1", "ok"], ["100.0", "0", "ok"],
                                          ["100.0", "1", "ok"]]
    assert "controllers.pd_gravity.cost_beyond_gravity" in table[0]
    assert "wall_time_s" not in table[0] and not any("timing" in c for c in table[0])
    head = _read(out / "sweep_timings.csv")[0]  # the run's wall time, then the summary's measured times
    assert head[:3] == ["torque_bound", "seed", "wall_time_s"] and all(is_timing_key(c) for c in head[3:])
    # the row is the run's own summary.json, leaf for leaf
    s = json.loads((out / "runs" / "p001_s1" / "two_link" / "summary.json").read_text())
    assert rows[3]["controllers.pd_gravity.cost_beyond_gravity"] == s["controllers"]["pd_gravity"]["cost_beyond_gravity"]
    assert s["config"]["torque_bound"] == 100.0 and s["seed"] == 1
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(out / "sweep.nc", engine="h5netcdf") as ds:
        v = ds["controllers.pd_gravity.cost_beyond_gravity"]
        assert v.dims == ("grid_0", "seed") and ds["grid_0"].attrs["long_name"] == "torque_bound"
        np.testing.assert_array_equal(v.values[1], [rows[2][v.name], rows[3][v.name]])
        assert ds.attrs["Conventions"] == "CF-1.10"
    assert (out / "sweep.png").stat().st_size > 0


@pytest.mark.slow
def test_local_pool_and_one_by_one_give_the_same_table(serial, tmp_path):
    out, _ = serial
    sweep("two_link", GRID, out=tmp_path, seeds=[0, 1], quick=True, fixed=FIXED, executor=ProcessExecutor(2),
          figure=False)
    assert (tmp_path / "sweep.csv").read_text() == (out / "sweep.csv").read_text()
    # and each point run on its own, by run_task outside any sweep
    r = run_task(SweepTask(experiment="two_link", point=1, values=(("torque_bound", 100.0),), seed=1, quick=True,
                           fixed=FIXED, out=str(tmp_path / "alone")))
    table = _read(out / "sweep.csv")
    head, last = table[0], table[4]
    for k, v in r["results"].items():
        assert last[head.index(k)] == (repr(v) if isinstance(v, float) else str(v))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_table(serial, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    out, _ = serial
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the cluster's own start-up notices (ports, dashboards)
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, distributed.Client(cluster) as client:
            sweep("two_link", GRID, out=tmp_path / "a", seeds=[0, 1], quick=True, fixed=FIXED,
                  executor=DaskExecutor(client), figure=False)
            sweep("two_link", {"torque_bound": [100.0]}, out=tmp_path / "b", seeds=[1], quick=True, fixed=FIXED,
                  executor=DaskExecutor(cluster.scheduler_address), figure=False)  # by address, as --scheduler
    assert (tmp_path / "a" / "sweep.csv").read_text() == (out / "sweep.csv").read_text()
    assert _read(tmp_path / "b" / "sweep.csv")[1] == _read(out / "sweep.csv")[4]


def test_a_failing_point_is_recorded_and_the_others_go_on(tmp_path):
    rows = sweep("two_link", {"torque_bound": [-1.0, 100.0]}, out=tmp_path, seeds=[0], quick=True, fixed=FIXED,
                 executor=SerialExecutor(), figure=False)
    assert rows[0]["status"] == "failed" and "torque_bound" in rows[0]["message"]
    assert rows[1]["status"] == "ok" and rows[1]["controllers.pd_gravity.cost_beyond_gravity"] > 0


def test_unknown_grid_key_fails_before_running(tmp_path):
    with pytest.raises(ConfigError, match="unknown configuration key 'nope'"):
        sweep("two_link", {"nope": [1, 2]}, out=tmp_path, executor=SerialExecutor())
    assert not (tmp_path / "sweep.csv").exists()


def test_cli_sweep(tmp_path, capsys):
    from nanoctl.cli.main import main

    args = ["sweep", "two_link", "--quick", "--grid", "torque_bound=100.0", "--out", str(tmp_path), "--workers", "1",
            "--quiet"] + [a for f in FIXED for a in ("--set", f)]
    assert main(args) == 0
    assert _read(tmp_path / "sweep.csv")[1][:3] == ["100.0", "0", "ok"]
    assert main(["sweep", "two_link", "--grid", "x", "--out", str(tmp_path)]) == 2
    assert "--grid expects KEY=V1,V2" in capsys.readouterr().err


def test_map_local_runs_closures_on_processes_in_order(monkeypatch):
    import os

    from nanoctl.experiments.executor import map_local

    base = np.arange(5.0)
    f = lambda i: (float(np.random.default_rng(i).normal() + base[i]), os.getpid())  # noqa: E731  a closure
    done = []
    res = map_local(f, range(5), workers=2, on_done=lambda i, r: done.append(i))
    assert [r[0] for r in res] == [f(i)[0] for i in range(5)] and sorted(done) == list(range(5))
    assert all(pid != os.getpid() for _, pid in res)  # ran in other processes
    monkeypatch.setenv("NANOCTL_WORKERS", "1")
    assert {pid for _, pid in map_local(f, range(3), workers=2)} == {os.getpid()}  # serial inside a sweep task
