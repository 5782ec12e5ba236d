"""Experiment ``pushing``: AFM nanoparticle pushing with PD and NN force control and drift compensation, paper 3.

Pushes a particle of ``R_p = 30 nm`` from A to B at ``gamma = 30 deg`` and 1000 nm/s (Sec. VII, paper 3):

- ``pd_flat``: PD without roughness (Fig. 6); ``pd_rough``: PD with a 1-nm sinusoidal surface (Fig. 7);
- ``nn_flat`` (for comparison) and ``nn_rough``: NN force controller (Fig. 8);
- ``nn_drift_uncompensated``: NN with 0.1 nm/s drift per axis, no compensation (Fig. 9);
- ``nn_drift_truth``: the desired trajectory shifted by the true drift, ``s_d = [x_d + x_c, y_d + y_c, z_d]``
  (Sec. VI; the upper bound of what compensation can do);
- ``nn_drift_compensator``: the shift from :class:`nanoctl.drift.compensator.DriftCompensator` built from
  drift measurements at the imaging instants (noisy), with its prediction and sinc reconstruction;
- ``nn_drift_images``: the same, with the drift measured from simulated AFM scans by block phase correlation
  (:mod:`nanoctl.drift.simulate`, :mod:`nanoctl.drift.estimate`): the image-based loop end to end;
- ``nn_rough_decade``: the NN with paper 4's learning rate F = 0.1 and ``K_v`` one decade above Lambda;
- ``pd_flat_fast``, ``pd_rough_fast``: the PD with a 50 kHz r-loop at dt = 1 us (what a PD needs without a model).

Gains (paper 3 gives none): ``control.gain_rule = "band"`` designs F and K_v for a 1-nm ramp lag with a critically
damped adaptation loop (:func:`nanoctl.control.nn_force.band_gains`); the PD uses the same K_v.

The closed loop is the compiled force loop shared with ``pushing_rl``
(:func:`nanoctl.sim.pushing_rl_loop.run_pushing_force_loop`, through :func:`closed_loop`): the controller at the sample time
``dt`` (zero-order hold), the plant integrated by RK4 with ``substeps`` per sample, the particle
moved quasi-statically each sample (:mod:`nanoctl.plants.pushing`).

Drift model: ``s_c(t) = v_c (t + drift_age_s)``. A and B are planned on a reference image taken
``drift_age_s`` before the push starts (default one imaging interval, 256 s, Sec. II, paper 3:
"the drift between two images taken at 256 sec interval can be as much as 25.6 nm").

Summary fields per case: ``tracking_rmse_m`` (stage x-y error after ``settle_s``),
``convergence_time_s`` (first time after which the x-y error stays within ``band_m``),
``force_error_rmse`` (``k_z zeta_e`` after ``settle_s``, N), ``contact_lost``,
``final_position_error_m`` (particle centre vs its goal, sample frame), and more.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from nanoctl._jit import pure
from nanoctl.config import StrictModel
from nanoctl.errors import ConfigError
from nanoctl.experiments._pushing_setup import nn_force_setup, pushing_plant
from nanoctl.experiments.registry import claim, describe
from nanoctl.plants.pushing import PushingParams, detect_events
from nanoctl.plants.substrate import Substrate
from nanoctl.sim.noise import UniformNoise
from nanoctl.sim.pushing_rl_loop import run_pushing_force_loop
from nanoctl.sim.trajectory import Trajectory

NAME = "pushing"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

CASE_NAMES = ("pd_flat", "pd_rough", "nn_flat", "nn_rough", "nn_drift_uncompensated", "nn_drift_truth",
              "nn_drift_compensator", "nn_drift_images", "nn_rough_decade", "pd_flat_fast", "pd_rough_fast")


class SimCfg(StrictModel):
    dt: float = Field(1e-5, gt=0)  # [s], sample time T of Sec. VI, paper 4 (see the step check)
    substeps: int = Field(1, ge=1, le=100000)  # RK4 steps per sample: fastest closed-loop mode ~1.6e3 rad/s, |lambda h| ~ 0.02
    push_length: float = Field(1000e-9, gt=0)  # [m], A to B: our choice (paper gives none): 1 s at 1000 nm/s
    speed: float = Field(1000e-9, gt=0)  # [m/s], Sec. VII, paper 3
    hold_s: float = Field(0.2, ge=0)  # [s], time at B after the push: our choice
    # Deviation: gamma measured from the x axis as (4.7) uses it (cos for x); the text says from the y axis
    gamma_deg: float = Field(30.0)  # [deg], Sec. VII, paper 3
    settle_s: float = Field(0.4, ge=0)  # [s], metrics after this (the paper's 0.4 s claim)
    band_m: float = Field(1e-9, gt=0)  # [m], convergence band: the ~1 nm AFM resolution of Sec. V, paper 3
    disturbance: bool = True  # bounded uniform d, |d| <= d_N (Table 1, paper 4)
    record_every: int = Field(10, ge=1, le=100000)  # decimation of the saved trajectories
    claim_seeds: int = Field(5, ge=1, le=100000)  # seeds of nn_rough for the convergence claim (the NN's V is random)


class SurfaceCfg(StrictModel):
    kind: Literal["sinusoid", "sinusoid_2d", "random"] = "sinusoid"  # Sec. VII, paper 3: a sinusoid
    amplitude: float = Field(1e-9, ge=0)  # [m], Sec. VII, paper 3
    wavenumber: float = Field(0.1e9, gt=0)  # [rad/m], 0.1 rad/nm of Sec. VI, paper 4 (paper 3 gives none)
    direction_deg: float = 0.0  # [deg], wave-vector direction of the 1-D sinusoid: our choice (x axis)
    rms: float = Field(0.5e-9, ge=0)  # [m], random surface only
    correlation_length: float = Field(20e-9, gt=0)  # [m], random surface only
    estimate_pixel: float = Field(1e-9, ge=0)  # [m], z_sub_hat from an image of this pixel (Sec. V: ~1 nm)


class PlantCfg(StrictModel):
    k_stage: float = Field(1.0, gt=0)  # [N/m], 1 = Eq. (4.7) as printed (Deviation in piezo_stage)
    k_z: float = Field(1.0, gt=0)  # [N/m], cantilever: our choice
    mu_ps: float = Field(0.3, ge=0)  # [-], our choice
    mu_tp: float = Field(0.3, ge=0)  # [-], our choice
    alpha_deg: float = Field(10.0, ge=0, lt=90)  # [deg], cantilever tilt: our choice
    electrostatic: bool = False  # Sec. III.C, paper 3: neglected
    damage_force: float = Field(1e-7, gt=0)  # [N], our choice
    gap_tolerance: float = Field(1e-9, gt=0)  # [m], our choice


class ControlCfg(StrictModel):
    gain_rule: Literal["band", "decade"] = "band"  # see nanoctl.control.nn_force.band_gains / pushing_pd
    fast_pole: float = Field(2 * math.pi * 50e3, gt=0)  # [rad/s], r-loop pole of the *_fast PD cases: our choice
    fast_dt: float = Field(1e-6, gt=0)  # [s], their sample time (fast_pole * dt = 0.31)
    pre_s: float = Field(0.3, ge=0)  # [s], the tip held at A (no contact) before the push: our choice
    lam: float = Field(100.0, gt=0)  # [1/s], Lambda, Table 1, paper 4
    kv_ratio: float = Field(10.0, gt=0)  # r-loop pole / Lambda: our choice
    k_f: float = Field(1.0, ge=0)  # [-], z force-loop gain: our choice
    learning_rate: float = Field(0.1, ge=0)  # F, Table 1, paper 4
    n_hidden: int = Field(20, ge=1, le=100000)  # Table 1, paper 4
    zeta_d: float = Field(12.77e-9, gt=0)  # [m], Sec. VII, paper 3
    input_scale: tuple[float, float, float] = (1e-6, 1e-6, 1e-6)  # [m], NN input scaling (Deviation in nn_force)


class DriftCfg(StrictModel):
    velocity: tuple[float, float] = (0.1e-9, 0.1e-9)  # [m/s], (x, y): 0.1 nm/s (Fig. 9, paper 3) per axis
    image_interval_s: float = Field(256.0, gt=0)  # [s], Sec. II, paper 3
    n_images: int = Field(2, ge=2, le=100000)  # images before the push: the reference (A, B planned on it) ... the last at t=0
    measurement_noise: float = Field(0.3e-9, ge=0)  # [m], std of each drift measurement (compensator case)
    image_size: int = Field(256, ge=64, le=8192)  # [px], simulated scans of the images case (1 nm pixels)

    @property
    def drift_age_s(self) -> float:
        """Time from the reference image to the push start [s]: ``(n_images - 1) * image_interval_s``."""
        return (self.n_images - 1) * self.image_interval_s


class Config(StrictModel):
    sim: SimCfg = SimCfg()
    surface: SurfaceCfg = SurfaceCfg()
    plant: PlantCfg = PlantCfg()
    control: ControlCfg = ControlCfg()
    drift: DriftCfg = DriftCfg()
    cases: list[Literal[CASE_NAMES]] = list(CASE_NAMES)  # cases to run (names as in the report)


QUICK = {"sim.push_length": 300e-9, "sim.hold_s": 0.05, "sim.settle_s": 0.2, "sim.dt": 2e-5, "sim.claim_seeds": 2,
         "cases": ["pd_rough", "nn_rough", "nn_drift_uncompensated", "nn_drift_truth"]}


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


# ---------------------------------------------------------------- case set-up
def _substrate(cfg: Config, rough: bool, rng: np.random.Generator) -> Substrate:
    s = cfg.surface
    if not rough:
        return Substrate.flat()
    if s.kind == "sinusoid":
        return Substrate.sinusoid(amplitude=s.amplitude, wavenumber=s.wavenumber,
                                  direction=math.radians(s.direction_deg))
    if s.kind == "sinusoid_2d":
        return Substrate.sinusoid_2d(amplitude=s.amplitude, kx=s.wavenumber, ky=s.wavenumber)
    return Substrate.random_rough(rng, rms=s.rms, correlation_length=s.correlation_length)


def _estimate_heights(sub: Substrate, xy: np.ndarray, pixel: float) -> np.ndarray:
    """``z_sub_hat``: bilinear interpolation of the surface sampled on a pixel grid (a prior AFM image)."""
    if pixel <= 0:
        return sub.height(xy[:, 0], xy[:, 1])
    gx, gy = xy[:, 0] / pixel, xy[:, 1] / pixel
    ix, iy = np.floor(gx), np.floor(gy)
    fx, fy = gx - ix, gy - iy
    h = lambda a, b: sub.height(a * pixel, b * pixel)  # noqa: E731
    return ((1 - fx) * (1 - fy) * h(ix, iy) + fx * (1 - fy) * h(ix + 1, iy) + (1 - fx) * fy * h(ix, iy + 1)
            + fx * fy * h(ix + 1, iy + 1))


def _smooth(v: np.ndarray, w: int) -> np.ndarray:
    if w <= 1:
        return v
    k = np.ones(w) / w
    pad = np.pad(v, (w // 2, w - 1 - w // 2), mode="edge")
    return np.convolve(pad, k, mode="valid")


def plan(cfg: Config, params: PushingParams, sub: Substrate, n: int, dt: float,
         shift: np.ndarray | None = None, shift_rate: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Reference ``[s_d, s_d', s_d'']`` (n, 9) for a push from A = 0 along ``gamma``; drift shift optional.

    ``z_d = -z_sub_hat`` at the planned particle position (Sec. V, paper 3); ``s_d`` x-y shifted by the
    compensator's ``x_c, y_c`` (Sec. VI) when ``shift`` (n, 2) is given.
    """
    sc = cfg.sim
    t = np.arange(n) * dt
    u = params.direction
    T_push = sc.push_length / sc.speed
    dist_along = np.where(t < T_push, sc.speed * t, sc.push_length)
    vel = np.where(t < T_push, sc.speed, 0.0)
    xy_d = dist_along[:, None] * u[None, :]
    c0 = params.contact_distance(params.nominal_beta())
    planned_particle = xy_d + c0 * u[None, :]
    z_hat = _estimate_heights(sub, planned_particle, cfg.surface.estimate_pixel)
    # smooth the image-read height over one pixel transit before differentiating (piecewise-linear read)
    w = max(1, int(round(cfg.surface.estimate_pixel / (sc.speed * dt)))) if cfg.surface.estimate_pixel > 0 else 1
    z_d = -_smooth(z_hat, w)
    z_dot = np.gradient(z_d, dt)
    z_ddot = np.gradient(_smooth(z_dot, w), dt)
    ref = np.zeros((n, 9))
    ref[:, 0:2] = xy_d
    ref[:, 2] = z_d
    ref[:, 3:5] = vel[:, None] * u[None, :]
    ref[:, 5] = z_dot
    ref[:, 8] = z_ddot
    if shift is not None:
        ref[:, 0:2] += shift
        if shift_rate is not None:
            ref[:, 3:5] += shift_rate
    return {"t": t, "ref": ref, "xy_d": xy_d, "z_hat": z_hat, "goal": sc.push_length * u + c0 * u,
            "planned_particle": planned_particle}


