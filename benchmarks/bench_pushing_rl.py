"""Speed of the paper-4 pushing controllers: one controller step, the closed loop, the Monte Carlo, the experiment.

Run: ``make bench`` (pytest-benchmark), or ``python benchmarks/bench_pushing_rl.py`` for a plain printout.
The figures measured are recorded in docs/pushing_rl.md.

- ``controller step``: the adaptive critic alone (features, action NN (13), critic NN (20), cost (3),
  Bellman error (19), updates (29)/(33)) on the 3-axis pushing measurements of a recorded run, in a
  compiled loop: microseconds per step, learning included. The same for the traditional NN (5.13)/(5.15).
- ``closed loop``: plant (RK4 stage, contact, particle) + controller, per sample.
- the 20-seed Monte Carlo (online + traditional per seed) and the whole experiment.
"""

from __future__ import annotations

import time

import numba
import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from nanoctl.control import adaptive_critic as ac
from nanoctl.control.adaptive_critic import ac_act_and_learn, ac_features
from nanoctl.control.nn_force import NNForceConfig, nn_force_control_k, nn_force_update_k
from nanoctl.control.nn_force import init as nn_init
from nanoctl.experiments import pushing_rl as E


# Not cached on disk: numba keys its cache by file, and this file is imported as `benchmarks.bench_pushing_rl`
# under pytest and as `__main__` when run as a script; a cached entry from one breaks the other.
@numba.njit(cache=False)
def _ac_steps(mp, hp, u_max, Va, Vc, Wa, Wc, Y, V, refs, reps):
    """``reps`` passes of the adaptive-critic step over the measurements ``Y``, ``V`` (n, 3)."""
    na, nc = Wa.shape[0], Wc.shape[0]
    phi_a_prev = np.zeros(na)
    phi_c_prev = np.zeros(nc)
    e_prev = np.zeros(3)
    u_prev = np.zeros(3)
    mem = np.zeros(2)
    u = np.zeros(3)
    acc = 0.0
    for _ in range(reps):
        for k in range(Y.shape[0]):
            s, xc, e_n, e_y = ac_features(mp, Y[k], V[k], refs[k])
            J, r, ec = ac_act_and_learn(hp, u_max, Va, Vc, Wa, Wc, phi_a_prev, phi_c_prev, e_prev, u_prev, mem,
                                        s, xc, e_n, e_y, u)
            acc += u[0]
    return acc


@numba.njit(cache=False)
def _nn_steps(W, V, S, Sd, ref, zeta_d, omega, Q, lam, kv, kf, ins, F, dt, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(S.shape[0]):
            tau, r, phi, fh = nn_force_control_k(W, V, S[k], Sd[k], ref[k, 0:3], ref[k, 3:6], ref[k, 6:9], zeta_d,
                                                 zeta_d, omega, Q, lam, kv, kf, ins)
            W = nn_force_update_k(W, phi, r, F, dt)
            acc += tau[0]
    return acc


def _recorded(n=20000):
    cfg = E.Config()
    res = E.run_case(cfg, "online_rl", seed=0)
    s = res["series"]
    return cfg, s["s"][:n].copy(), s["v"][:n].copy(), s["s_d"][:n].copy(), s["v_d"][:n].copy()


def controller_step_us(reps: int = 5) -> dict[str, float]:
    """Microseconds per controller step (learning included) for both controllers, compiled."""
    cfg, S, Sd, P, Pd = _recorded()
    o = cfg.online
    acfg = E.ac_config(o, cfg.sim.dt)
    st = ac.init(acfg, np.random.default_rng(0))
    refs = E.ac_refs(P, Pd, o.unit, o.time_unit)
    Y, V = S / o.unit, Sd * o.time_unit / o.unit
    args = (acfg.map_params(), acfg.hyper(), acfg.u_bound(), st.Va, st.Vc)
    _ac_steps(*args, st.Wa.copy(), st.Wc.copy(), Y[:10], V[:10], refs[:10], 1)
    t0 = time.perf_counter()
    _ac_steps(*args, st.Wa.copy(), st.Wc.copy(), Y, V, refs, reps)
    t_ac = (time.perf_counter() - t0) / (reps * Y.shape[0])
    ncfg = NNForceConfig(dt=cfg.sim.dt)
    nst = nn_init(ncfg, np.random.default_rng(0))
    om, q, lam, kv, kf, ins = ncfg.arrays()
    ref = np.hstack([P, Pd, np.zeros_like(P)])
    nargs = (nst.V, S, Sd, ref, ncfg.zeta_d, om, q, lam, kv, kf, ins, ncfg.learning_rate, ncfg.dt)
    _nn_steps(nst.W_hat.copy(), nargs[0], S[:10], Sd[:10], ref[:10], *nargs[4:], 1)
    t0 = time.perf_counter()
    _nn_steps(nst.W_hat.copy(), *nargs, reps)
    t_nn = (time.perf_counter() - t0) / (reps * S.shape[0])
    return {"online_rl_step_us": t_ac * 1e6, "traditional_nn_step_us": t_nn * 1e6}


def closed_loop_us() -> dict[str, float]:
    """Microseconds per closed-loop sample (plant + controller) of a full push (1.1e5 samples)."""
    cfg = E.Config()
    out = {}
    for name in ("online_rl", "traditional_nn"):
        E.run_case(cfg, name, seed=0)  # compile / warm
        t0 = time.perf_counter()
        r = E.run_case(cfg, name, seed=1)
        out[f"{name}_closed_loop_us_per_sample"] = (time.perf_counter() - t0) / r["summary"]["n_steps"] * 1e6
    return out


def monte_carlo_s(seeds: int = 20, workers: int = 2) -> float:
    cfg = E.Config(monte_carlo=E.MonteCarloCfg(seeds=seeds, workers=workers))
    E.run_case(cfg, "online_rl", seed=0)
    E.run_case(cfg, "traditional_nn", seed=0)
    t0 = time.perf_counter()
    mc = E.monte_carlo(cfg, seed=0)
    assert mc["cost_ratio"]["n"] == seeds
    return time.perf_counter() - t0


@pytest.mark.benchmark(group="pushing_rl")
def test_controller_step(benchmark):
    with threadpool_limits(1):
        r = benchmark.pedantic(controller_step_us, rounds=1, iterations=1)
    benchmark.extra_info.update(r)
    assert r["online_rl_step_us"] > 0


@pytest.mark.benchmark(group="pushing_rl")
def test_closed_loop(benchmark):
    with threadpool_limits(1):
        r = benchmark.pedantic(closed_loop_us, rounds=1, iterations=1)
    benchmark.extra_info.update(r)


@pytest.mark.benchmark(group="pushing_rl")
def test_monte_carlo_20_seeds(benchmark):
    with threadpool_limits(1):
        t = benchmark.pedantic(monte_carlo_s, rounds=1, iterations=1)
    benchmark.extra_info["monte_carlo_s"] = t


@pytest.mark.benchmark(group="pushing_rl")
def test_whole_experiment(benchmark, tmp_path):
    from nanoctl.experiments.registry import Progress, run_experiment

    with threadpool_limits(1):
        s = benchmark.pedantic(run_experiment, args=("pushing_rl", tmp_path),
                               kwargs={"quick": False, "seed": 0, "progress": Progress(quiet=True)}, rounds=1,
                               iterations=1)
    assert s["status"] == "ok"


if __name__ == "__main__":
    with threadpool_limits(1):
        print(controller_step_us())
        print(closed_loop_us())
        print({"monte_carlo_20_seeds_s": monte_carlo_s()})
