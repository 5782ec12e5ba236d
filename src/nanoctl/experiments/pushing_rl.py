"""Experiment ``pushing_rl``: the online adaptive-critic controller on the AFM pushing system, paper 4.

Sec. VI, paper 4: the pushing system (4) in the filtered-tracking-error form (5)-(7), sampled at
``T = 1e-5 s``; a particle of radius 15 nm pushed at 1000 nm/s, 30 deg from the y axis, over
``z_sub = sin(0.1 x + 0.1 y)`` nm; the online controller of Sec. IV with the Table 1 parameters, the
"traditional NN controller" (the paper-3 controller discretized) and a 5-nm drift with and without
compensation (Figs. 5-7).

Cases (every one on the same plant, the same disturbance sequence and the same drift):

- ``online_rl``: the online adaptive critic, working variant (each departure is a ``Deviation:`` in
  :mod:`nanoctl.control.adaptive_critic` or below), drift compensated (Fig. 5);
- ``online_rl_as_printed``: Table 1 and (13), (19), (20), (29), (33), paper 4, exactly as printed,
  drift compensated;
- ``traditional_nn``: the NN force controller (5.13)/(5.15) of paper 3, discretized at T, configured as
  the ``pushing`` experiment's ``nn_rough`` case (its "band" gain rule), drift compensated (Fig. 6);
- ``online_rl_no_drift_comp``: ``online_rl`` without drift compensation (Fig. 7);
- ``traditional_nn_no_drift_comp``: the same for the traditional controller (for symmetry).

The closed loops are compiled kernels (:mod:`nanoctl.sim.pushing_rl_loop`) that call the paper-5
controller kernels and the paper-3 plant and controller kernels.

Choices where the paper is silent (all in ``Config``):

- "30 deg from the y axis" is the direction 60 deg from the x axis (``gamma = 60 deg`` of the plant,
  whose ``gamma`` is measured from x). Deviation: Eq. (4), paper 4 puts ``cos(theta) f_ps`` on x with
  theta from y, which would put the larger friction share on the axis with the smaller motion; the
  plant resolves the friction along the pushing direction.
- ``F = 0.1`` of Table 1 is read as the state weight of the immediate cost (3) (``Q`` there is taken
  by the stage quality factor); ``R = 0.1`` its control weight.
- Push: 1000 nm (1 s) from A, after a ``pre_s = 0.1 s`` hold at A with no particle in reach (every
  controller starts from zero weights and learns to hold the stage there first).
- ``z_d = -z_sub`` at the planned particle position (Sec. V, paper 3: the tip follows the surface so
  that the pushing angle (4.8), ``h_set - z_s - z_sub``, stays constant); we plot ``z_s - z_d`` (the
  paper's ``z_s - z_sub`` in its sign convention) and there is no other z target (Fig. 5 note).
- Drift: ``s_c(t) = v_c (t + t_age)`` with ``|v_c| = 0.1 nm/s`` (the upper end of Sec. III, paper 4)
  along 45 deg and ``t_age`` such that ``|s_c(0)| = 5 nm`` (Fig. 7: "the drift is only 5 nm"). A and B
  are planned on the reference image taken ``t_age`` before the push; the compensator
  (:class:`~nanoctl.drift.compensator.DriftCompensator`) is built from the drift measured at that image
  (0) and at ``t = 0`` (truth plus Gaussian noise of 0.3 nm); compensation shifts ``s_d`` by its
  ``x_c, y_c`` and their rates (Sec. III, paper 4).
- The cost compared (``cost``): the same for every controller,
  ``cost = T sum_k [F |e_n(k)|^2 + R |u(k)|^2]`` over the push (k from the push start to the end),
  with ``e_n = e_s + e_s' / Lambda`` the filtered tracking error (the state of the affine form (7)
  divided by ``Lambda``) and ``u`` the stage drive ``tau``, both in nm: unit nm^2 s. ``cost_tracking``
  and ``cost_control`` are its two parts. The paper gives no unit or definition of its 377.75 and
  468.02; only ratios are compared.
- ``z_force_variation``: the coefficient of variation ``std / mean`` of the tip-particle normal force
  F_tp over the push after ``settle_s`` while in contact (the paper's "more stable force").
- ``tracking_rmse_m``: rms of the x-y stage error after ``settle_s`` into the push.
"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from nanoctl.config import StrictModel
from nanoctl.control import adaptive_critic as ac
from nanoctl.control.gain_check import check_theorem1, input_gain_range
from nanoctl.errors import ConfigError
from nanoctl.experiments._pushing_setup import nn_force_setup, pushing_plant
from nanoctl.experiments.registry import claim, describe
from nanoctl.nn.approximator import hidden
from nanoctl.numerics.integrators import rk4_zoh_of
from nanoctl.plants.pushing import PushingParams, detect_events, pushing_dynamics
from nanoctl.plants.substrate import Substrate
from nanoctl.sim.noise import UniformNoise
from nanoctl.sim.pushing_rl_loop import run_pushing_nn_loop, run_pushing_rl_loop
from nanoctl.sim.trajectory import Trajectory

NAME = "pushing_rl"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

CASES = ("online_rl", "online_rl_as_printed", "traditional_nn", "online_rl_no_drift_comp",
         "traditional_nn_no_drift_comp")
PAPER_COST = {"online_rl": 377.75, "traditional_nn": 468.02}  # Sec. VI, paper 4


class SimCfg(StrictModel):
    dt: float = Field(1e-5, gt=0)  # [s], sample time T, Sec. VI, paper 4
    substeps: int = Field(1, ge=1, le=100000)  # RK4 steps per sample (as the pushing experiment)
    speed: float = Field(1000e-9, gt=0)  # [m/s], Sec. VI, paper 4
    push_length: float = Field(1000e-9, gt=0)  # [m], our choice (1 s at 1000 nm/s)
    direction_from_y_deg: float = 30.0  # [deg], Sec. VI, paper 4 (60 deg from x)
    pre_s: float = Field(0.1, ge=0)  # [s], hold at A before the push, no particle in reach: our choice
    settle_s: float = Field(0.2, ge=0)  # [s] into the push, metrics after this: our choice
    disturbance_bound: float = Field(1e-10, ge=0)  # [m], d_m, Table 1, paper 4 (uniform, on tau)
    x_bound: float = Field(1e-3, gt=0)  # [m, m/s], divergence bound of the loop
    record_every: int = Field(10, ge=1, le=100000)  # decimation of saved trajectories and figures


class PlantCfg(StrictModel):
    radius_particle: float = Field(15e-9, gt=0)  # [m], Sec. VI, paper 4
    k_stage: float = Field(1.0, gt=0)  # [N/m], Eq. (4.7) as printed (Deviation in piezo_stage)
    k_z: float = Field(1.0, gt=0)  # [N/m], as the pushing experiment
    mu_ps: float = Field(0.3, ge=0)  # [-], as the pushing experiment
    mu_tp: float = Field(0.3, ge=0)  # [-], as the pushing experiment
    alpha_deg: float = Field(10.0, ge=0, lt=90)  # [deg], as the pushing experiment
    nominal_deflection: float = Field(12.77e-9, gt=0)  # [m], zeta_d, Sec. VII, paper 3
    gap_tolerance: float = Field(1e-9, gt=0)  # [m], as the pushing experiment


class SurfaceCfg(StrictModel):
    amplitude: float = Field(1e-9, ge=0)  # [m], z_sub = sin(0.1 x + 0.1 y) nm, Sec. VI, paper 4
    kx: float = Field(0.1e9, ge=0)  # [rad/m], 0.1 rad/nm, Sec. VI, paper 4
    ky: float = Field(0.1e9, ge=0)  # [rad/m]


class OnlineCfg(StrictModel):
    """Adaptive critic settings (Table 1, paper 4 by default = as printed)."""

    n_a: int = Field(20, ge=1, le=100000)  # Table 1, paper 4
    n_c: int = Field(20, ge=1, le=100000)  # Table 1, paper 4
    alpha_a: float = Field(1e-8, ge=0)  # Table 1, paper 4
    alpha_c: float = Field(1e-8, ge=0)  # Table 1, paper 4
    gamma: float = Field(0.5, ge=0, le=1)  # Table 1, paper 4
    l1: float = Field(0.1, ge=-1, le=1)  # Table 1, paper 4
    F: float = Field(0.1, ge=0)  # Table 1, paper 4; Deviation (ambiguity): read as the state weight of the cost (3)
    R: float = Field(0.1, ge=0)  # Table 1, paper 4
    Lambda: float = Field(100.0, gt=0)  # [1/s], Table 1, paper 4
    critic_rule: str = "as_printed"
    jbar_weight: float = Field(1.0, ge=0)
    kv: float = Field(0.0, ge=0)
    unit: float = Field(1.0, gt=0)  # [m], controller length unit (1 = SI as printed)
    time_unit: float = Field(1.0, gt=0)  # [s], controller time unit (1 = SI as printed)
    v_scale: float = Field(1.0, gt=0)


#: Working variant. Deviations (each also in nanoctl.control.adaptive_critic):
#: unit = 1 um, time_unit = 1/Lambda = 0.01 s: the NN sees positions in um and velocities as the distance
#: covered in 1/Lambda (um), i.e. the two terms of e_n = e + e'/Lambda on one scale. In SI tanh(V^T s) is
#: constant (inputs ~1e-6); with velocities in um/s the NN's output grows a velocity feedback d(W^T phi)/dv
#: as W_a grows, which undamps the stage (measured: a run-away of the x-y velocity after 0.28 s, contact lost).
#: alpha_a = 1e-3: condition (37) asks alpha_a |phi_a|^2 < g_min / g_max^2 = 0.0228 (g = T w^2 / Lambda per
#: axis), at the worst case |phi_a|^2 = n_a = 20 that is alpha_a < 1.1e-3; Table 1's 1e-8 learns u ~ s_d in
#: about 1e4 s. kv = 3: fixed feedback -kv e_n (the x-y discrete pole 1 - g_x kv = 0.26 stays inside the unit
#: circle; kv < 2 / g_x = 8.1). Critic: residual gradient (the printed (29) diverges, docs/paper5.md).
#: jbar_weight = 0: J ~ R |u|^2 / (1 - gamma) is set by the drive that holds the stage (u ~ s_d ~ 1 um), not
#: by the tracking error, and any weight that matters biases the tracking by jbar_weight J / g (see docs).
WORKING = dict(
    alpha_a=1e-3,  # Deviation: Table 1 has 1e-8 (no learning within a push); 1e-3 is inside (37) at |phi_a|^2 = n_a
    alpha_c=1e-3,  # Deviation: Table 1 has 1e-8; inside (38); no effect on the control while jbar_weight = 0
    critic_rule="residual_gradient",  # Deviation: (29) as printed diverges (docs/paper5.md)
    jbar_weight=0.0,  # Deviation: (33) has weight 1; J ~ R |u|^2 / (1 - gamma) biases u by J / g (ablation)
    kv=3.0,  # Deviation: fixed feedback -kv e_n (not in (13)); without it z loses contact (ablation)
    unit=1e-6,  # Deviation: controller length unit 1 um (the paper gives no input scaling)
    time_unit=0.01,  # Deviation: controller time unit 1/Lambda (velocities in um per 1/Lambda)
)


class TraditionalCfg(StrictModel):
    """The paper-3 NN force controller, as the ``pushing`` experiment configures it."""

    gain_rule: str = "band"  # "band" (F, K_v from the ramp-lag rule) or "decade" (F = learning_rate)
    band_m: float = Field(1e-9, gt=0)  # [m], allowed ramp lag of the band rule (pushing experiment)
    kv_ratio: float = Field(10.0, gt=0)  # decade rule only
    learning_rate: float = Field(0.1, ge=0)  # decade rule only
    k_f: float = Field(1.0, ge=0)  # [-], z force-loop gain (pushing experiment)
    n_hidden: int = Field(20, ge=1, le=100000)  # n_a, Table 1, paper 4
    input_scale: float = Field(1e-6, gt=0)  # [m], NN input scaling (Deviation in nn_force)


class DriftCfg(StrictModel):
    magnitude: float = Field(5e-9, ge=0)  # [m], |s_c| at the push start, Fig. 7, paper 4
    speed: float = Field(0.1e-9, gt=0)  # [m/s], |v_c|, Sec. III, paper 4 (0.01-0.1 nm/s)
    direction_deg: float = 45.0  # [deg] from x: our choice
    measurement_noise: float = Field(0.3e-9, ge=0)  # [m], std of the drift measured at t = 0: our choice

    @property
    def age_s(self) -> float:
        """Time from the reference image to the push start [s]."""
        return self.magnitude / self.speed


class MonteCarloCfg(StrictModel):
    seeds: int = Field(20, ge=0, le=100000)  # >= 20 (issue); 0 = skip
    workers: int = Field(2, ge=1, le=64)  # threads (the kernels release the GIL); results do not depend on it


#: Ablation: the working variant with one setting put back to Table 1 / as printed (label -> changes).
ABLATION = {
    "working": {},
    "alpha_a = 1e-8 (Table 1)": {"alpha_a": 1e-8},
    "alpha_c = 1e-8 (Table 1)": {"alpha_c": 1e-8},
    "critic (29) as printed": {"critic_rule": "as_printed"},
    "Jbar weight 1 (33) as printed": {"jbar_weight": 1.0},
    "Jbar weight 1e-3": {"jbar_weight": 1e-3},
    "kv = 0 (as printed)": {"kv": 0.0},
    "SI units (unit = 1 m, time unit = 1 s)": {"unit": 1.0, "time_unit": 1.0},
    "velocities in um/s (time unit = 1 s)": {"time_unit": 1.0},
}


class Config(StrictModel):
    sim: SimCfg = SimCfg()
    plant: PlantCfg = PlantCfg()
    surface: SurfaceCfg = SurfaceCfg()
    online_as_printed: OnlineCfg = OnlineCfg()
    online: OnlineCfg = OnlineCfg(**WORKING)
    traditional: TraditionalCfg = TraditionalCfg()
    drift: DriftCfg = DriftCfg()
    monte_carlo: MonteCarloCfg = MonteCarloCfg()
    ablation: bool = True  # run the ABLATION rows (online_rl, drift compensated, the run's seed)
    cases: list[Literal[CASES]] = list(CASES)  # cases to run (names as in the report)


QUICK = {"sim.push_length": 200e-9, "sim.pre_s": 0.05, "sim.settle_s": 0.05, "monte_carlo.seeds": 3}


# ---------------------------------------------------------------- set-up
def build_plant(cfg: Config) -> tuple[PushingParams, Substrate]:
    """Pushing-plant parameters and the substrate of Sec. VI, paper 4."""
    pl = cfg.plant
    sub = Substrate.sinusoid_2d(amplitude=cfg.surface.amplitude, kx=cfg.surface.kx, ky=cfg.surface.ky)
    gamma_x = math.radians(90.0 - cfg.sim.direction_from_y_deg)  # Deviation: direction from y -> from x
    params = pushing_plant(sub=sub, gamma=gamma_x, k_stage=pl.k_stage, k_z=pl.k_z, mu_ps=pl.mu_ps, mu_tp=pl.mu_tp,
                           alpha_deg=pl.alpha_deg, nominal_deflection=pl.nominal_deflection,
                           gap_tolerance=pl.gap_tolerance, radius_particle=pl.radius_particle)
    return params, sub


def drift_truth(cfg: Config, t: np.ndarray) -> np.ndarray:
    """True drift ``s_c(t)`` (n, 2) [m] relative to the reference image (Eq. (6.1), paper 3)."""
    d = cfg.drift
    a = math.radians(d.direction_deg)
    v = d.speed * np.array([math.cos(a), math.sin(a)])
    return v[None, :] * (np.asarray(t)[:, None] + d.age_s)


def drift_compensator(cfg: Config, rng: np.random.Generator):
    """Compensator from the drift measured at the reference image (0) and at the push start (noisy)."""
    from nanoctl.drift.compensator import DriftCompensator

    t_img = np.array([-cfg.drift.age_s, 0.0])
    meas = drift_truth(cfg, t_img)
    meas[1:] += rng.normal(0.0, cfg.drift.measurement_noise, size=(1, 2))
    return DriftCompensator.from_samples(t_img, meas, interval_s=cfg.drift.age_s)


def reference(cfg: Config, params: PushingParams, sub: Substrate, t: np.ndarray,
              shift: np.ndarray | None = None, rate: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """``s_d, s_d', s_d''`` (n, 3) each at times ``t`` (push starts at 0, held at A before).

    ``z_d = -z_sub`` at the planned particle position, differentiated exactly; ``shift``/``rate`` (n, 2)
    add the drift compensation to x-y (Sec. III, paper 4).
    """
    sc = cfg.sim
    u = params.direction
    T_push = sc.push_length / sc.speed
    along = sc.speed * np.clip(t, 0.0, T_push)
    moving = ((t > 0) & (t < T_push)).astype(float)
    c0 = params.contact_distance(params.nominal_beta())
    part = (along + c0)[:, None] * u[None, :]  # planned particle centre (sample frame)
    m = sub.modes
    ph = m[0, 1] * part[:, 0] + m[0, 2] * part[:, 1] + m[0, 3]
    w = (m[0, 1] * u[0] + m[0, 2] * u[1]) * sc.speed * moving  # d(phase)/dt
    pos = np.zeros((t.size, 3))
    vel = np.zeros((t.size, 3))
    acc = np.zeros((t.size, 3))
    pos[:, :2] = along[:, None] * u[None, :]
    vel[:, :2] = (sc.speed * moving)[:, None] * u[None, :]
    pos[:, 2] = -m[0, 0] * np.sin(ph)
    vel[:, 2] = -m[0, 0] * np.cos(ph) * w
    acc[:, 2] = m[0, 0] * np.sin(ph) * w * w
    if shift is not None:
        pos[:, :2] += shift
    if rate is not None:
        vel[:, :2] += rate
    return {"pos": pos, "vel": vel, "acc": acc, "particle_plan": part, "goal": (sc.push_length + c0) * u}


def _ac_config(o: OnlineCfg, dt: float) -> ac.AdaptiveCriticConfig:
    return ac.AdaptiveCriticConfig(m=3, dt=dt, n_a=o.n_a, n_c=o.n_c, alpha_a=o.alpha_a, alpha_c=o.alpha_c,
                                   gamma=o.gamma, l1=o.l1, Q=o.F, R=o.R, mapping="filtered",
                                   lam=1.0 / o.Lambda / o.time_unit,
                                   critic_rule=o.critic_rule, jbar_weight=o.jbar_weight, kv=o.kv,
                                   v_scale=o.v_scale)  # Eq. (5)-(7), paper 4: e_n = s_f / Lambda


def _ac_refs(pos: np.ndarray, vel: np.ndarray, unit: float, time_unit: float) -> np.ndarray:
    """Rows ``[y_d(k), y_d'(k), y_d(k+1), y_d(k+2)]`` in controller units (last sample repeated)."""
    p1 = np.vstack([pos[1:], pos[-1:]])
    p2 = np.vstack([pos[2:], pos[-1:], pos[-1:]])
    return np.hstack([pos, vel * time_unit, p1, p2]) / unit


def streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators of one trial: NN weights, plant disturbance, drift measurement."""
    names = ("weights", "disturbance", "drift")
    return {k: np.random.default_rng(s) for k, s in zip(names, np.random.SeedSequence(seed).spawn(3))}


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
        acfg = _ac_config(o, dt)
        st = ac.init(acfg, rng["weights"])
        Wa, Wc = st.Wa.copy(), st.Wc.copy()
        mem = [np.zeros(o.n_a), np.zeros(o.n_c), np.zeros(3), np.zeros(3), np.zeros(2)]
        refs = _ac_refs(ref["pos"][:N], ref["vel"][:N], o.unit, o.time_unit)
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
    res = _metrics(cfg, name, params, t, ref, s_c, X, PP, OUT, U, En, n_pre, n_done, diverged)
    res["series"]["J"] = J
    res["series"]["norms"] = No
    res["extra"] = extra
    res["params"] = params
    return res


def _metrics(cfg, name, params, t, ref, s_c, X, PP, OUT, U, En, n_pre, n_done, diverged) -> dict[str, Any]:
    sc = cfg.sim
    o = cfg.online
    dt = sc.dt
    end = n_done  # last valid state index is n_done
    e = X[:, :3] - ref["pos"]
    e_xy = np.linalg.norm(e[:, :2], axis=1)
    ks = np.arange(n_pre, end)  # push samples with a control
    nm = 1e9
    # Eq. (3), paper 4 with x - x_d the filtered error e_n = s_f / Lambda and Q := F, summed over the push times T
    # (Deviation: the paper's (2) is discounted with gamma = 0.5, which at T = 1e-5 s sees only ~10 samples)
    cost_track = float(dt * np.sum(o.F * np.sum((En[ks] * nm) ** 2, axis=1)))
    cost_ctrl = float(dt * np.sum(o.R * np.sum((U[ks] * nm) ** 2, axis=1)))
    after = np.arange(n_pre + int(round(sc.settle_s / dt)), end + 1)
    after = after[after <= end]
    push = np.arange(n_pre, end + 1)
    rms = lambda a: float(np.sqrt(np.mean(a ** 2))) if a.size else None  # noqa: E731
    contact = OUT[after, 4] > 0.5
    F_tp = OUT[after, 1][contact]
    zvar = float(np.std(F_tp) / np.mean(F_tp)) if F_tp.size > 1 and np.mean(F_tp) > 0 else None
    ev = detect_events(t[push], OUT[push, 3], OUT[push, 1], PP[push], ref["goal"], params=params)
    summary = {
        "controller": "traditional_nn" if name.startswith("traditional") else
                      ("online_rl_as_printed" if name.endswith("as_printed") else "online_rl"),
        "drift_compensated": not name.endswith("no_drift_comp"),
        "cost": None if diverged else cost_track + cost_ctrl, "cost_unit": "nm^2 s",
        "cost_tracking": None if diverged else cost_track, "cost_control": None if diverged else cost_ctrl,
        "paper_cost": PAPER_COST.get(name),
        "tracking_rmse_m": rms(e_xy[after]), "z_rmse_m": rms(e[after, 2]),
        "z_force_variation": zvar, "F_tp_mean_N": float(np.mean(F_tp)) if F_tp.size else None,
        "F_tp_std_N": float(np.std(F_tp)) if F_tp.size else None,
        "contact_lost": bool(ev["contact_lost"]), "contact_fraction": ev["contact_fraction"],
        "contact_lost_time_s": ev["contact_lost_time_s"],
        "final_particle_error_m": float(np.linalg.norm(PP[end] - ref["goal"])),
        "max_abs_tau_m": float(np.max(np.abs(U[:end]))) if end else 0.0,
        "diverged": bool(diverged), "n_steps": int(X.shape[0] - 1), "n_done": int(n_done),
    }
    series = {"t": t, "s": X[:, :3], "v": X[:, 3:], "s_d": ref["pos"], "v_d": ref["vel"], "e_xy": e_xy,
              "F_tp": OUT[:, 1], "gap": OUT[:, 3],
              "contact": OUT[:, 4], "z_sub": OUT[:, 5], "particle": PP, "drift": s_c, "u": np.vstack([U, U[-1:]]),
              "e_n": np.vstack([En, En[-1:]])}
    return {"summary": summary, "series": series}


# ---------------------------------------------------------------- gain conditions (37)-(40)
def gain_conditions(cfg: Config, res: dict[str, Any], which: str) -> list[dict[str, Any]]:
    """Conditions (37)-(40) of Theorem 1, paper 4, for an online case.

    (37)-(40) are (32)-(35) of paper 5 except (38): ``0 < alpha_c |phi_c|^2 < 1`` has no ``gamma^2``
    (paper 5's (33) has). ``g_min, g_max`` from ``d e_n(k+1) / d u(k)`` of the ZOH map along the run;
    ``|phi|^2`` at the worst case ``n`` (Fact 1) and the largest seen in the run.
    """
    o = cfg.online_as_printed if which == "online_rl_as_printed" else cfg.online
    ex = res["extra"]
    p = res["params"].as_array()
    Xs = np.column_stack([res["series"]["s"], res["series"]["v"]])
    idx = np.linspace(0, Xs.shape[0] - 1, 25).astype(int)
    g_min, g_max = input_gain_range(pushing_dynamics, p, Xs[idx], dt=cfg.sim.dt, substeps=cfg.sim.substeps,
                                    mapping="filtered", lam=1.0 / o.Lambda,
                                    integrator=rk4_zoh_of(pushing_dynamics))  # the plant step's compiled copy
    acfg = ex["acfg"]
    unit, tu = ex["unit"], ex["time_unit"]
    refs = _ac_refs(res["series"]["s_d"], res["series"]["v_d"], unit, tu)
    pa, pc = 0.0, 0.0
    for k in idx:
        s, xc, _, _ = ac.ac_features(acfg.map_params(), Xs[k, :3] / unit, Xs[k, 3:] * tu / unit, refs[k])
        fa = hidden(ex["Va"], s)
        fc = hidden(ex["Vc"], xc)
        pa, pc = max(pa, float(fa @ fa)), max(pc, float(fc @ fc))
    worst = check_theorem1(alpha_a=o.alpha_a, alpha_c=o.alpha_c, gamma=o.gamma, l1=o.l1, n_a=o.n_a, n_c=o.n_c,
                           g_min=g_min, g_max=g_max, warn=False)
    seen = check_theorem1(alpha_a=o.alpha_a, alpha_c=o.alpha_c, gamma=o.gamma, l1=o.l1, n_a=o.n_a, n_c=o.n_c,
                          g_min=g_min, g_max=g_max, phi_a_sq=pa, phi_c_sq=pc, warn=False)
    out = []
    names = {"Eq. (32)": "Eq. (37)", "Eq. (33)": "Eq. (38)", "Eq. (34)": "Eq. (39)", "Eq. (35)": "Eq. (40)"}
    for cw, cs in zip(worst, seen):
        row = {"equation": names[cw["equation"]] + ", paper 4", "paper5_equation": cw["equation"] + ", paper 5"}
        if cw["equation"] == "Eq. (33)":  # paper 4's (38) has no gamma^2
            vw, vs = o.alpha_c * o.n_c, o.alpha_c * pc
            row.update(condition="alpha_c |phi_c|^2", value_worst_case=vw, value_in_run=vs, lower=0.0, upper=1.0,
                       holds_worst_case=bool(0 < vw < 1), holds_in_run=bool(0 < vs < 1),
                       paper5_form_value=cw["value"], note="paper 4 prints (38) without the gamma^2 of paper 5's (33)")
        else:
            row.update(condition=cw["condition"], value_worst_case=cw["value"], value_in_run=cs["value"],
                       lower=cw["lower"], upper=cw["upper"], holds_worst_case=cw["holds"], holds_in_run=cs["holds"])
        out.append(row)
    out.append({"equation": "input gain", "g_min": g_min, "g_max": g_max, "phi_a_sq_max_in_run": pa,
                "phi_c_sq_max_in_run": pc})
    return out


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


# ---------------------------------------------------------------- outputs
FIG_OF = {"online_rl": "Fig. 5", "traditional_nn": "Fig. 6", "online_rl_no_drift_comp": "Fig. 7"}


def _g(v: Any) -> str:
    """A progress-line number: 4 significant digits, n/a for a missing one."""
    return "n/a" if v is None else f"{v:.4g}"


def _figure(out: Path, name: str, s: dict[str, np.ndarray], k: int) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    t = s["t"][::k]
    fig, ax = new_figure(4, 1, width=7.0, height=1.7)
    for i, lab in enumerate(("x_s", "y_s")):
        ax[i, 0].plot(t, s["s_d"][::k, i] * 1e9, "--", color="k", lw=1, label="desired")
        ax[i, 0].plot(t, s["s"][::k, i] * 1e9, "-", color="C0", lw=1, label="actual")
        ax[i, 0].set_ylabel(f"{lab} [nm]")
    ax[0, 0].legend(loc="upper left", fontsize=7)
    ax[2, 0].plot(t, (s["s"][::k, 2] - s["s_d"][::k, 2]) * 1e9, color="C0", lw=1)
    ax[2, 0].set_ylabel("z_s - z_d [nm]")
    ax[3, 0].plot(t, s["F_tp"][::k] * 1e9, color="C1", lw=1)
    ax[3, 0].set_ylabel("F_tp [nN]")
    ax[3, 0].set_xlabel("t [s] (push starts at 0)")
    ax[0, 0].set_title(f"{name} ({FIG_OF.get(name, 'extra')} analogue, paper 4)")
    f = f"{name}.png"
    save_figure(fig, out / f)
    return f


def _mc_figure(out: Path, mc: dict[str, Any]) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(1, 2, width=7.0, height=2.6)
    r = [x["cost_ratio"] for x in mc["trials"] if x["cost_ratio"] is not None]
    tr = [x["tracking_cost_ratio"] for x in mc["trials"] if x["tracking_cost_ratio"] is not None]
    ax[0, 0].plot(r, "o", label="cost")
    ax[0, 0].plot(tr, "s", label="tracking part")
    ax[0, 0].axhline(377.75 / 468.02, ls="--", color="k", lw=1, label="paper 0.81")
    ax[0, 0].set_yscale("log")
    ax[0, 0].set_xlabel("trial")
    ax[0, 0].set_ylabel("online / traditional")
    ax[0, 0].legend(fontsize=7)
    za = [x["zvar_online"] for x in mc["trials"]]
    zb = [x["zvar_traditional"] for x in mc["trials"]]
    ax[0, 1].plot([np.nan if v is None else v for v in za], "o", label="online_rl")
    ax[0, 1].plot([np.nan if v is None else v for v in zb], "s", label="traditional_nn")
    ax[0, 1].set_xlabel("trial")
    ax[0, 1].set_ylabel("std/mean of F_tp")
    ax[0, 1].legend(fontsize=7)
    save_figure(fig, out / "monte_carlo.png")
    return "monte_carlo.png"


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the cases, the Monte Carlo and the gain checks; write figures, trajectories and the summary."""
    out = Path(out)
    for c in cfg.cases:
        if c not in CASES:
            raise ConfigError(f"pushing_rl: unknown case {c!r}; known: {', '.join(CASES)}.")
    t0 = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    figures = []
    k = cfg.sim.record_every
    with progress.bar(len(cfg.cases), f"{NAME} cases") as bar:
        for name in cfg.cases:
            res = run_case(cfg, name, seed=seed)
            results[name] = res
            s = res["series"]
            figures.append({"file": _figure(out, name, s, k),
                            "caption": f"{name} ({FIG_OF.get(name, 'no paper figure')} analogue): desired (dashed) "
                                       "and actual x_s, y_s; z_s - z_d; tip-particle force F_tp."})
            units = {"s": "m", "s_d": "m", "e_xy": "m", "F_tp": "N", "gap": "m", "contact": "1", "z_sub": "m",
                     "particle": "m", "drift": "m", "u": "m", "e_n": "m"}
            Trajectory(t=s["t"][::k], signals={kk: s[kk][::k] for kk in units}, units=units, seed=seed).to_netcdf(
                out / f"{name}.nc")
            sm = res["summary"]
            progress.log(f"{name}: cost {_g(sm['cost'])}, rmse {_g(sm['tracking_rmse_m'])} m, "
                         f"zvar {_g(sm['z_force_variation'])}")
            bar.update(1)
    cases = {n: r["summary"] for n, r in results.items()}
    gains = {n: gain_conditions(cfg, results[n], n) for n in ("online_rl", "online_rl_as_printed") if n in results}
    mc = monte_carlo(cfg, seed=seed, progress=progress) if cfg.monte_carlo.seeds > 0 else None
    ablation = None
    if cfg.ablation:
        ablation = {}
        for label, change in ABLATION.items():
            o = OnlineCfg(**{**cfg.online.model_dump(), **change})
            sm = run_case(cfg, "online_rl", seed=seed, online=o)["summary"]
            ablation[label] = {"changes": change, **{k: sm[k] for k in (
                "tracking_rmse_m", "z_rmse_m", "z_force_variation", "contact_lost", "diverged", "cost_tracking",
                "cost", "final_particle_error_m")}}
    if mc:
        figures.append({"file": _mc_figure(out, mc), "caption": "Monte Carlo: cost ratio online / traditional per "
                        "trial (and its tracking part), and the force variation of both controllers."})
    rows = [[n, s["cost"], s["paper_cost"], s["cost_tracking"], s["tracking_rmse_m"], s["z_rmse_m"],
             s["z_force_variation"], s["contact_lost"], s["final_particle_error_m"]] for n, s in cases.items()]
    tables = [{"title": "Pushing with the online adaptive critic vs the traditional NN (cost in nm^2 s)",
               "columns": ["case", "cost", "paper cost", "cost_tracking", "tracking_rmse_m", "z_rmse_m",
                           "z_force_variation", "contact_lost", "final_particle_error_m"], "rows": rows}]
    for n, g in gains.items():
        tables.append({"title": f"Theorem 1 conditions (37)-(40), paper 4: {n}",
                       "columns": ["equation", "condition", "worst case |phi|^2 = n", "holds", "in run", "holds"],
                       "rows": [[r["equation"], r.get("condition"), r.get("value_worst_case"),
                                 r.get("holds_worst_case"), r.get("value_in_run"), r.get("holds_in_run")]
                                for r in g if "condition" in r]})
    if ablation:
        tables.append({"title": "Ablation: the working online controller with one setting as printed (seed of the run)",
                       "columns": ["variant", "tracking_rmse_m", "z_rmse_m", "z_force_variation", "contact_lost",
                                   "cost_tracking"],
                       "rows": [[k, v["tracking_rmse_m"], v["z_rmse_m"], v["z_force_variation"], v["contact_lost"],
                                 v["cost_tracking"]] for k, v in ablation.items()]})
    return {"cases": cases, "gain_conditions": gains, "monte_carlo": mc, "ablation": ablation,
            "paper_costs": PAPER_COST, "paper_cost_ratio": PAPER_COST["online_rl"] / PAPER_COST["traditional_nn"],
            "elapsed_s": time.perf_counter() - t0,
            "claims": _claims(cfg, cases, mc, gains), "tables": tables, "figures": figures, "notes": _notes(cfg)}


def _claims(cfg: Config, cases: dict[str, dict[str, Any]], mc: dict[str, Any] | None,
            gains: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    out = []
    g = cases.get
    paper_ratio = PAPER_COST["online_rl"] / PAPER_COST["traditional_nn"]
    a, b, p = g("online_rl"), g("traditional_nn"), g("online_rl_as_printed")
    if a and b and a["cost"] is not None and b["cost"] is not None:
        ratio = a["cost"] / b["cost"]
        tratio = a["cost_tracking"] / b["cost_tracking"]
        mc_txt = ""
        holds = ratio <= paper_ratio
        if mc and mc["cost_ratio"]["n"]:
            cr = mc["cost_ratio"]
            mc_txt = (f"; over {cr['n']} seeds the ratio is {cr['mean']:.4g} +- {cr['std']:.2g} "
                      f"(min {cr['min']:.4g}, max {cr['max']:.4g})")
            holds = cr["mean"] <= paper_ratio
        out.append(claim("The online controller's cost is lower than the traditional NN's: 377.75 vs 468.02 "
                         "(ratio 0.81), Sec. VI", paper_ratio,
                         {"ratio": ratio, "tracking_part_ratio": tratio, "online": a["cost"],
                          "traditional": b["cost"]}, bool(holds),
                         "working variant (online_rl); cost = T sum (F |e_n|^2 + R |tau|^2) in nm^2 s, the same for "
                         "both; the drive tau ~ s_d that holds the stage dominates it for every controller" + mc_txt))
    if a and b and a["z_force_variation"] is not None and b["z_force_variation"] is not None:
        out.append(claim("The online controller stabilizes the stage along z better (a more stable force on the "
                         "particle), Figs. 5-6", "steadier z",
                         {"z_force_variation_online": a["z_force_variation"],
                          "z_force_variation_traditional": b["z_force_variation"],
                          "z_rmse_online_m": a["z_rmse_m"], "z_rmse_traditional_m": b["z_rmse_m"]},
                         bool(a["z_force_variation"] < b["z_force_variation"] and a["z_rmse_m"] < b["z_rmse_m"]),
                         "std/mean of the tip-particle force while in contact and rms of z_s - z_d after settle_s; "
                         "the traditional controller closes a force loop on the measured deflection, the online "
                         "controller sees the stage state only"))
    if p:
        out.append(claim("The online controller with the Table 1 parameters (as printed) pushes the particle",
                         "works (Fig. 5)", {"tracking_rmse_m": p["tracking_rmse_m"], "contact_lost": p["contact_lost"],
                                            "diverged": p["diverged"],
                                            "final_particle_error_m": p["final_particle_error_m"]},
                         bool(not p["diverged"] and not p["contact_lost"] and p["tracking_rmse_m"] is not None
                              and p["tracking_rmse_m"] < 5e-9),
                         "alpha_a = 1e-8: the action update (33) changes u by alpha_a |phi_a|^2 e per step, an "
                         "integral gain of ~1e-3 1/s at T = 1e-5 s, so the action NN cannot build the drive u ~ s_d "
                         "within the push; in SI the NN inputs (metres) leave tanh(V^T s) constant"))
    nc = g("online_rl_no_drift_comp")
    if nc and a:
        worse = (nc["final_particle_error_m"] > 2 * a["final_particle_error_m"]) or (nc["contact_lost"]
                                                                                    and not a["contact_lost"])
        out.append(claim("Without drift compensation a 5 nm drift deteriorates the closed loop (Fig. 7)",
                         "deteriorates", {"final_particle_error_m": nc["final_particle_error_m"],
                                          "compensated_final_particle_error_m": a["final_particle_error_m"],
                                          "contact_lost": nc["contact_lost"],
                                          "tracking_rmse_m": nc["tracking_rmse_m"]}, bool(worse),
                         "'deteriorates' = the particle ends more than 2x farther from its goal (sample frame) "
                         "than with compensation, or contact lost only without it; here "
                         f"{nc['final_particle_error_m']:.3g} m vs {a['final_particle_error_m']:.3g} m, contact lost "
                         f"{nc['contact_lost']} (with compensation {a['contact_lost']})"))
        out.append(claim("Without drift compensation the closed loop goes towards instability (Fig. 7)",
                         "towards instability", {"diverged": nc["diverged"], "tracking_rmse_m": nc["tracking_rmse_m"],
                                                 "compensated_tracking_rmse_m": a["tracking_rmse_m"]},
                         bool(nc["diverged"]),
                         "'instability' = the run diverged (a state non-finite or beyond its bound); here "
                         + ("it diverged" if nc["diverged"] else
                            "it did not: the stage keeps tracking s_d (rmse "
                            + ("n/a" if nc["tracking_rmse_m"] is None else f"{nc['tracking_rmse_m']:.3g} m")
                            + "), only the particle is missed")))
    for n, rows in gains.items():
        bad = [r["equation"] for r in rows if "condition" in r and not r["holds_worst_case"]]
        out.append(claim(f"Theorem 1 conditions (37)-(40) hold for the configuration ({n})", "hold",
                         {r["equation"]: r.get("value_worst_case") for r in rows if "condition" in r},
                         not bad, ("violated: " + ", ".join(bad)) if bad else "all hold at |phi|^2 = n"))
    return out


def _notes(cfg: Config) -> list[str]:
    return [
        "F = 0.1 of Table 1 is read as the state weight of the cost (3); Q = 20 is the stage quality factor.",
        "Table 1 gamma = 0.5 violates (40) gamma > 1/2 (strict), as in paper 5.",
        "The cost of the paper (377.75, 468.02) has no stated definition or unit: only the ratio is compared.",
        "Forces enter the stage divided by k_stage = 1 N/m (Eq. (4.7), paper 3 as printed; Deviation in piezo_stage).",
        f"Drift: {cfg.drift.magnitude:g} m at the push start, {cfg.drift.speed:g} m/s along "
        f"{cfg.drift.direction_deg:g} deg; the compensator measures it with {cfg.drift.measurement_noise:g} m noise.",
        "The traditional NN is the paper-3 controller as the pushing experiment configures it (band gain rule, "
        "force loop K_f on the measured deflection, feed-forward of the stage model Omega^-2 g(s)).",
    ]
