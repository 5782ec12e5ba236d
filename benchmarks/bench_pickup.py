"""Speed of the pick-up closed loop (paper 1): compiled RK4 loop against ``solve_ivp`` (DOP853).

Run ``python benchmarks/bench_pickup.py`` for the table (also written to
``benchmarks/bench_pickup.json``), or ``pytest benchmarks/bench_pickup.py
--benchmark-enable`` for pytest-benchmark timings.

Measured:

1. One run of all four paper controllers (+ ours), 3.2 ms, compiled (after compilation).
2. The PD closed loop (with the force noise) integrated by ``solve_ivp`` DOP853 at
   ``rtol = 1e-10`` (compiled right-hand side) over each held noise sub-step (the same
   zero-order-hold loop), against the compiled loop: wall time and agreement of ``D_1``, ``D_2``.
3. The uncompiled reference (``pure``) of the same loop, on a shortened run.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from nanoctl._jit import pure
from nanoctl.control.pickup_pd import step_k as pd_step
from nanoctl.experiments import pickup as pk
from nanoctl.plants.pickup import dynamics, gap

CONTROLLERS = ("pd", "robust", "critic", "critic_hgo", "adaptive")


def run_all(cfg: pk.Config) -> float:
    """Wall time [s] of one run of every controller."""
    t0 = time.perf_counter()
    for name in CONTROLLERS:
        pk.simulate(cfg, name, seed=0)
    return time.perf_counter() - t0


def pd_solve_ivp(cfg: pk.Config, seed: int = 0, rtol: float = 1e-10):
    """The PD loop of :func:`pk.simulate` with each sample integrated by DOP853; returns (X, V, wall, nfev)."""
    ss = np.random.SeedSequence(seed)
    _, r_noise = (np.random.default_rng(s) for s in ss.spawn(2))
    P = pk.plant_params(cfg)
    p, x0 = P.as_array(), P.initial_state()
    dt, sub = cfg.sim.sample_time, cfg.sim.substeps
    n = int(round(cfg.sim.duration / dt))
    W = pk.draw_noise(cfg, r_noise, n)
    _, conf, c, s0 = pk.controller(cfg, "pd", np.random.default_rng(0))
    f = dynamics  # the compiled right-hand side: solve_ivp pays only its own per-call overhead
    atol = np.array([1e-17, 1e-13, 1e-19, 1e-13])
    X = np.empty((n + 1, 4))
    X[0] = x0
    V = np.empty(n)
    x, s = x0.copy(), s0
    nfev = 0
    h = dt / sub
    t0 = time.perf_counter()
    for k in range(n):
        s, v, _ = pd_step(c, s, x, P.D0)
        V[k] = v
        for j in range(sub):  # noise is held per sub-step, so integrate each sub-step interval
            u = np.array([c.head.m_p * v, W[k * sub + j, 0], W[k * sub + j, 1]])
            sol = solve_ivp(lambda t, y: f(t, y, u, p), (0.0, h), x, method="DOP853", rtol=rtol, atol=atol)
            x = sol.y[:, -1]
            nfev += sol.nfev
        X[k + 1] = x
    return X, V, time.perf_counter() - t0, nfev


def main() -> dict:
    """Measure and print; returns the numbers."""
    cfg = pk.Config()
    pk.simulate(cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"duration": 1e-5})}), "pd", seed=0)
    for name in CONTROLLERS:  # compile every controller branch
        pk.simulate(cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"duration": 1e-5})}), name, seed=0)
    t_all = min(run_all(cfg) for _ in range(3))
    out: dict = {"one_run_all_controllers_s": t_all}
    # PD: compiled vs solve_ivp on a 0.4 ms window (full 3.2 ms takes minutes with solve_ivp)
    short = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"duration": 4e-4})})
    t0 = time.perf_counter()
    tr, m = pk.simulate(short, "pd", seed=0)
    t_c = time.perf_counter() - t0
    X, V, t_ivp, nfev = pd_solve_ivp(short)
    P = pk.plant_params(short)
    p = P.as_array()
    D2r = np.array([gap(x, p) for x in X])
    out.update({
        "pd_0p4ms_compiled_s": t_c, "pd_0p4ms_solve_ivp_s": t_ivp, "solve_ivp_nfev": nfev,
        "solve_ivp_us_per_rhs": 1e6 * t_ivp / nfev, "speedup": t_ivp / t_c,
        "max_abs_diff_D2_m": float(np.max(np.abs(tr["D_2"] - D2r))),
        "max_abs_diff_D1_m": float(np.max(np.abs(tr["D_1"] - X[:, 2]))),
        "max_D1_m": float(np.max(np.abs(X[:, 2]))),
    })
    # the compiled loop at a quarter of the step, against the same oracle
    fine = short.model_copy(update={"sim": short.sim.model_copy(update={"substeps": 40})})
    tr4, _ = pk.simulate(fine, "pd", seed=0)
    out["max_abs_diff_D1_m_h_25ns"] = float(np.max(np.abs(tr4["D_1"] - X[:, 2])))
    # uncompiled reference on 20 samples
    kind, _, c, s0 = pk.controller(cfg, "pd", np.random.default_rng(0))
    W = np.zeros((20 * cfg.sim.substeps, 2))
    t0 = time.perf_counter()
    pure(pk.closed_loop)(kind, c, s0, p, P.initial_state(), W, np.zeros((20, 4)), 1e-6, cfg.sim.substeps, 20)
    t_pure = (time.perf_counter() - t0) / 20 * 3200
    out["pd_3p2ms_pure_python_s_extrapolated"] = t_pure
    out["pd_3p2ms_compiled_s"] = t_all / len(CONTROLLERS)
    for k, v in out.items():
        print(f"{k:40s} {v:.4g}")
    Path(__file__).with_suffix(".json").write_text(json.dumps(out, indent=1))
    return out


def test_bench_all_controllers(benchmark):
    """pytest-benchmark: one run of every controller (compiled)."""
    cfg = pk.Config()
    run_all(cfg)
    benchmark(run_all, cfg)


if __name__ == "__main__":
    main()
