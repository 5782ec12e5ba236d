"""Running the ``pushing_rl`` experiment: one case through its compiled closed loop, and the Monte Carlo trials.

One job: put the set-up together and run it (:mod:`nanoctl.sim.pushing_rl_loop`); scoring is :mod:`.score`.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from nanoctl.control import adaptive_critic as ac
from nanoctl.errors import ConfigError
from nanoctl.experiments._pushing_setup import nn_force_setup
from nanoctl.experiments.pushing_rl.config import CASES, NAME, Config, OnlineCfg
from nanoctl.experiments.pushing_rl.score import score_case
from nanoctl.experiments.pushing_rl.setup import (ac_config, ac_refs, build_plant, drift_compensator, drift_truth,
                                                  reference, streams)
from nanoctl.sim.noise import UniformNoise
from nanoctl.sim.pushing_rl_loop import run_pushing_nn_loop, run_pushing_rl_loop


def run_case(cfg: Config, name: str, *, seed: int = 0, compiled: bool = True,
             online: OnlineCfg | None = None) -> dict[str, Any]:
    """Simulate one case (pre-phase + push); returns the full-rate series and the metrics.

    ``online`` replaces the adaptive-critic settings of an online case (ablation study).
    """
    if name not in CASES:
        raise ConfigError(f"pushing_rl: unknown case {name!r}; known: {', '.join(CASES)}.")
    sc = cfg.sim
    dt = sc.dt
    params, sub = build_plant(cfg)
    rng = streams(seed)
    n_pre = int(round(sc.pre_s / dt))
    n = int(round(sc.push_length / sc.speed / dt))
    t = np.arange(-n_pre, n + 1) * dt  # sample instants, push starts at index n_pre
    s_c = drift_truth(cfg, t)
    comp = drift_compensator(cfg, rng["drift"])  # drawn for every case: same stream use
    compensated = not name.endswith("no_drift_comp")
    shift = comp.offset(t) if compensated else None
    rate = comp.rate(t) if compensated else None
    ref = reference(cfg, params, sub, t, shift, rate)
    dist = UniformNoise(bound=sc.disturbance_bound).sample(rng["disturbance"], n_pre + n, 3, dt)
    pvec = params.as_array()
    c0 = params.contact_distance(params.nominal_beta())
    x0 = np.zeros(6)
    x0[:3] = ref["pos"][0]
    far = np.array([1.0, 1.0])  # the particle out of reach during the pre-phase
    P0 = c0 * params.direction  # touching the tip at A in the reference image (sample frame)
    N = n_pre + n
    X = np.zeros((N + 1, 6)); PP = np.zeros((N + 1, 2)); OUT = np.zeros((N + 1, 8)); U = np.zeros((N, 3))
    En = np.zeros((N, 3)); No = np.zeros((N, 2)); J = np.zeros(N); Rr = np.zeros(N); Ec = np.zeros(N)
    sc_pre = np.zeros((n_pre + 1, 2))
    d0 = params.indentation0
    is_online = name.startswith("online")
    from nanoctl._jit import pure

    extra: dict[str, Any] = {}
    if is_online:
        o = cfg.online_as_printed if name == "online_rl_as_printed" else cfg.online
        if online is not None:
            o = online
        acfg = ac_config(o, dt)
        st = ac.init(acfg, rng["weights"])
        Wa, Wc = st.Wa.copy(), st.Wc.copy()
        mem = [np.zeros(o.n_a), np.zeros(o.n_c), np.zeros(3), np.zeros(3), np.zeros(2)]
        refs = ac_refs(ref["pos"][:N], ref["vel"][:N], o.unit, o.time_unit)
        loop = run_pushing_rl_loop if compiled else pure(run_pushing_rl_loop)
        common = (acfg.map_params(), acfg.hyper(), acfg.u_bound() / o.unit, st.Va, st.Vc, Wa, Wc, *mem)
        k1 = n_pre
        if n_pre:
            k1 = loop(x0, far, d0, pvec, sub.modes, dt, sc.substeps, refs[:n_pre], o.unit, o.time_unit,
                      dist[:n_pre], sc_pre, sc.x_bound, *common, X[:n_pre + 1], PP[:n_pre + 1], OUT[:n_pre + 1],
                      U[:n_pre], J[:n_pre], Rr[:n_pre], Ec[:n_pre], En[:n_pre], No[:n_pre])
        k2 = 0
        if k1 == n_pre:
            k2 = loop(X[n_pre].copy(), P0, d0, pvec, sub.modes, dt, sc.substeps, refs[n_pre:], o.unit, o.time_unit,
                      dist[n_pre:], s_c[n_pre:], sc.x_bound, *common, X[n_pre:], PP[n_pre:], OUT[n_pre:],
                      U[n_pre:], J[n_pre:], Rr[n_pre:], Ec[n_pre:], En[n_pre:], No[n_pre:])
        extra = {"acfg": acfg, "Va": st.Va, "Vc": st.Vc, "Wa": Wa, "Wc": Wc, "unit": o.unit, "time_unit": o.time_unit}
    else:
        tr = cfg.traditional
        # the band rule as the pushing experiment's nn_rough case, at the push start
        ncfg, st = nn_force_setup(params, rng["weights"], dt=dt, lam=cfg.online.Lambda, kv_ratio=tr.kv_ratio,
                                  k_f=tr.k_f, zeta_d=cfg.plant.nominal_deflection, learning_rate=tr.learning_rate,
                                  n_hidden=tr.n_hidden, input_scale=(tr.input_scale,) * 3,
                                  band=tr.band_m if tr.gain_rule == "band" else None, speed=sc.speed,
                                  start=ref["pos"][n_pre])
        om, q, lam, kv, kf, ins = ncfg.arrays()
        W = st.W_hat.copy()
        rr = np.hstack([ref["pos"], ref["vel"], ref["acc"]])[:N]
        loop = functools.partial(run_pushing_nn_loop, compiled=compiled)
        gains = (W, st.V, ncfg.learning_rate, ncfg.zeta_d, om, q, lam, kv, kf, ins)
        k1 = n_pre
        if n_pre:
            kf0 = np.zeros(3)  # no force loop while no particle is in reach (as the pushing experiment)
            k1 = loop(x0, far, d0, pvec, sub.modes, dt, sc.substeps, rr[:n_pre], dist[:n_pre], sc_pre, sc.x_bound,
                      0.0, W, st.V, ncfg.learning_rate, ncfg.zeta_d, om, q, lam, kv, kf0, ins,
                      X[:n_pre + 1], PP[:n_pre + 1], OUT[:n_pre + 1], U[:n_pre], En[:n_pre], No[:n_pre])
        k2 = 0
        if k1 == n_pre:
            touching = np.linalg.norm(P0 + s_c[n_pre] - X[n_pre, :2]) <= c0 + params.gap_tolerance
            zeta0 = ncfg.zeta_d if touching else 0.0
            k2 = loop(X[n_pre].copy(), P0, d0, pvec, sub.modes, dt, sc.substeps, rr[n_pre:], dist[n_pre:],
                      s_c[n_pre:], sc.x_bound, zeta0, *gains, X[n_pre:], PP[n_pre:], OUT[n_pre:], U[n_pre:],
                      En[n_pre:], No[n_pre:])
        extra = {"learning_rate": ncfg.learning_rate, "k_v_s": list(ncfg.k_v)}
    n_done = k1 + k2
    diverged = n_done < N
    res = score_case(cfg, name, params, t, ref, s_c, X, PP, OUT, U, En, n_pre, n_done, diverged)
    res["series"]["J"] = J
    res["series"]["norms"] = No
    res["extra"] = extra
    res["params"] = params
    return res


# ---------------------------------------------------------------- Monte Carlo
def monte_carlo(cfg: Config, *, seed: int, progress=None) -> dict[str, Any]:
    """``online_rl`` vs ``traditional_nn`` (drift compensated) over ``monte_carlo.seeds`` trials."""
    n = cfg.monte_carlo.seeds
    rows = []
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence([seed, 4]).spawn(n)]
    bar = progress.bar(n, f"{NAME}: Monte Carlo") if progress else None

    def one(s: int) -> tuple[dict[str, Any], dict[str, Any]]:
        return run_case(cfg, "online_rl", seed=s)["summary"], run_case(cfg, "traditional_nn", seed=s)["summary"]

    from nanoctl.experiments.executor import map_local

    pairs = map_local(one, seeds, workers=cfg.monte_carlo.workers)  # trials on local processes
    for s, (a, b) in zip(seeds, pairs):
        ok = a["cost"] is not None and b["cost"] is not None
        rows.append({"seed": s, "cost_online": a["cost"], "cost_traditional": b["cost"],
                     "cost_ratio": a["cost"] / b["cost"] if ok else None,
                     "tracking_cost_ratio": a["cost_tracking"] / b["cost_tracking"] if ok else None,
                     "rmse_online_m": a["tracking_rmse_m"], "rmse_traditional_m": b["tracking_rmse_m"],
                     "zvar_online": a["z_force_variation"], "zvar_traditional": b["z_force_variation"],
                     "contact_lost_online": a["contact_lost"], "contact_lost_traditional": b["contact_lost"]})
        if bar:
            bar.update(1)
    if bar:
        bar.close()

    def stats(key):
        v = np.array([r[key] for r in rows if r[key] is not None], float)
        if not v.size:
            return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
        return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
                "min": float(v.min()), "max": float(v.max()), "n": int(v.size)}

    return {"trials": rows, "cost_ratio": stats("cost_ratio"), "tracking_cost_ratio": stats("tracking_cost_ratio"),
            "rmse_online_m": stats("rmse_online_m"), "rmse_traditional_m": stats("rmse_traditional_m"),
            "zvar_online": stats("zvar_online"), "zvar_traditional": stats("zvar_traditional"),
            "contact_lost_online": int(sum(r["contact_lost_online"] for r in rows)),
            "contact_lost_traditional": int(sum(r["contact_lost_traditional"] for r in rows))}