def _image_times(cfg: Config) -> np.ndarray:
    """Imaging instants [s]: the reference image at ``-drift_age_s``, ..., the last one at ``t = 0``."""
    d = cfg.drift
    return d.image_interval_s * (np.arange(d.n_images) - (d.n_images - 1))


def _compensator(cfg: Config, rng: np.random.Generator, *, images: bool):
    """A :class:`DriftCompensator` from the drift at the imaging instants before the push.

    ``images=False``: the true drift plus Gaussian noise (std ``measurement_noise``);
    ``images=True``: simulated AFM scans of a drifting sample (:func:`nanoctl.drift.simulate.simulate_sequence`,
    1 nm pixels) measured by block phase correlation (:func:`nanoctl.drift.estimate.estimate_sequence`).
    Returns the compensator and the measured drift (K, 2) [m].
    """
    from nanoctl.drift.compensator import DriftCompensator

    d = cfg.drift
    v = np.array(d.velocity)
    t_img = _image_times(cfg)
    if images:
        from nanoctl.drift.estimate import estimate_sequence
        from nanoctl.drift.simulate import DriftModel, simulate_sequence

        seq = simulate_sequence(rng, n_frames=d.n_images, interval_s=d.image_interval_s, surface="particles",
                                drift=DriftModel(kind="constant", velocity=(float(v[1]), float(v[0]))),
                                shape=(d.image_size, d.image_size), pixel_size=(1e-9, 1e-9))
        res = estimate_sequence(seq.frames)
        if not np.all(res.valid):
            raise RuntimeError(f"pushing: drift estimation failed on frames {np.flatnonzero(~res.valid).tolist()}.")
        meas = res.drift[:, ::-1] * 1e-9  # (dy, dx) px -> (x, y) m
    else:
        meas = v[None, :] * (t_img - t_img[0])[:, None]
        meas[1:] += rng.normal(0.0, d.measurement_noise, size=meas[1:].shape)
    return DriftCompensator.from_samples(t_img, meas, interval_s=d.image_interval_s), meas


