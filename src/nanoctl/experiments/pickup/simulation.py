"""Running the ``pickup`` experiment: the compiled closed loop (plant RHS, controller, RK4, contact forces), one
run of a controller with its metrics, and every controller over the seeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nanoctl._jit import kernel
from nanoctl.control.pickup_step import pickup_step
from nanoctl.experiments.pickup.config import COST_UNITS, PAPER_TABLE1, Config
from nanoctl.experiments.pickup.score import cost, summary_stats
from nanoctl.experiments.pickup.setup import controller, draw_noise, plant_params
from nanoctl.plants.pickup import detachment_force, detect_events, gap, step_plant
from nanoctl.sim.noise import DualToneNoise
from nanoctl.sim.trajectory import Trajectory


# ------------------------------------------------------------------ the compiled loop
@kernel
def closed_loop(kind, c, s0, p, x0, W, Rho, dt, substeps, n):
    """Run ``n`` samples of plant + controller; returns ``(X, V, SIG, NC, n_done)``.

    ``W`` (n * substeps, 2) force noise [N] on (4.1), (4.2), held per sub-step;
    ``Rho`` (n, 4) measurement noise added to ``y``; ``V`` the control ``v``
    [m/s^2]; ``NC`` (n, 2) mean contact forces over each sample [N]. Stops at
    the first non-finite state (``n_done < n``).
    """
    X = np.full((n + 1, 4), np.nan)
    V = np.full(n, np.nan)
    SIG = np.full((n, 4), np.nan)
    NC = np.full((n, 2), np.nan)
    X[0] = x0
    x = x0.copy()
    s = s0.copy()
    D0 = p.D0
    h = dt / substeps
    u = np.zeros(3)
    y = np.empty(4)
    for k in range(n):
        for i in range(4):
            y[i] = x[i] + Rho[k, i]  # the measurement
        s, v, sig = pickup_step(kind, c, s, y, D0)
        u[0] = c.head.m_p * v  # Eq. (5.13), paper 1: F_ext = m_p v
        nk0 = 0.0
        nk1 = 0.0
        for j in range(substeps):
            u[1] = W[k * substeps + j, 0]
            u[2] = W[k * substeps + j, 1]
            x, N = step_plant(x, u, p, h, 1)
            nk0 += N[0] / substeps
            nk1 += N[1] / substeps
        V[k] = v
        NC[k, 0] = nk0
        NC[k, 1] = nk1
        finite = np.isfinite(v)
        for i in range(4):
            SIG[k, i] = sig[i]
            X[k + 1, i] = x[i]
            finite = finite and np.isfinite(x[i])
        if not finite:
            return X, V, SIG, NC, k + 1
    return X, V, SIG, NC, n


def simulate(cfg: Config, name: str, *, seed: int) -> tuple[Trajectory, dict[str, Any]]:
    """One closed-loop run of controller ``name``; returns the trajectory and its metrics."""
    ss = np.random.SeedSequence(seed)
    r_ctrl, r_noise = (np.random.default_rng(s) for s in ss.spawn(2))
    P = plant_params(cfg)
    p = P.as_array()
    x0 = P.initial_state()
    dt = cfg.sim.sample_time
    n = int(round(cfg.sim.duration / dt))
    kind, conf, c, s0 = controller(cfg, name, r_ctrl)
    W = draw_noise(cfg, r_noise, n)
    Rho = np.zeros((n, 4))
    if name == "critic_hgo":
        rho = DualToneNoise(amplitude=cfg.hgo.noise_amplitude).sample(r_noise, n, 1, dt)[:, 0]
        Rho[:, 0] = rho  # y1 = Y_p + rho1, Sec. VI, paper 1
        Rho[:, 2] = rho  # y2 = D_1 + rho2
    X, V, SIG, NC, nd = closed_loop(kind, c, s0, p, x0, W, Rho, dt, cfg.sim.substeps, n)
    t = np.arange(n + 1) * dt
    status = "ok" if nd == n else "diverged"
    m = nd if status == "ok" else max(nd - 1, 1)  # samples kept: the last finite state is X[m]
    X = X[:m + 1]
    t = t[:m + 1]
    Vs = np.append(V[:m], V[m - 1])  # control on the sample grid (held value at the end point)
    D2 = np.array([gap(xk, p) for xk in X])
    D1 = X[:, 2]
    F_ext = c.head.m_p * Vs
    Ncp = np.append(NC[:m, 0], NC[m - 1, 0])
    sig = np.vstack([SIG[:m], SIG[m - 1:m]])
    traj = Trajectory(
        t=t, signals={"Y_p": X[:, 0], "Y_p_dot": X[:, 1], "D_1": D1, "D_1_dot": X[:, 3], "D_2": D2,
                      "v": Vs, "F_ext": F_ext, "N_bp": Ncp, "diag": sig},
        units={"Y_p": "m", "Y_p_dot": "m/s", "D_1": "m", "D_1_dot": "m/s", "D_2": "m", "v": "m/s^2",
               "F_ext": "N", "N_bp": "N", "diag": "mixed"},
        status=status, message="" if status == "ok" else f"non-finite state at step {nd} (t = {nd * dt:.4g} s)",
        seed=seed, config={"controller": name, **cfg.model_dump(mode="json")})
    ev = detect_events(t, D1, D2, Ncp, D0=P.D0, contact_tolerance=cfg.events.contact_tolerance,
                       lift_threshold=cfg.events.lift_threshold, damage_force=cfg.events.damage_force)
    e = D2 - P.D0
    # a diverged run has no cost over [0, t_f] (None), rather than the cost of its finite part
    with np.errstate(over="ignore"):
        costs = {u: (cost(t, e, Vs, F_ext, Q=cfg.cost.Q, R=cfg.cost.R, units=u) if status == "ok" else None)
                 for u in COST_UNITS}
    costs = {u: (v if v is not None and np.isfinite(v) else None) for u, v in costs.items()}
    with np.errstate(over="ignore", invalid="ignore"):
        tv_all = float(np.sum(np.abs(np.diff(F_ext))))
    if ev.contact_time is not None:
        k0 = int(np.searchsorted(t, ev.contact_time))
        tv_contact = float(np.sum(np.abs(np.diff(F_ext[k0:]))))
    else:
        tv_contact = None
    metrics = {
        "cost": costs[cfg.cost.units], "cost_all_units": costs, "capture_time_s": ev.capture_time,
        "captured": ev.captured, "contact_time_s": ev.contact_time, "loss_time_s": ev.loss_time,
        "damage_time_s": ev.damage_time, "peak_force_N": float(np.max(np.abs(F_ext))),
        "peak_contact_force_N": ev.peak_contact_force, "force_tv_N": tv_all, "force_tv_after_contact_N": tv_contact,
        "final_D1_m": float(D1[-1]), "final_gap_error_m": float(e[-1]), "min_gap_error_m": float(np.min(e)),
        # (4.5), paper 1: detachment needs F_ext > 2 pi R_b W (W = 2 gamma)
        "detachment_force_N": detachment_force(P), "detachment_condition_met": bool(np.max(F_ext) > detachment_force(P)),
        "status": status,
    }
    return traj, metrics


def run_controllers(cfg: Config, names, seeds) -> tuple[dict[str, dict], dict[str, Trajectory]]:
    """Run each controller over the seeds; per-controller aggregates and the first seed's trajectory."""
    out, trajs = {}, {}
    from nanoctl.experiments.executor import map_local

    for name in names:
        res = map_local(lambda sd: simulate(cfg, name, seed=sd), seeds)  # seeds on local processes
        runs = [m for _, m in res]
        trajs.setdefault(name, res[0][0])
        agg = {"runs": runs}
        for key in ("cost", "capture_time_s", "peak_force_N", "force_tv_N", "force_tv_after_contact_N",
                    "contact_time_s", "final_D1_m"):
            agg[key] = summary_stats([r[key] for r in runs])
        agg["captured_per_seed"] = [bool(r["captured"]) for r in runs]
        agg["captured_fraction"] = float(np.mean(agg["captured_per_seed"]))
        agg["captured"] = bool(agg["captured_fraction"] > 0.5)  # in a majority of the seeds
        agg["diverged_fraction"] = float(np.mean([r["status"] != "ok" for r in runs]))
        agg["cost_all_units"] = {u: summary_stats([r["cost_all_units"][u] for r in runs]) for u in COST_UNITS}
        agg["paper_cost"] = PAPER_TABLE1.get(name)
        out[name] = agg
    return out, trajs
