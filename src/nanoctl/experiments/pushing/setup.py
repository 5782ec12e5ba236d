"""Set-up of one ``pushing`` case: the case name parsed, the substrate, the drift compensator and the reference.

One job: build what a case runs on, from the configuration. The plant and the NN force controller come from
the set-up shared with ``pushing_rl`` (:mod:`nanoctl.experiments._pushing_setup`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nanoctl.errors import ConfigError
from nanoctl.experiments.pushing.config import CASE_NAMES, Config
from nanoctl.plants.pushing import PushingParams
from nanoctl.plants.substrate import Substrate


# ---------------------------------------------------------------- case set-up
def substrate(cfg: Config, rough: bool, rng: np.random.Generator) -> Substrate:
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


def image_times(cfg: Config) -> np.ndarray:
    """Imaging instants [s]: the reference image at ``-drift_age_s``, ..., the last one at ``t = 0``."""
    d = cfg.drift
    return d.image_interval_s * (np.arange(d.n_images) - (d.n_images - 1))


def compensator(cfg: Config, rng: np.random.Generator, *, images: bool):
    """A :class:`DriftCompensator` from the drift at the imaging instants before the push.

    ``images=False``: the true drift plus Gaussian noise (std ``measurement_noise``);
    ``images=True``: simulated AFM scans of a drifting sample (:func:`nanoctl.drift.simulate.simulate_sequence`,
    1 nm pixels) measured by block phase correlation (:func:`nanoctl.drift.estimate.estimate_sequence`).
    Returns the compensator and the measured drift (K, 2) [m].
    """
    from nanoctl.drift.compensator import DriftCompensator

    d = cfg.drift
    v = np.array(d.velocity)
    t_img = image_times(cfg)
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