def case_spec(name: str) -> dict[str, Any]:
    """``controller``, ``rough``, ``drift`` ('none', 'uncompensated', 'truth', 'compensator') of a case."""
    if name not in CASE_NAMES:
        raise ConfigError(f"unknown pushing case {name!r}; known: {', '.join(CASE_NAMES)}.")
    ctrl, rest = name.split("_", 1)
    rule = None
    for suffix in ("decade", "fast"):
        if rest.endswith("_" + suffix):
            rest, rule = rest.removesuffix("_" + suffix), suffix
    rough = rest != "flat"
    drift = rest.removeprefix("drift_") if rest.startswith("drift") else "none"
    return {"controller": ctrl, "rough": rough, "drift": drift, "gain_rule": rule}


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
    sub = _substrate(cfg, spec["rough"], rng_s)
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
        comp, measured = _compensator(cfg, rng_m, images=spec["drift"] == "images")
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
            "drift_true_at_images": None if measured is None else v[None, :] * (_image_times(cfg) + cfg.drift.drift_age_s)[:, None]}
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
    return _metrics(cfg, name, params, pln, t_all, X, PP, OUT, TAU, NW, s_c, dt, spec)


def _metrics(cfg, name, params, pln, t, X, PP, OUT, TAU, NW, s_c, dt, spec) -> dict[str, Any]:
    sc = cfg.sim
    n = TAU.shape[0]
    ref = pln["ref"]
    ref_full = np.vstack([ref, ref[-1:]])
    e = X[:, :3] - ref_full[:, :3]
    e_xy = np.linalg.norm(e[:, :2], axis=1)
    zeta = OUT[:, 0]
    zeta_e = zeta - cfg.control.zeta_d
    T_push = sc.push_length / sc.speed
    during = t <= T_push + 1e-12
    mask = (t >= sc.settle_s) & during  # metrics over the push, after the settling window
    outside = np.flatnonzero((e_xy > sc.band_m) & during)
    last = int(np.flatnonzero(during)[-1])
    if outside.size == 0:
        conv = 0.0
    elif outside[-1] == last:
        conv = None
    else:
        conv = float(t[outside[-1] + 1])
    planned_particle = np.vstack([pln["planned_particle"], pln["planned_particle"][-1:]])
    part_err = np.linalg.norm(PP - planned_particle, axis=1)
    ev = detect_events(t[during], OUT[during, 3], OUT[during, 1], PP[during], pln["goal"], params=params)
    ev_all = detect_events(t, OUT[:, 3], OUT[:, 1], PP, pln["goal"], params=params)
    ev["contact_lost_after_settle"] = bool(np.any(OUT[mask, 3] > params.gap_tolerance))
    ev["reached_B"], ev["reached_B_time_s"] = ev_all["reached_B"], ev_all["reached_B_time_s"]
    rms = lambda a: float(np.sqrt(np.mean(a[mask] ** 2))) if mask.any() else None  # noqa: E731
    summary = {
        "controller": spec["controller"], "roughness": spec["rough"], "drift": spec["drift"],
        "tracking_rmse_m": rms(e_xy), "z_tracking_rmse_m": rms(e[:, 2]),
        "convergence_time_s": conv, "convergence_band_m": sc.band_m,
        "force_error_rmse": rms(zeta_e * params.contact.k_z), "force_error_unit": "N",
        "deflection_error_rmse_m": rms(zeta_e), "particle_path_error_rmse_m": rms(part_err),
        "contact_lost": ev["contact_lost"], "final_position_error_m": float(np.linalg.norm(PP[-1] - pln["goal"])),
        "events": ev, "h_set_m": params.h_set, "adhesion_N": params.adhesion,
        "max_abs_tau_m": float(np.max(np.abs(TAU))), "final_norm_W": float(NW[-1]),
        "dt_s": dt, "n_steps": n, "gain_rule": spec["gain_rule"], "learning_rate": spec["learning_rate"],
        "k_v_s": spec["k_v"], "drift_measured_m": spec["drift_measured"],
        "drift_true_at_images_m": spec["drift_true_at_images"],
        "max_tracking_error_after_settle_m": float(np.max(e_xy[mask])) if mask.any() else None,
    }
    series = {"t": t, "s": X[:, :3], "s_d": ref_full[:, :3], "zeta": zeta, "F_tp": OUT[:, 1], "gap": OUT[:, 3],
              "z_sub": OUT[:, 5], "particle": PP, "drift": s_c, "norm_W": NW, "e_xy": e_xy}
    return {"summary": summary, "series": series}


