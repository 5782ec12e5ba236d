"""Configuration of the ``pickup`` experiment (paper 1): the pydantic ``Config`` with the paper's set-up, ``QUICK``,
Table 1's costs, the cost units and the ``nanoctl simulate`` configuration.

One job: the validated settings. Where a value comes from is said at the field; departures carry a
``# Deviation:`` comment.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from nanoctl.config import StrictModel
from nanoctl.physics.adhesion import AdhesionEnvironment

NAME = "pickup"
PAPER_TABLE1 = {"pd": 539.45, "robust": 231.63, "critic": 168.75}
COST_UNITS = {
    "si": "e [m], v = F_ext/m_p [m/s^2], t [s]",
    "si_force": "e [m], u = F_ext [N], t [s]",
    "mm_ms_newton": "e [mm], u = F_ext [N], t [ms]",
}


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


class SimulateConfig(Config):
    """``nanoctl simulate`` input: the experiment configuration plus the controller to run."""

    controller: Literal["pd", "robust", "critic", "critic_hgo", "adaptive"] = "robust"
