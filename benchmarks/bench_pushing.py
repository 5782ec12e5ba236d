"""Speed and step-size check of the pushing closed loop (paper 3).

``pytest benchmarks/bench_pushing.py --benchmark-enable``: one full case (1.2 s of push + hold and 0.3 s
of pre-positioning at dt = 10 us, 150 000 samples) compiled, and the same loop uncompiled on 2 000 samples.

``python benchmarks/bench_pushing.py``: writes ``benchmarks/bench_pushing.json`` and
``benchmarks/bench_pushing_step.png`` (metrics of ``nn_rough`` and ``pd_rough`` against the sample time,
dt = 40, 20, 10, 5 us: halving dt does not change them) and the timings.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from pathlib import Path

import pytest

from nanoctl.experiments import pushing


def _cfg(**over):
    from nanoctl.config import apply_overrides, validate

    return validate(pushing.Config, apply_overrides(pushing.Config().model_dump(mode="json"),
                                                    [f"{k}={v}" for k, v in over.items()]))


@pytest.mark.benchmark(group="pushing-closed-loop")
def test_case_compiled(benchmark):
    cfg = _cfg()
    pushing.run_case(cfg, "nn_rough")  # compile outside the timing
    res = benchmark.pedantic(pushing.run_case, args=(cfg, "nn_rough"), rounds=3, iterations=1)
    assert res["summary"]["n_steps"] == 120000


@pytest.mark.benchmark(group="pushing-closed-loop")
def test_loop_pure_python_reference(benchmark):
    cfg = _cfg(**{"sim.push_length": 20e-9, "sim.hold_s": 0.0, "control.pre_s": 0.0})
    orig = pushing.cases.closed_loop
    pushing.cases.closed_loop = functools.partial(orig, compiled=False)  # where run_case looks it up
    try:
        res = benchmark.pedantic(pushing.run_case, args=(cfg, "nn_rough"), rounds=1, iterations=1)
    finally:
        pushing.cases.closed_loop = orig
    assert res["summary"]["n_steps"] == 2000


def main(out_dir: Path) -> dict:
    cfg = _cfg()
    pushing.run_case(cfg, "nn_rough")
    t0 = time.perf_counter()
    pushing.run_case(cfg, "nn_rough")
    t_case = time.perf_counter() - t0
    small = _cfg(**{"sim.push_length": 20e-9, "sim.hold_s": 0.0, "control.pre_s": 0.0})
    t0 = time.perf_counter()
    pushing.run_case(small, "nn_rough")
    t_small_c = time.perf_counter() - t0
    orig = pushing.cases.closed_loop
    pushing.cases.closed_loop = functools.partial(orig, compiled=False)  # where run_case looks it up
    t0 = time.perf_counter()
    pushing.run_case(small, "nn_rough")
    t_small_p = time.perf_counter() - t0
    pushing.cases.closed_loop = orig
    dts = [40e-6, 20e-6, 10e-6, 5e-6]
    study = {}
    for name in ("nn_rough", "pd_rough"):
        study[name] = []
        for dt in dts:
            s = pushing.run_case(cfg, name, dt=dt)["summary"]
            study[name].append({"dt_s": dt, "tracking_rmse_m": s["tracking_rmse_m"],
                                "force_error_rmse_N": s["force_error_rmse"],
                                "final_position_error_m": s["final_position_error_m"],
                                "convergence_time_s": s["convergence_time_s"]})
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(1, 2, width=8.0, height=2.8)
    for name, rows in study.items():
        ax[0, 0].semilogx([r["dt_s"] for r in rows], [r["tracking_rmse_m"] * 1e9 for r in rows], "o-", label=name)
        ax[0, 1].semilogx([r["dt_s"] for r in rows], [r["force_error_rmse_N"] * 1e9 for r in rows], "o-", label=name)
    ax[0, 0].set_xlabel("dt [s]")
    ax[0, 0].set_ylabel("x-y rmse [nm]")
    ax[0, 1].set_xlabel("dt [s]")
    ax[0, 1].set_ylabel("force error rmse [nN]")
    ax[0, 0].legend(fontsize=7)
    save_figure(fig, out_dir / "bench_pushing_step.png")
    result = {"case_nn_rough_full_s": t_case, "case_samples": 150000,
              "us_per_sample_compiled": t_case / 150000 * 1e6,
              "small_compiled_s": t_small_c, "small_pure_s": t_small_p, "small_samples": 2000,
              "speedup_pure_over_compiled_small": t_small_p / max(t_small_c, 1e-9), "step_study": study}
    (out_dir / "bench_pushing.json").write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    r = main(Path(__file__).resolve().parent)
    json.dump({k: v for k, v in r.items() if k != "step_study"}, sys.stdout, indent=2)
