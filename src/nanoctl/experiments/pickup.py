"""Experiment ``pickup``: paper 1's micro-sphere pick-up with PD, robust, critic NN and HGO controllers.

Reproduces Figures 6-13 (gaps ``D_1``, ``D_2 - D_0`` and the applied force of
each controller) and Table 1 (the cost (6.1) with ``Q = 1e4``, ``R = 1e6`` over
0-3.2 ms) of paper 1, over several seeds, adds our adaptive NN controller
(:mod:`nanoctl.control.pickup_adaptive`), and runs a sensitivity study over
the modelling choices the paper leaves open.

The closed loop (plant RHS, controller, RK4, events) runs as one numba kernel
(:func:`closed_loop`); the force noise is drawn before the run.
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from nanoctl._jit import kernel
from nanoctl.config import StrictModel, apply_overrides, validate
from nanoctl.control import pickup_adaptive, pickup_critic, pickup_pd, pickup_robust
from nanoctl.control.pickup_step import CONTROLLER_IDS, MODULES, pickup_step
from nanoctl.errors import ConfigError
from nanoctl.experiments.registry import claim, describe
from nanoctl.observers.high_gain import HighGainObserver
from nanoctl.physics.adhesion import AdhesionEnvironment
from nanoctl.plants.pickup import (
    PickupParams,
    detachment_force,
    detect_events,
    gap,
    step_plant,
)
from nanoctl.sim.noise import DualToneNoise
from nanoctl.sim.trajectory import Trajectory

NAME = "pickup"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml
PAPER_TABLE1 = {"pd": 539.45, "robust": 231.63, "critic": 168.75}
COST_UNITS = {
    "si": "e [m], v = F_ext/m_p [m/s^2], t [s]",
    "si_force": "e [m], u = F_ext [N], t [s]",
    "mm_ms_newton": "e [mm], u = F_ext [N], t [ms]",
}


# ------------------------------------------------------------------ configuration
class PlantCfg(StrictModel):
    """Plant parameters (Sec. VI, paper 1) and the contact law (our choice)."""

    m_p: float = Field(1e-5, gt=0)  # [kg], Sec. VI, paper 1
    m_b: float = Field(1e-7, gt=0)  # [kg], Sec. VI, paper 1
    R_b: float = Field(50e-6, gt=0)  # [m], Sec. VI, paper 1
    g: float = Field(9.81, ge=0)  # [m/s^2]
    theta: float = Field(0.0, gt=-1.5, lt=1.5)  # [rad], Sec. VI, paper 1
    D0: float = Field(0.4e-9, gt=0)  # [m], Eq. (4.4), paper 1
    initial_gap: float = Field(100e-6, gt=0)  # [m], Sec. VI, paper 1
    contact: Literal["penalty", "hard"] = "penalty"  # our choice (plants.pickup Notes)
    contact_stiffness: float = Field(2e5, gt=0)  # [N/m], our choice
    contact_damping_ratio: float = Field(1.0, ge=0)  # [-], our choice


class EnvCfg(StrictModel):
    """Materials and environment of the adhesion forces (nanoctl.physics.adhesion)."""

    hamaker_bp: float = Field(AdhesionEnvironment().hamaker_bp, ge=0)  # [J], gold-water-gold
    hamaker_bs: float = Field(AdhesionEnvironment().hamaker_bs, ge=0)  # [J], gold-water-silica
    roughness: float = Field(1e-10, ge=0)  # [m], Sec. VI, paper 1
    humidity: float = Field(0.5, gt=0, lt=1)  # [-], Sec. VI, paper 1
    surface_tension: float = Field(0.0728, ge=0)  # [N/m]
    film_thickness: float = Field(0.2e-9, ge=0)  # [m]
    meniscus_radius: float | None = Field(None, gt=0)  # [m], None = Kelvin radius
    relative_permittivity: float = Field(1e6, ge=1)  # [-], conductor limit (gold ball)
    field: float = 1e5  # [V/m]


class SimCfg(StrictModel):
    """Horizon, sampling, integration and force noise."""

    duration: float = Field(3.2e-3, gt=0)  # [s], Sec. VI, paper 1 (t_f = 3.2 ms)
    sample_time: float = Field(1e-6, gt=0)  # [s], controller sample, our choice
    substeps: int = Field(10, ge=1, le=100000)  # RK4 sub-steps per sample (h = 0.1 us)
    noise_variance: float = Field(1e-9, ge=0)  # [N^2], Sec. VI, paper 1, on (4.1) and (4.2)
    noise_sample_time: float = Field(1e-6, gt=0)  # [s], force noise held this long (rounded to sub-steps), our choice
    seeds: int = Field(5, ge=1, le=100000)  # seeds per controller (mean and spread)


class CostCfg(StrictModel):
    """Weights and units of the cost (6.1), paper 1."""

    Q: float = Field(1e4, ge=0)  # Sec. VI, paper 1
    R: float = Field(1e6, ge=0)  # Sec. VI, paper 1
    units: Literal["si", "si_force", "mm_ms_newton"] = "si"


class EventCfg(StrictModel):
    """Thresholds of the contact, capture and damage events."""

    contact_tolerance: float = Field(1e-9, gt=0)  # [m]
    lift_threshold: float = Field(10e-9, gt=0)  # [m]
    damage_force: float = Field(1e-3, gt=0)  # [N], our choice: 1 mN


class PDCfg(StrictModel):
    """PD gains, Sec. VI, paper 1."""

    Lambda: float = Field(1e-3, ge=0)  # [1/s], Sec. VI, paper 1
    kv: float = Field(5.0, ge=0)  # [1/s], Sec. VI, paper 1


class RobustCfg(StrictModel):
    """Robust controller parameters and the unstated choices (control.pickup_robust)."""

    Lambda: float = Field(1e-3, ge=0)
    kv: float = Field(5.0, ge=0)
    v_max: float = Field(1000.0, gt=0)  # [m/s^2], our choice
    beta: float = Field(0.1e-6, gt=0)  # Sec. VI, paper 1
    bound_ratio: float = Field(0.1, ge=0)  # F_M = F_hat/10, Sec. VI, paper 1
    fhat_form: Literal["inverse_square", "printed", "model"] = "inverse_square"
    v1_sign: Literal["proof", "printed"] = "proof"
    saturation_test: Literal["nominal", "previous", "with_v1"] = "nominal"


class CriticCfg(StrictModel):
    """Adaptive critic NN parameters, Sec. VI, paper 1."""

    Lambda: float = Field(1e-3, ge=0)
    kv: float = Field(5.0, ge=0)
    k1: float = 0.8  # Sec. VI, paper 1
    n_action: int = Field(10, ge=1, le=100000)
    n_critic: int = Field(5, ge=1, le=100000)
    action_rate: float = Field(1.0, gt=0)
    critic_rate: float = Field(1.0, gt=0)
    input_scale: float = Field(1.0, gt=0)


class HGOCfg(StrictModel):
    """High-gain observer and measurement noise, Sec. VI, paper 1."""

    eps1: float = Field(0.01, gt=0)  # Sec. VI, paper 1
    eps2: float = Field(0.01, gt=0)  # Sec. VI, paper 1
    noise_amplitude: float = Field(1e-6, ge=0)  # [m], Sec. VI, paper 1
    model: Literal["printed", "consistent"] = "printed"


class AdaptiveCfg(StrictModel):
    """Our adaptive NN (control.pickup_adaptive)."""

    Lambda: float = Field(5000.0, ge=0)
    kv: float = Field(20000.0, ge=0)
    learning_rate: float = Field(2e7, gt=0)
    e_modification: float = Field(1e-3, ge=0)
    input_scale: float = Field(100e-6, gt=0)
    v_max: float = Field(1000.0, gt=0)


class SensitivityCfg(StrictModel):
    """The sensitivity study over the unstated choices."""

    enabled: bool = True
    seeds: int = Field(2, ge=1, le=100000)


class Config(StrictModel):
    """Configuration of the pickup experiment; the defaults are paper 1's set-up."""

    plant: PlantCfg = PlantCfg()
    env: EnvCfg = EnvCfg()
    sim: SimCfg = SimCfg()
    cost: CostCfg = CostCfg()
    events: EventCfg = EventCfg()
    pd: PDCfg = PDCfg()
    robust: RobustCfg = RobustCfg()
    critic: CriticCfg = CriticCfg()
    hgo: HGOCfg = HGOCfg()
    adaptive: AdaptiveCfg = AdaptiveCfg()
    controllers: list[Literal["pd", "robust", "critic", "critic_hgo", "adaptive"]] = [
        "pd", "robust", "critic", "critic_hgo", "adaptive"]
    sensitivity: SensitivityCfg = SensitivityCfg()


