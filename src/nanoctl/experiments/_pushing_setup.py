"""The set-up the two pushing experiments share: the AFM pushing plant and the paper-3 NN force controller.

One job: build, from each experiment's own configuration values, the pieces that ``pushing`` (paper 3) and
``pushing_rl`` (paper 4, whose "traditional NN" is the paper-3 controller) both run:

- :func:`pushing_plant`: the stage (4.9), the contact (4.1)-(4.8) and the pushing direction, paper 3
  (:func:`nanoctl.plants.pushing.make_pushing_params`);
- :func:`nn_force_setup`: the NN force controller (5.13)/(5.15), paper 3, its weights drawn, and with
  ``band`` the learning rate and ``K_v`` of the ramp-lag rule (:func:`nanoctl.control.nn_force.band_gains`)
  at the feature power of the start point.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from nanoctl.control.nn_force import NNForceConfig, NNForceState, band_gains
from nanoctl.control.nn_force import init as nn_init
from nanoctl.physics.contact import ContactParams
from nanoctl.plants.piezo_stage import PiezoStageParams
from nanoctl.plants.pushing import PushingParams, make_pushing_params
from nanoctl.plants.substrate import Substrate

__all__ = ["pushing_plant", "nn_force_setup"]


def pushing_plant(*, sub: Substrate, gamma: float, k_stage: float, k_z: float, mu_ps: float, mu_tp: float,
                  alpha_deg: float, nominal_deflection: float, gap_tolerance: float, damage_force: float = 1e-7,
                  electrostatic: bool = False, radius_particle: float | None = None) -> PushingParams:
    """Pushing-plant parameters on the substrate ``sub`` along ``gamma`` [rad, from x]; ``None`` keeps a default."""
    contact = ContactParams(mu_ps=mu_ps, mu_tp=mu_tp, alpha=math.radians(alpha_deg), k_z=k_z, electrostatic=electrostatic,
                            **({} if radius_particle is None else {"radius_particle": radius_particle}))
    return make_pushing_params(stage=PiezoStageParams(k_stage=k_stage), contact=contact, gamma=gamma,
                               roughness=sub.peak_to_peak, nominal_deflection=nominal_deflection,
                               damage_force=damage_force, gap_tolerance=gap_tolerance)


def nn_force_setup(params: PushingParams, rng: np.random.Generator, *, dt: float, lam: float, kv_ratio: float,
                   k_f: float, zeta_d: float, learning_rate: float, n_hidden: int, input_scale,
                   band: float | None = None, speed: float | None = None,
                   start: np.ndarray | None = None) -> tuple[NNForceConfig, NNForceState]:
    """The NN force controller of paper 3 on ``params``' stage and its initial state (``V`` drawn from ``rng``).

    ``lam`` [1/s] is Lambda on all three axes, ``k_f`` the z force-loop gain. With ``band`` [m] the gains come
    from :func:`~nanoctl.control.nn_force.band_gains` for the push ``speed`` [m/s], at the feature power
    ``|phi(start)|^2`` of the start point ``start`` (3,) [m] with the drawn ``V`` (band_gains Notes).
    """
    stage = params.stage
    ncfg = NNForceConfig(dt=dt, omega=stage.omega, quality=stage.quality, lam=(lam,) * 3, kv_ratio=kv_ratio,
                         k_f=(0.0, 0.0, k_f), zeta_d=zeta_d, learning_rate=learning_rate, n_hidden=n_hidden,
                         input_scale=tuple(input_scale))
    state = nn_init(ncfg, rng)
    if band is not None:
        # hidden layer phi(V^T [x; 1]), Eq. (5.13), paper 3 / Eq. (2.1), paper 1, in NumPy's summation order
        # (nn.approximator.hidden adds the bias first: the last bits differ, and with them the band gains)
        phi0 = np.tanh(start / np.array(ncfg.input_scale) @ state.V[:-1] + state.V[-1])
        F, kv = band_gains(omega=stage.omega, lam=lam, n_hidden=n_hidden, v_scale=1.0, speed=speed, band=band,
                           feature_power=float(phi0 @ phi0))
        ncfg = replace(ncfg, learning_rate=F, k_v_explicit=kv)
    return ncfg, state