# ---------------------------------------------------------------- outputs
def _figure(out: Path, name: str, series: dict[str, np.ndarray], cfg: Config) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    t = series["t"]
    fig, ax = new_figure(5, 1, width=7.0, height=1.8)
    labels = ("x", "y", "z")
    for i in range(3):
        a = ax[i, 0]
        a.plot(t, series["s_d"][:, i] * 1e9, "--", color="k", lw=1, label="desired")
        a.plot(t, series["s"][:, i] * 1e9, "-", color="C0", lw=1, label="actual")
        a.set_ylabel(f"{labels[i]}_s [nm]")
    ax[0, 0].legend(loc="upper left", fontsize=7)  # explicit loc: "best" is slow on long series
    a = ax[3, 0]
    a.plot(t, series["zeta"] * 1e9, color="C1", lw=1, label="zeta_z")
    a.axhline(cfg.control.zeta_d * 1e9, ls="--", color="k", lw=1, label="zeta_d")
    a.set_ylabel("deflection [nm]")
    a.legend(loc="upper right", fontsize=7)
    a = ax[4, 0]
    a.semilogy(t, np.maximum(series["particle_error"], 1e-13) * 1e9, color="C2", lw=1)
    a.set_ylabel("particle path\nerror [nm]")
    a.set_xlabel("t [s]")
    ax[0, 0].set_title(name)
    f = f"{name}.png"
    save_figure(fig, out / f)
    return f