QUICK = {"sim.duration": 4e-4, "sim.seeds": 2, "sim.substeps": 5, "sensitivity.seeds": 1,
         "plant.initial_gap": 5e-6}


# ------------------------------------------------------------------ builders
def plant_params(cfg: Config) -> PickupParams:
    """The plant parameters of a configuration."""
    e = cfg.env
    env = AdhesionEnvironment(hamaker_bp=e.hamaker_bp, hamaker_bs=e.hamaker_bs, roughness=e.roughness,
                              humidity=e.humidity, surface_tension=e.surface_tension,
                              film_thickness=e.film_thickness, meniscus_radius=e.meniscus_radius,
                              relative_permittivity=e.relative_permittivity, field=e.field)
    pc = cfg.plant
    return PickupParams(m_p=pc.m_p, m_b=pc.m_b, R_b=pc.R_b, g=pc.g, theta=pc.theta, D0=pc.D0,
                        initial_gap=pc.initial_gap, env=env, contact=pc.contact,
                        contact_stiffness=pc.contact_stiffness, contact_damping_ratio=pc.contact_damping_ratio)


def controller_config(cfg: Config, name: str):
    """The configuration (``PDConfig``, ``RobustConfig``, ``CriticConfig``, ``AdaptiveConfig``) of controller ``name``."""
    pc = cfg.plant
    common = dict(sample_time=cfg.sim.sample_time, R_b=pc.R_b, theta=pc.theta, m_p=pc.m_p)
    if name == "pd":
        conf = pickup_pd.PDConfig(Lambda=cfg.pd.Lambda, kv=cfg.pd.kv, **common)
    elif name == "robust":
        r = cfg.robust
        conf = pickup_robust.RobustConfig(Lambda=r.Lambda, kv=r.kv, m_b=pc.m_b, hamaker_bs=cfg.env.hamaker_bs,
                                          hamaker_bp=cfg.env.hamaker_bp, v_max=r.v_max, beta=r.beta,
                                          bound_ratio=r.bound_ratio, fhat_form=r.fhat_form, v1_sign=r.v1_sign,
                                          saturation_test=r.saturation_test, **common)
    elif name in ("critic", "critic_hgo"):
        c = cfg.critic
        obs = HighGainObserver(eps1=cfg.hgo.eps1, eps2=cfg.hgo.eps2, hamaker_bp=cfg.env.hamaker_bp,
                               hamaker_bs=cfg.env.hamaker_bs, R_b=pc.R_b, m_b=pc.m_b, m_p=pc.m_p, g=pc.g,
                               D0=pc.D0, model=cfg.hgo.model)
        conf = pickup_critic.CriticConfig(Lambda=c.Lambda, kv=c.kv, k1=c.k1, n_action=c.n_action,
                                          n_critic=c.n_critic, action_rate=c.action_rate,
                                          critic_rate=c.critic_rate, input_scale=c.input_scale,
                                          output_feedback=(name == "critic_hgo"), observer=obs, **common)
    elif name == "adaptive":
        a = cfg.adaptive
        conf = pickup_adaptive.AdaptiveConfig(Lambda=a.Lambda, kv=a.kv, learning_rate=a.learning_rate,
                                              e_modification=a.e_modification, input_scale=a.input_scale,
                                              v_max=a.v_max, **common)
    else:
        raise ConfigError(f"unknown pick-up controller {name!r}; one of {sorted(CONTROLLER_IDS)}.")
    return conf


