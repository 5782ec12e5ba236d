"""Set-up of the ``pushing_rl`` experiment: the plant and substrate of Sec. VI, paper 4, the drift and its
compensator, the reference, the adaptive-critic configuration and the random streams of a trial.

One job: build what a case runs on. The plant and the paper-3 NN force controller come from the set-up shared
with ``pushing`` (:mod:`nanoctl.experiments._pushing_setup`).
"""

from __future__ import annotations

import math

import numpy as np

from nanoctl.control import adaptive_critic as ac
from nanoctl.experiments._pushing_setup import pushing_plant
from nanoctl.experiments.pushing_rl.config import Config, OnlineCfg
from nanoctl.plants.pushing import PushingParams
from nanoctl.plants.substrate import Substrate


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


def ac_config(o: OnlineCfg, dt: float) -> ac.AdaptiveCriticConfig:
    return ac.AdaptiveCriticConfig(m=3, dt=dt, n_a=o.n_a, n_c=o.n_c, alpha_a=o.alpha_a, alpha_c=o.alpha_c,
                                   gamma=o.gamma, l1=o.l1, Q=o.F, R=o.R, mapping="filtered",
                                   lam=1.0 / o.Lambda / o.time_unit,
                                   critic_rule=o.critic_rule, jbar_weight=o.jbar_weight, kv=o.kv,
                                   v_scale=o.v_scale)  # Eq. (5)-(7), paper 4: e_n = s_f / Lambda


def ac_refs(pos: np.ndarray, vel: np.ndarray, unit: float, time_unit: float) -> np.ndarray:
    """Rows ``[y_d(k), y_d'(k), y_d(k+1), y_d(k+2)]`` in controller units (last sample repeated)."""
    p1 = np.vstack([pos[1:], pos[-1:]])
    p2 = np.vstack([pos[2:], pos[-1:], pos[-1:]])
    return np.hstack([pos, vel * time_unit, p1, p2]) / unit


def streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators of one trial: NN weights, plant disturbance, drift measurement."""
    names = ("weights", "disturbance", "drift")
    return {k: np.random.default_rng(s) for k, s in zip(names, np.random.SeedSequence(seed).spawn(3))}
