"""Configuration of the ``pushing_rl`` experiment (paper 4): the pydantic ``Config`` with Table 1 and Sec. VI, ``QUICK``,
the working variant of the online controller and the ablation list.

One job: the validated settings. Where a value comes from is said at the field; departures carry a
``# Deviation:`` comment.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from nanoctl.config import StrictModel

NAME = "pushing_rl"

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