def controller(cfg: Config, name: str, rng: np.random.Generator):
    """``(kind_id, config, c, s0)`` for the named controller (its random input weights drawn from ``rng``)."""
    conf = controller_config(cfg, name)
    st = MODULES[name].init(conf, rng)
    return CONTROLLER_IDS[name], conf, conf.gains(), st.as_array()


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
    for k in range(n):
        y = x + Rho[k]
        s, v, sig = pickup_step(kind, c, s, y, D0)
        u[0] = c.head.m_p * v  # Eq. (5.13), paper 1: F_ext = m_p v
        nk = np.zeros(2)
        for j in range(substeps):
            u[1] = W[k * substeps + j, 0]
            u[2] = W[k * substeps + j, 1]
            x, N = step_plant(x, u, p, h, 1)
            nk += N / substeps
        V[k] = v
        SIG[k] = sig
        NC[k] = nk
        X[k + 1] = x
        if not (np.isfinite(x).all() and np.isfinite(v)):
            return X, V, SIG, NC, k + 1
    return X, V, SIG, NC, n


def draw_noise(cfg: Config, rng: np.random.Generator, n: int) -> np.ndarray:
    """Gaussian force noise (Sec. VI, paper 1) per sub-step, held for ``noise_sample_time`` (>= one sub-step)."""
    m = n * cfg.sim.substeps
    h = cfg.sim.sample_time / cfg.sim.substeps
    hold = max(1, int(round(cfg.sim.noise_sample_time / h)))
    k = -(-m // hold)
    w = rng.normal(0.0, np.sqrt(cfg.sim.noise_variance), size=(k, 2))
    return np.repeat(w, hold, axis=0)[:m]


def cost(t, e, v, F_ext, *, Q: float, R: float, units: str) -> float:
    """Eq. (6.1), paper 1, ``int Q e^2 + R u^2 dt`` (trapezoid) in the named units (``COST_UNITS``)."""
    if units == "si":
        x, u, tt = e, v, t
    elif units == "si_force":
        x, u, tt = e, F_ext, t
    elif units == "mm_ms_newton":
        x, u, tt = e * 1e3, F_ext, t * 1e3
    else:
        raise ConfigError(f"cost units must be one of {sorted(COST_UNITS)}, got {units!r}.")
    f = Q * x * x + R * u * u  # Eq. (6.1), paper 1
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(tt)))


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


