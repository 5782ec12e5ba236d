"""Running one ``pushing`` case: the compiled closed loop and the simulation of a case.

One job: put the set-up together and run it through the compiled force loop shared with ``pushing_rl``
(:func:`nanoctl.sim.pushing_rl_loop.run_pushing_force_loop`); scoring is :mod:`.score`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from nanoctl._jit import pure
from nanoctl.experiments._pushing_setup import nn_force_setup, pushing_plant
from nanoctl.experiments.pushing.config import CASE_NAMES, Config
from nanoctl.experiments.pushing.score import score_case
from nanoctl.experiments.pushing.setup import (
    case_spec,
    compensator,
    image_times,
    plan,
    substrate,
)
from nanoctl.sim.noise import UniformNoise
from nanoctl.sim.pushing_rl_loop import run_pushing_force_loop


# ---------------------------------------------------------------- the compiled closed loop
def closed_loop(use_nn, x0, P0, d0, p, modes, dt, substeps, ref, dist, sc, zeta0, W0, V, F, zeta_d,
                omega, Q, lam, kv, kf, in_scale, *, compiled=True):
    """Run the pushing loop for ``ref.shape[0]`` samples (:func:`nanoctl.sim.pushing_rl_loop.run_pushing_force_loop`).

    ``ref`` (n, 9): ``[s_d, s_d', s_d'']`` per sample; ``dist`` (n, 3) disturbance [m];
    ``sc`` (n + 1, 2) true drift at the sample instants [m]. Returns ``(X (n+1, 6), Ppos (n+1, 2),
    OUT (n+1, 8), TAU (n, 3), FHAT (n, 3), NW (n+1,), W_final)``. ``compiled=False`` runs the same loop
    source uncompiled (the reference the tests compare against).

    A plain function around the compiled force loop (the arrays are allocated here): a compiled wrapper
    would link and re-optimise the whole force loop once more on a cold cache (seconds) for no run-time gain.
    """
    loop = run_pushing_force_loop if compiled else pure(run_pushing_force_loop)
    n = ref.shape[0]
    X = np.full((n + 1, 6), np.nan)
    PP = np.full((n + 1, 2), np.nan)
    OUT = np.zeros((n + 1, 8))
    TAU = np.zeros((n, 3))
    FHAT = np.zeros((n, 3))
    En = np.zeros((n, 3))
    Norms = np.zeros((n, 2))
    W = np.array(W0, dtype=float, order="C")  # a copy: tuned in place by the loop
    OUT[0, 0] = zeta0
    loop(bool(use_nn), x0, P0, float(d0), p, modes, float(dt), int(substeps), ref, dist, sc, np.inf, float(zeta0),
         W, V, float(F), float(zeta_d), omega, Q, lam, kv, kf, in_scale, X, PP, OUT, TAU, En, FHAT, Norms)
    NW = np.zeros(n + 1)
    NW[1:] = Norms[:, 0]
    return X, PP, OUT, TAU, FHAT, NW, W


def run_case(cfg: Config, name: str, *, seed: int = 0, dt: float | None = None) -> dict[str, Any]:
    """Simulate one case; returns the time series (full rate) and the metrics."""
    spec = case_spec(name)
    sc = cfg.sim
    if dt is None:
        dt = cfg.control.fast_dt if spec["gain_rule"] == "fast" else sc.dt
    # the NN's V and the rough surface depend on the seed only (the same for every case, a fair comparison);
    # disturbance and drift-measurement noise get a child per case
    rng_nn, rng_s = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    ss = np.random.SeedSequence([seed, CASE_NAMES.index(name)])
    rng_d, rng_m = [np.random.default_rng(s) for s in ss.spawn(2)]
    pl = cfg.plant
    sub = substrate(cfg, spec["rough"], rng_s)
    params = pushing_plant(sub=sub, gamma=math.radians(sc.gamma_deg), k_stage=pl.k_stage, k_z=pl.k_z, mu_ps=pl.mu_ps,
                           mu_tp=pl.mu_tp, alpha_deg=pl.alpha_deg, nominal_deflection=cfg.control.zeta_d,
                           gap_tolerance=pl.gap_tolerance, damage_force=pl.damage_force, electrostatic=pl.electrostatic)
    stage = params.stage
    T = sc.push_length / sc.speed + sc.hold_s
    n = int(round(T / dt))
    t_all = np.arange(n + 1) * dt
    v = np.array(cfg.drift.velocity)
    if spec["drift"] == "none":
        s_c = np.zeros((n + 1, 2))
    else:
        s_c = v[None, :] * (t_all + cfg.drift.drift_age_s)[:, None]  # s_r = s + s_c, Eq. (6.1), paper 3
    shift = rate = None
    if spec["drift"] == "truth":
        shift, rate = s_c[:n], np.broadcast_to(v, (n, 2))
    measured = None
    if spec["drift"] in ("compensator", "images"):
        comp, measured = compensator(cfg, rng_m, images=spec["drift"] == "images")
        shift, rate = comp.offset(t_all[:n]), comp.rate(t_all[:n])
    pln = plan(cfg, params, sub, n, dt, shift, rate)
    ref = pln["ref"]
    c = cfg.control
    rule = spec["gain_rule"] or c.gain_rule
    nn_cfg, state = nn_force_setup(params, rng_nn, dt=dt, lam=c.lam, kv_ratio=c.kv_ratio, k_f=c.k_f, zeta_d=c.zeta_d,
                                   learning_rate=c.learning_rate, n_hidden=c.n_hidden, input_scale=c.input_scale,
                                   band=sc.band_m if rule == "band" else None, speed=sc.speed, start=ref[0, :3])
    if rule == "fast":
        nn_cfg = replace(nn_cfg, k_v_explicit=tuple(c.fast_pole / w**2 for w in stage.omega))
    F = nn_cfg.learning_rate
    om, q, lam, kv, kf, in_scale = nn_cfg.arrays()
    spec = {**spec, "gain_rule": rule, "learning_rate": F, "k_v": list(nn_cfg.k_v),
            "drift_measured": None if measured is None else measured,
            "drift_true_at_images": None if measured is None else v[None, :] * (image_times(cfg) + cfg.drift.drift_age_s)[:, None]}
    bound = stage.disturbance_bound if sc.disturbance else 0.0
    use_nn = spec["controller"] == "nn"
    pvec = params.as_array()
    # pre-phase: the tip is held at the start point, away from any particle (no contact, no force loop)
    n_pre = int(round(c.pre_s / dt))
    x_start = np.zeros(6)
    W = state.W_hat
    if n_pre > 0:
        ref_pre = np.zeros((n_pre, 9))
        ref_pre[:, 0:3] = ref[0, 0:3]
        X0, _, _, _, _, _, W = closed_loop(
            use_nn, x_start, np.array([1.0, 1.0]), params.indentation0, pvec, sub.modes, dt, sc.substeps, ref_pre,
            UniformNoise(bound=bound).sample(rng_d, n_pre, 3, dt), np.zeros((n_pre + 1, 2)), 0.0, W, state.V, F,
            c.zeta_d, om, q, lam, kv, np.zeros(3), in_scale)
        x_start = X0[-1].copy()
    dist = UniformNoise(bound=bound).sample(rng_d, n, 3, dt)
    c0 = params.contact_distance(params.nominal_beta())
    P0 = c0 * params.direction  # the particle touching the tip at A in the reference image (sample frame)
    touching0 = np.linalg.norm(P0 + s_c[0] - x_start[:2]) <= c0 + params.gap_tolerance
    zeta0 = c.zeta_d if touching0 else 0.0
    X, PP, OUT, TAU, FHAT, NW, _ = closed_loop(
        use_nn, x_start, P0, params.indentation0, pvec, sub.modes, dt, sc.substeps, ref, dist, s_c, zeta0, W,
        state.V, F, c.zeta_d, om, q, lam, kv, kf, in_scale)
    OUT[0, 3] = max(np.linalg.norm(P0 + s_c[0] - x_start[:2]) - c0, 0.0) if not touching0 else 0.0
    OUT[0, 4] = float(touching0)
    return score_case(cfg, name, params, pln, t_all, X, PP, OUT, TAU, NW, s_c, dt, spec)