def _comparison_figure(out: Path, results: dict[str, dict[str, Any]]) -> str:
    from nanoctl.experiments.plotting import (
        legend_outside,
        line_style,
        new_figure,
        save_figure,
    )

    fig, ax = new_figure(2, 1, width=8.5, height=2.4)
    for i, (name, res) in enumerate(results.items()):  # distinct colour + dash for any number of cases
        s = res["series"]
        k = max(1, s["t"].size // 2000)  # decimate further for plotting
        st = {**line_style(i, len(results)), "lw": 0.9}
        ax[0, 0].semilogy(s["t"][::k], np.maximum(s["e_xy"][::k], 1e-13) * 1e9, label=name, **st)
        err = s["particle_error"]
        ax[1, 0].semilogy(s["t"][::k], np.maximum(err[::k], 1e-13) * 1e9, label=name, **st)
    ax[0, 0].set_ylabel("|e_xy| [nm]")
    ax[1, 0].set_ylabel("particle path error [nm]")
    ax[1, 0].set_xlabel("t [s]")
    legend_outside(ax[0, 0], fontsize=6)
    save_figure(fig, out / "comparison.png")
    return "comparison.png"


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the cases, write figures and decimated trajectories, return the summary with the claims."""
    out = Path(out)
    for c in cfg.cases:
        case_spec(c)
    results: dict[str, dict[str, Any]] = {}
    figures = []
    with progress.bar(len(cfg.cases), "pushing cases") as bar:
        for name in cfg.cases:
            res = run_case(cfg, name, seed=seed)
            s = res["series"]
            k = cfg.sim.record_every
            pp = plan_particle_path(cfg, res)
            res["goal_path"] = pp
            s["particle_error"] = np.linalg.norm(s["particle"] - pp, axis=1)
            dec = {key: (v[::k] if np.ndim(v) else v) for key, v in s.items()}
            res["series"], res["goal_path"] = dec, pp[::k]  # keep only the decimated series (memory)
            figures.append({"file": _figure(out, name, dec, cfg),
                            "caption": f"{name}: desired (dashed) vs actual stage x, y, z, the deflection, and the "
                                       "particle's distance from its planned path (sample frame)."})
            units = {"s": "m", "s_d": "m", "zeta": "m", "F_tp": "N", "gap": "m", "z_sub": "m", "particle": "m",
                     "drift": "m", "norm_W": "m", "e_xy": "m"}
            Trajectory(t=dec["t"], signals={kk: dec[kk] for kk in units}, units=units, seed=seed).to_netcdf(
                out / f"{name}.nc")
            results[name] = res
            progress.log(f"{name}: rmse {res['summary']['tracking_rmse_m']:.3g} m, "
                         f"final error {res['summary']['final_position_error_m']:.3g} m")
            bar.update(1)
    figures.append({"file": _comparison_figure(out, results),
                    "caption": "x-y tracking error and particle path error of every case."})
    cases = {n: r["summary"] for n, r in results.items()}
    spread = None
    if "nn_rough" in cases and cfg.sim.claim_seeds > 1:
        from nanoctl.experiments.executor import map_local

        spread = map_local(lambda k: {"seed": seed + k, **{key: run_case(cfg, "nn_rough", seed=seed + k)["summary"][key]
                                                           for key in ("convergence_time_s", "tracking_rmse_m",
                                                                       "max_tracking_error_after_settle_m")}},
                           range(cfg.sim.claim_seeds))  # seeds on local processes
    rows = [[n, s["tracking_rmse_m"], s["convergence_time_s"], s["force_error_rmse"], s["contact_lost"],
             s["final_position_error_m"], s["particle_path_error_rmse_m"]] for n, s in cases.items()]
    return {
        "cases": cases,
        "claims": _claims(cfg, cases, spread),
        "nn_rough_seeds": spread,
        "tables": [{"title": "Pushing cases (metrics after settle_s; band for convergence)",
                    "columns": ["case", "tracking_rmse_m", "convergence_time_s", "force_error_rmse [N]",
                                "contact_lost", "final_position_error_m", "particle_path_error_rmse_m"],
                    "rows": rows}],
        "figures": figures,
        "notes": _notes(cfg),
    }


def plan_particle_path(cfg: Config, res: dict[str, Any]) -> np.ndarray:
    """The planned particle centre at the recorded instants (sample frame)."""
    sc = cfg.sim
    t = res["series"]["t"]
    gamma = math.radians(sc.gamma_deg)
    u = np.array([math.cos(gamma), math.sin(gamma)])
    along = np.minimum(sc.speed * t, sc.push_length)
    goal = np.asarray(res["series"]["particle"][0])  # P0 = c0 u
    return goal[None, :] + along[:, None] * u[None, :]


def _claims(cfg: Config, cases: dict[str, dict[str, Any]],
            spread: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    band = cfg.sim.band_m
    out = []
    g = cases.get
    if spread:
        ts = [r["convergence_time_s"] for r in spread]
        n_ok = sum(t is not None and t < 0.4 for t in ts)
        out.append(claim(f"NN converges in less than 0.4 s with roughness, over {len(ts)} seeds (random V)",
                         "< 0.4 s", {"convergence_time_s": ts, "fraction_below_0.4s": n_ok / len(ts)},
                         bool(n_ok == len(ts)),
                         f"the band gains put the ramp lag at the {band:g} m band itself, so whether the error "
                         "stays inside it depends on the drawn V; the x-y rmse stays at "
                         f"{min(r['tracking_rmse_m'] for r in spread):.2g}-{max(r['tracking_rmse_m'] for r in spread):.2g} m"))
    if g("nn_rough"):
        c = g("nn_rough")
        t = c["convergence_time_s"]
        one = bool(t is not None and t < 0.4)
        many = None
        if spread:
            ts_ = [r["convergence_time_s"] for r in spread]
            many = sum(x is not None and x < 0.4 for x in ts_)
        margin = c.get("tracking_rmse_m")
        out.append(claim("NN controller: tracking errors converge in less than 0.4 s with roughness (Fig. 8)",
                         "< 0.4 s", t, one if many is None else bool(one and many == len(spread)),
                         f"first time after which the x-y error stays within {band:g} m until B "
                         f"(gains from the {c['gain_rule']} rule); "
                         + ("never converged" if t is None else f"converged at {t:.3g} s")
                         + (f"; x-y rmse {margin:.3g} m against the {band:g} m band" if margin is not None else "")
                         + ("" if many is None else f"; judged over seeds: {many} of {len(spread)} converge "
                            "in < 0.4 s (one seed alone does not decide a claim this close to its band)")))
    if g("nn_rough_decade"):
        c = g("nn_rough_decade")
        t = c["convergence_time_s"]
        out.append(claim("NN converges in < 0.4 s, with F = 0.1 of paper 4 and K_v one decade above Lambda",
                         "< 0.4 s", t, bool(t is not None and t < 0.4),
                         f"ramp lag v / (F |phi|^2 Lambda): x-y rmse {c['tracking_rmse_m']:.2g} m, "
                         + ("above" if c["tracking_rmse_m"] > band else "within") + f" the {band:g} m band; "
                         + ("never converged" if t is None else f"converged at {t:.3g} s")))
    for suffix, label in (("", "as designed (same K_v as the NN)"), ("_fast", "fast gains (r-loop pole 50 kHz)")):
        fl, ro = g("pd_flat" + suffix), g("pd_rough" + suffix)
        if fl:
            ok = fl["tracking_rmse_m"] <= band and not fl["events"]["contact_lost_after_settle"]
            out.append(claim(f"PD: satisfactory without roughness (Fig. 6), {label}", "satisfactory",
                             fl["tracking_rmse_m"], bool(ok),
                             f"x-y rmse after settling vs the {band:g} m band; the unmodelled friction load "
                             "f_ps cos(gamma)/k_stage is met only by the PD stiffness K_v Lambda"))
        if fl and ro:
            ratio = ro["tracking_rmse_m"] / fl["tracking_rmse_m"]
            out.append(claim(f"PD: fails with roughness (Fig. 7 vs 6), {label}", "fails with roughness",
                             {"rough_rmse_m": ro["tracking_rmse_m"], "flat_rmse_m": fl["tracking_rmse_m"],
                              "ratio": ratio}, bool(ratio > 2.0 or ro["events"]["contact_lost_after_settle"]),
                             "'fails' = rough rmse > 2x flat rmse, or contact lost; with z_d = -z_sub_hat and "
                             "the force loop the roughness barely changes the x-y loads in our model"))
    if g("pd_rough") and g("nn_rough"):
        p, nn_ = g("pd_rough"), g("nn_rough")
        out.append(claim("On the rough surface the NN outperforms the PD (Figs. 7-8)", "NN better",
                         {"pd_rmse_m": p["tracking_rmse_m"], "nn_rmse_m": nn_["tracking_rmse_m"]},
                         bool(nn_["tracking_rmse_m"] < 0.5 * p["tracking_rmse_m"]), "x-y rmse, same gains"))
        out.append(claim("NN: the force converges to the desired value and is not disturbed much by roughness",
                         "small force error", nn_["force_error_rmse"],
                         bool(nn_["force_error_rmse"] < 0.1 * cfg.control.zeta_d * cfg.plant.k_z),
                         "rmse of k_z zeta_e after settling below 10 % of the desired force k_z zeta_d"))
    if g("nn_drift_uncompensated"):
        c = g("nn_drift_uncompensated")
        ref = g("nn_rough")
        moved = c["final_position_error_m"] > 10 * max(ref["final_position_error_m"] if ref else 0.0, band)
        out.append(claim("Without drift compensation the particle moves away and contact is eventually lost (Fig. 9)",
                         "moves away; contact lost", {"final_position_error_m": c["final_position_error_m"],
                                                      "contact_lost": c["contact_lost"],
                                                      "contact_lost_time_s": c["events"]["contact_lost_time_s"]},
                         bool(moved and c["contact_lost"]),
                         f"drift {cfg.drift.velocity} m/s accumulated over {cfg.drift.drift_age_s:g} s since the "
                         "reference image; 'moves away' = final error > 10x the no-drift case (or the band)"))
    for k in ("nn_drift_truth", "nn_drift_compensator", "nn_drift_images"):
        if g(k) and g("nn_rough"):
            c, r0 = g(k), g("nn_rough")
            ok = (c["final_position_error_m"] <= max(2 * r0["final_position_error_m"], band)
                  and not c["events"]["contact_lost_after_settle"])
            out.append(claim(f"With compensation ({k.split('_')[-1]}) pushing proceeds as if drift did not exist",
                             "as without drift", {"final_position_error_m": c["final_position_error_m"],
                                                  "no_drift_final_error_m": r0["final_position_error_m"],
                                                  "contact_lost_at_start": c["contact_lost"]},
                             bool(ok), "final particle error within 2x the no-drift case or the band, and contact "
                             "kept after the settling window"))
    return out


def _notes(cfg: Config) -> list[str]:
    return [
        "Forces enter the stage equation divided by k_stage; k_stage = 1 N/m is Eq. (4.7) as printed "
        f"(this run: {cfg.plant.k_stage} N/m). A real piezo stage is 1e4-1e6 N/m stiff.",
        "Paper 3 gives no stage, gain or material values: stage and NN values from paper 4, Table 1; "
        "materials from the literature (nanoctl.physics.contact); gains by a stated pole rule.",
        "nn_drift_images: the drift is measured from simulated AFM scans (nanoctl.drift.simulate, a particle "
        "sample, 1 nm pixels) by block phase correlation (nanoctl.drift.estimate) and fed to the DriftCompensator; "
        "the scanned sample is the drift module's, not the pushing substrate.",
        f"Convergence band {cfg.sim.band_m:g} m; metrics after {cfg.sim.settle_s:g} s.",
    ]
