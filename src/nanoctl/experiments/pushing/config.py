"""Configuration of the ``pushing`` experiment (paper 3): the pydantic ``Config`` with the paper's set-up and ``QUICK``.

One job: the validated settings. Where a value comes from is said at the field; departures carry a
``# Deviation:`` comment.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from nanoctl.config import StrictModel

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