class SimulateConfig(Config):
    """``nanoctl simulate`` input: the experiment configuration plus the controller to run."""

    controller: Literal["pd", "robust", "critic", "critic_hgo", "adaptive"] = "robust"


def simulate_one(data: dict, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run one configured closed loop; write ``trajectory.nc`` and ``trajectory.png``."""
    sc = validate(SimulateConfig, data)
    cfg = validate(Config, sc.model_dump(mode="json", exclude={"controller"}))
    traj, met = simulate(cfg, sc.controller, seed=seed)
    out = Path(out)
    traj.to_netcdf(out / "trajectory.nc")
    figs = _figures({sc.controller: traj}, out, cfg.plant.D0)
    return {"status": traj.status, "message": traj.message, "controller": sc.controller, **met,
            "figures": figs}


# ------------------------------------------------------------------ aggregation
def _stats(vals: list) -> dict[str, Any]:
    arr = np.array([v for v in vals if v is not None], dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    with np.errstate(over="ignore", invalid="ignore"):  # diverged runs may carry ~1e300 peaks
        mean = float(arr.mean())
        std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
    return {"mean": mean, "std": std, "min": float(arr.min()), "max": float(arr.max()), "n": int(arr.size)}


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
            agg[key] = _stats([r[key] for r in runs])
        agg["captured_per_seed"] = [bool(r["captured"]) for r in runs]
        agg["captured_fraction"] = float(np.mean(agg["captured_per_seed"]))
        agg["captured"] = bool(agg["captured_fraction"] > 0.5)  # in a majority of the seeds
        agg["diverged_fraction"] = float(np.mean([r["status"] != "ok" for r in runs]))
        agg["cost_all_units"] = {u: _stats([r["cost_all_units"][u] for r in runs]) for u in COST_UNITS}
        agg["paper_cost"] = PAPER_TABLE1.get(name)
        out[name] = agg
    return out, trajs


def _ordering(costs: dict[str, float], nn: str = "critic") -> bool | None:
    """Table 1's ordering J(PD) > J(robust) > J(NN), with ``nn`` as the NN controller."""
    if not all(k in costs and costs[k] is not None for k in ("pd", "robust", nn)):
        return None
    return bool(costs["pd"] > costs["robust"] > costs[nn])


ONE_AT_A_TIME: dict[str, dict[str, Any]] = {
    "as configured": {},
    "no force noise": {"sim.noise_variance": 0.0},
    "silica substrate + silica ball pair (A_bs = 0.83e-20 J)": {"env.hamaker_bs": 0.83e-20},
    "humidity 90 %": {"env.humidity": 0.9},
    "v_max = 100 m/s^2": {"robust.v_max": 100.0, "adaptive.v_max": 100.0},
    "v_max = 1e4 m/s^2": {"robust.v_max": 1e4, "adaptive.v_max": 1e4},
    "critic NN input in units of 100 um": {"critic.input_scale": 1e-4},
    "critic learning rates 1e6": {"critic.action_rate": 1e6, "critic.critic_rate": 1e6},
    "HGO eps = 1e-5 s": {"hgo.eps1": 1e-5, "hgo.eps2": 1e-5},
    "HGO nominal model (4.1)-(4.2)": {"hgo.model": "consistent"},
    "paper gains for our adaptive NN (k_v = 5, Lambda = 1e-3)": {"adaptive.kv": 5.0, "adaptive.Lambda": 1e-3},
    "hard contact": {"plant.contact": "hard"},
}


def sensitivity(cfg: Config, seeds, progress) -> dict[str, Any]:
    """Factorial study over the unstated choices; reports which give Table 1's ordering PD > robust > NN."""
    rows = []
    combos = list(itertools.product(("penalty", "hard"), ("inverse_square", "printed", "model"),
                                    ("proof", "printed"), ("nominal", "with_v1"), (1e-7, 1e-6)))
    cache_pd: dict[tuple, dict] = {}
    with progress.bar(len(combos), "pickup sensitivity") as bar:
        for contact, form, sign, sat, nst in combos:
            c2 = cfg.model_copy(update={
                "plant": cfg.plant.model_copy(update={"contact": contact}),
                "robust": cfg.robust.model_copy(update={"fhat_form": form, "v1_sign": sign, "saturation_test": sat}),
                "sim": cfg.sim.model_copy(update={"noise_sample_time": nst})})
            key = (contact, nst)
            if key not in cache_pd:
                cache_pd[key], _ = run_controllers(c2, ["pd", "critic", "adaptive"], seeds)
            agg, _ = run_controllers(c2, ["robust"], seeds)
            res = {**cache_pd[key], **agg}
            row = {"contact": contact, "fhat_form": form, "v1_sign": sign, "saturation_test": sat,
                   "noise_sample_time": nst, "robust_captured": res["robust"]["captured_fraction"],
                   "robust_contact": res["robust"]["contact_time_s"]["mean"]}
            for u in COST_UNITS:
                cs = {k: res[k]["cost_all_units"][u]["mean"] for k in ("pd", "robust", "critic", "adaptive")}
                row[f"J_{u}"] = cs
                row[f"paper_order_{u}"] = _ordering(cs)
                row[f"order_with_ours_{u}"] = _ordering(cs, "adaptive")
            rows.append(row)
            bar.update(1)
    matching = [r for r in rows if any(r[f"paper_order_{u}"] for u in COST_UNITS)]
    oat = []
    with progress.bar(len(ONE_AT_A_TIME), "pickup one-at-a-time") as bar:
        for label, sets in ONE_AT_A_TIME.items():
            data = apply_overrides(cfg.model_dump(mode="json"), [f"{k}={json.dumps(v)}" for k, v in sets.items()])
            c2 = validate(Config, data)
            res, _ = run_controllers(c2, ["pd", "robust", "critic", "critic_hgo", "adaptive"], seeds)
            row = {"change": label, "overrides": sets,
                   "captured": {k: res[k]["captured_fraction"] for k in res},
                   "contact_time_s": {k: res[k]["contact_time_s"]["mean"] for k in res}}
            for u in COST_UNITS:
                cs = {k: res[k]["cost_all_units"][u]["mean"] for k in res}
                row[f"J_{u}"] = cs
                row[f"paper_order_{u}"] = _ordering(cs)
                row[f"order_with_ours_{u}"] = _ordering(cs, "adaptive")
            oat.append(row)
            bar.update(1)
    ours = {u: sum(bool(r[f"order_with_ours_{u}"]) for r in rows) for u in COST_UNITS}
    return {"one_at_a_time": oat, "rows": rows, "n_combinations": len(rows), "n_paper_ordering": len(matching),
            "n_ordering_with_ours_as_nn": ours,
            "paper_ordering_combinations": [{k: r[k] for k in ("contact", "fhat_form", "v1_sign", "saturation_test",
                                                                "noise_sample_time")}
                                            | {"units": [u for u in COST_UNITS if r[f"paper_order_{u}"]]}
                                            for r in matching]}


#: Claims' thresholds (ours): oscillation index below which the force "does not oscillate much", and the
#: factor on J within which the high-gain-observer design "works as" the state-feedback one.
OSCILLATION_INDEX = 2.0
HGO_COST_FACTOR = 1.5


def _oscillation_and_noise_claims(cfg: Config, per: dict, sens: dict | None, out: list[dict]) -> None:
    """Paper 1's checkable claims on oscillation (Figs. 9, 11), the HGO (Figs. 12-13) and noise, from this run."""
    # Oscillation of the applied force (Figs. 9, 11): total variation over twice the peak, after contact.
    def osc(k):
        tv, pk = per[k]["force_tv_after_contact_N"]["mean"], per[k]["peak_force_N"]["mean"]
        return None if tv is None or not pk else tv / (2.0 * pk)

    idx = {k: osc(k) for k in ("pd", "robust", "critic", "critic_hgo") if k in per}
    for k, fig, what in (("robust", "Fig. 9", "The robust controller applies the force without large oscillation"),
                         ("critic", "Fig. 11", "The NN controller avoids oscillation of the applied force")):
        if k in idx:
            v = idx[k]
            out.append(claim(f"{what} ({fig})", "no large oscillation", {"oscillation_index": v, **{
                f"{q}_index": idx[q] for q in idx if q != k}}, None if v is None else bool(v < OSCILLATION_INDEX),
                "oscillation index = total variation of F_ext after contact / (2 x peak |F_ext|): 0.5 for a "
                f"monotone rise, +1 per full swing of the peak amplitude; 'no large oscillation' = below "
                f"{OSCILLATION_INDEX:g} (our threshold)" + (f"; here {v:.3g}" if v is not None else
                                                           "; no contact, no figure")))
    if "critic_hgo" in per and "critic" in per:
        h, c = per["critic_hgo"], per["critic"]
        jh, jc = h["cost"]["mean"], c["cost"]["mean"]
        ok = bool(h["captured_fraction"] >= c["captured_fraction"] and jh is not None and jc is not None
                  and jh <= HGO_COST_FACTOR * jc)
        out.append(claim("With the high-gain observer (output feedback) the NN controller still picks up the ball "
                         "(Figs. 12-13)", "works as with the full state",
                         {"captured_fraction_hgo": h["captured_fraction"], "captured_fraction_state": c["captured_fraction"],
                          "J_hgo": jh, "J_state": jc}, ok,
                         f"'works' = captured in at least as many seeds and J within {HGO_COST_FACTOR:g}x of the "
                         "state-feedback NN (our threshold); here "
                         + (f"J ratio {jh / jc:.3g}" if jh is not None and jc else "no finite J")))
    if sens is not None and "robust" in per and "critic" in per:
        rows = {r["change"]: r for r in sens["one_at_a_time"]}
        a, b = rows.get("as configured"), rows.get("no force noise")
        if a and b:
            u = cfg.cost.units
            inc = {k: (a[f"J_{u}"][k] / b[f"J_{u}"][k] - 1.0) if a[f"J_{u}"].get(k) and b[f"J_{u}"].get(k) else None
                   for k in ("robust", "critic")}
            ok = None if None in inc.values() else bool(inc["critic"] < inc["robust"])
            out.append(claim("The NN controller tolerates the force noise better than the robust one", "better",
                             {"J_increase_with_noise": inc}, ok,
                             "relative increase of J from no force noise to the configured noise, same seeds"
                             + ("" if ok is None else f": NN {100 * inc['critic']:+.3g} %, robust "
                                                      f"{100 * inc['robust']:+.3g} %")))


# ------------------------------------------------------------------ figures
def _figures(trajs: dict[str, Trajectory], out: Path, D0: float) -> list[dict[str, str]]:
    from nanoctl.experiments.plotting import new_figure, save_figure

    figs = []
    nums = {"pd": (6, 7), "robust": (8, 9), "critic": (10, 11), "critic_hgo": (12, 13), "adaptive": (None, None)}
    for name, tr in trajs.items():
        a, b = nums[name]
        tag = f"fig{a:02d}_{b:02d}" if a else "ours"
        fig, ax = new_figure(2, 1, height=2.4)
        t_ms = tr.t * 1e3
        ax[0, 0].plot(t_ms, tr["D_1"] * 1e9, label="D_1")
        ax[0, 0].plot(t_ms, (tr["D_2"] - D0) * 1e9, label="D_2 - D_0")
        ax[0, 0].set_yscale("symlog", linthresh=1.0)
        ax[0, 0].set_ylabel("gap [nm]")
        ax[0, 0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
        ax[0, 0].set_title(f"{name}: displacements" + (f" (Fig. {a}, paper 1)" if a else ""))
        ax[1, 0].plot(t_ms, tr["F_ext"] * 1e3, color="C3")
        ax[1, 0].set_ylabel("F_ext [mN]")
        ax[1, 0].set_xlabel("t [ms]")
        ax[1, 0].set_title(f"{name}: applied force" + (f" (Fig. {b}, paper 1)" if b else ""))
        f = f"{tag}_{name}.png"
        save_figure(fig, out / f)
        figs.append({"file": f, "caption": f"{name}: D_1, D_2 - D_0 (symlog, nm) and F_ext (mN), seed 0"
                     + (f"; analogue of Figs. {a}-{b}, paper 1" if a else "; our adaptive NN")})
    from nanoctl.experiments.plotting import legend_outside, line_style

    fig, ax = new_figure(2, 1, height=2.4)
    for i, (name, tr) in enumerate(trajs.items()):  # wider lines first: pd stays visible under critic's
        ax[0, 0].plot(tr.t * 1e3, (tr["D_2"] - D0) * 1e9, label=name, **line_style(i, len(trajs)))
        ax[1, 0].plot(tr.t * 1e3, tr["F_ext"] * 1e3, label=name, **line_style(i, len(trajs)))
    ax[0, 0].set_yscale("symlog", linthresh=1.0)
    ax[0, 0].set_ylabel("D_2 - D_0 [nm]")
    legend_outside(ax[0, 0])
    ax[1, 0].set_yscale("symlog", linthresh=1e-3)
    ax[1, 0].set_ylabel("F_ext [mN]")
    ax[1, 0].set_xlabel("t [ms]")
    ax[0, 0].set_title("all controllers, seed 0")
    save_figure(fig, out / "compare_controllers.png")
    figs.append({"file": "compare_controllers.png", "caption": "D_2 - D_0 and F_ext of every controller (symlog), "
                 "seed 0; where two controllers coincide (pd and critic) the wider line shows beneath"})
    return figs


# ------------------------------------------------------------------ the experiment
def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run all controllers over the seeds, the sensitivity study, and write figures and data."""
    out = Path(out)
    seeds = [seed + i for i in range(cfg.sim.seeds)]
    t0 = time.perf_counter()
    simulate(cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"duration": 10 * cfg.sim.sample_time})}),
             "pd", seed=seed)  # compile outside the timing
    t_compile = time.perf_counter() - t0
    progress.log(f"[pickup] compiled in {t_compile:.1f} s")
    t1 = time.perf_counter()
    per, trajs = run_controllers(cfg, cfg.controllers, seeds[:1])
    t_one = time.perf_counter() - t1
    per, trajs = run_controllers(cfg, cfg.controllers, seeds)
    for name, tr in trajs.items():
        tr.to_netcdf(out / f"trajectory_{name}.nc")
    figures = _figures(trajs, out, cfg.plant.D0)
    sens = sensitivity(cfg, seeds[:cfg.sensitivity.seeds], progress) if cfg.sensitivity.enabled else None
    if sens is not None:
        (out / "sensitivity.json").write_text(json.dumps(sens, indent=1, default=float))

    u = cfg.cost.units
    rows = []
    for k in per:
        c = per[k]["cost"]
        rows.append([k, PAPER_TABLE1.get(k), c["mean"], c["std"], per[k]["cost_all_units"]["mm_ms_newton"]["mean"],
                     per[k]["captured_fraction"], per[k]["capture_time_s"]["mean"], per[k]["peak_force_N"]["mean"],
                     per[k]["force_tv_N"]["mean"]])
    tables = [{"title": f"Table 1, paper 1: cost J of Eq. (6.1) (Q = {cfg.cost.Q:g}, R = {cfg.cost.R:g}, "
                        f"0-{cfg.sim.duration * 1e3:g} ms), {len(seeds)} seeds; J in {COST_UNITS[u]}",
               "columns": ["controller", "paper J", "J mean", "J std", "J (mm, ms, N)", "captured frac.",
                           "capture t [s]", "peak |F_ext| [N]", "TV(F_ext) [N]"],
               "rows": rows}]
    if sens is not None:
        tables.append({"title": "Sensitivity: combinations of unstated choices giving PD > robust > critic",
                       "columns": ["combinations", "with paper ordering (any cost units)"],
                       "rows": [[sens["n_combinations"], sens["n_paper_ordering"]]]})

    claims = _claims(cfg, per, sens)
    crit = pickup_critic.CriticConfig(kv=cfg.critic.kv, k1=cfg.critic.k1) if "critic" in per else None
    gains = pickup_critic.gain_conditions(crit, warn=False) if crit is not None else None
    notes = [
        f"J is computed in {COST_UNITS[u]} (cost_units); the other unit readings are in cost_all_units.",
        "Choices the paper leaves open (contact law, F_hat form, sign of v1, saturation test, noise sample time, "
        "J units, E as a field, v_max, materials) are configurable; see docs/pickup.md.",
        f"Compute: one run of all controllers {t_one:.2f} s after {t_compile:.1f} s compilation.",
    ]
    return {"controllers": per, "cost_units": COST_UNITS[u], "cost_units_key": u, "paper_table1": PAPER_TABLE1,
            "seeds": seeds, "sensitivity": sens, "critic_gain_conditions": gains, "timing": {"compile_s": t_compile, "one_run_all_controllers_s": t_one},
            "claims": claims, "tables": tables, "figures": figures, "notes": notes}


def _claims(cfg: Config, per: dict, sens: dict | None) -> list[dict]:
    out = []
    have = all(k in per for k in ("pd", "robust", "critic"))
    if have:
        J = {k: per[k]["cost"]["mean"] for k in ("pd", "robust", "critic")}
        order = _ordering(J)
        n_match = None if sens is None else sens["n_paper_ordering"]
        out.append(claim("Table 1: J(PD) > J(robust) > J(NN)", "539.45 > 231.63 > 168.75",
                         {k: round(v, 6) for k, v in J.items()}, order,
                         f"as run (defaults, J in {cfg.cost.units}); the sensitivity study found the ordering in "
                         f"{n_match} of {None if sens is None else sens['n_combinations']} combinations of the "
                         "unstated choices (any of three unit readings)."))
        ratios = {k: J[k] / J["pd"] if J["pd"] else None for k in ("robust", "critic")}
        out.append(claim("Table 1 ratios to PD: robust 0.43, NN 0.31", {"robust": 0.429, "critic": 0.313},
                         ratios, bool(ratios["robust"] and ratios["critic"]
                                      and abs(ratios["robust"] - 0.429) < 0.1 and abs(ratios["critic"] - 0.313) < 0.1),
                         "ratio of mean costs over the seeds; within 0.1 counts as holding"))
    for k in ("robust", "critic"):
        if k in per:
            ct = per[k]["capture_time_s"]["mean"]
            frac = per[k]["captured_fraction"]
            holds = bool(frac > 0.5 and ct is not None and 0.3e-3 <= ct <= 3e-3)
            out.append(claim(f"capture around 1e-3 s with the {k} controller", 1e-3,
                             {"capture_time_s": ct, "captured_fraction": frac,
                              "contact_time_s": per[k]["contact_time_s"]["mean"]}, holds,
                             "capture = D_2 within tolerance of D_0 with the ball lifted >= lift_threshold, "
                             "held to the end of the run"))
    if "pd" in per:
        ctp = per["pd"]["capture_time_s"]["mean"]
        others = [per[k]["capture_time_s"]["mean"] for k in ("robust", "critic") if k in per]
        holds = None
        if others and all(o is not None for o in others):
            holds = bool(ctp is None or ctp > max(others))
        out.append(claim("PD captures later than robust and NN (or not at all)", "later",
                         {"pd_capture_time_s": ctp, "pd_contact_time_s": per["pd"]["contact_time_s"]["mean"]}, holds,
                         "None = robust/NN captured in no seed, so 'later' cannot be compared; PD with k_v = 5, "
                         "Lambda = 1e-3 has poles -5 and -1e-3 1/s, effectively open loop over 3.2 ms"))
        tvs = {k: per[k]["force_tv_N"]["mean"] for k in per}
        base = [k for k in ("robust", "critic") if k in tvs]
        out.append(claim("PD applied force the most oscillatory", "Fig. 7 vs 9, 11",
                         tvs, bool(base and all(tvs["pd"] > tvs[k] for k in base)),
                         "total variation of F_ext over the run [N], mean over seeds"))
    _oscillation_and_noise_claims(cfg, per, sens, out)
    if "adaptive" in per and "robust" in per:
        Ja = {u: {k: per[k]["cost_all_units"][u]["mean"] for k in ("pd", "robust", "adaptive") if k in per}
              for u in COST_UNITS}
        if "pd" in per:
            out.append(claim("Table 1's ordering with our adaptive NN in place of the paper's NN", "PD > robust > NN",
                             {u: {"holds": _ordering(Ja[u], "adaptive"), **Ja[u]} for u in COST_UNITS},
                             None, "not the paper's controller (not testable against the paper); per cost-unit "
                             "reading; sensitivity: n_ordering_with_ours_as_nn"))
        out.append(claim("ours: adaptive NN that learns F(X) against the robust controller", None,
                         {"adaptive_J": per["adaptive"]["cost"]["mean"], "robust_J": per["robust"]["cost"]["mean"],
                          "adaptive_contact_s": per["adaptive"]["contact_time_s"]["mean"],
                          "adaptive_captured_fraction": per["adaptive"]["captured_fraction"]}, None,
                         "not a claim of the paper; our controller uses its own gains (docs/pickup.md)"))
    return out
