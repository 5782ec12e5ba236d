"""The named gains of the pick-up controllers of paper 1, read by name in their compiled steps.

One record type, :class:`PickupGains`, for all four controllers (PD, robust, adaptive critic, our adaptive
NN): a ``head`` every controller reads (the filtered error (5.8) and ``F_ext = m_p v`` (5.13), paper 1) and
one section per controller. Each controller's ``Config.gains()`` fills its own section and leaves the others
at their (unused) defaults. The same record type for all four is what lets the pick-up closed loop
(:mod:`nanoctl.experiments.pickup`) switch between the controllers inside one compiled function instead of
compiling one loop per controller (its cold start); numba types a NamedTuple by its fields, so every field
keeps one type here (``float``, ``int``, ``bool``, a float64 array), whichever controller made the record.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["HeadGains", "RobustGains", "CriticGains", "AdaptiveGains", "PickupGains", "pickup_gains"]


class HeadGains(NamedTuple):
    """What every pick-up controller reads: sample time and the filtered error of Sec. V.A, paper 1."""

    dt: float  # [s] control sample time
    Lambda: float  # [1/s], Eq. (5.8), paper 1
    kv: float  # [1/s]
    R_b: float  # [m] ball radius, Eq. (4.3), paper 1
    theta: float  # [rad] probe tilt, Eq. (4.3), paper 1
    m_p: float  # [kg] probe mass, Eq. (5.13), paper 1


class RobustGains(NamedTuple):
    """The robust saturated controller, Sec. V.B, paper 1 (:mod:`nanoctl.control.pickup_robust`)."""

    m_b: float = 0.0  # [kg]
    A_bs: float = 0.0  # [J] Hamaker constant ball-substrate of F_hat
    A_bp: float = 0.0  # [J] Hamaker constant ball-probe of F_hat
    v_max: float = 0.0  # [m/s^2] actuator bound, Eq. (5.20), paper 1
    beta: float = 0.0  # [m/s], Eq. (5.24), paper 1
    bound_ratio: float = 0.0  # [-] F_M / |F_hat|
    fhat_form: int = 0  # index into pickup_robust.FHAT_FORMS
    v1_sign: float = 1.0  # +1 as the proof, -1 as printed (pickup_robust.V1_SIGNS)
    saturation_test: int = 0  # index into pickup_robust.SATURATION_TESTS


_NO_OBSERVER = np.zeros(10)


class CriticGains(NamedTuple):
    """The adaptive critic, Sec. V.C-D, paper 1 (:mod:`nanoctl.control.pickup_critic`)."""

    k1: float = 0.0  # [-], Eq. (5.41), paper 1
    action_rate: float = 0.0  # [-] rate of (5.41)
    critic_rate: float = 0.0  # [-] rate of (5.42)
    input_scale: float = 1.0  # [m] X / input_scale feeds the NN
    n_action: int = 1
    n_critic: int = 1
    output_feedback: bool = False  # the high-gain observer (5.57) of Sec. V.D
    observer: np.ndarray = _NO_OBSERVER  # (10,) HighGainObserver.as_array()


class AdaptiveGains(NamedTuple):
    """Our e-modification adaptive NN controller (:mod:`nanoctl.control.pickup_adaptive`)."""

    learning_rate: float = 0.0  # Gamma [1/s per (m/s)]
    e_modification: float = 0.0  # kappa [s/m]
    input_scale: float = 1.0  # [m]
    n_hidden: int = 1
    v_max: float = 0.0  # [m/s^2]


class PickupGains(NamedTuple):
    """The gains of one pick-up controller: the shared head and its own section (the others unused)."""

    head: HeadGains
    robust: RobustGains
    critic: CriticGains
    adaptive: AdaptiveGains


def pickup_gains(config, *, robust: RobustGains | None = None, critic: CriticGains | None = None,
                 adaptive: AdaptiveGains | None = None) -> PickupGains:
    """The record of ``config`` (its head fields) with the one section it fills."""
    head = HeadGains(dt=float(config.sample_time), Lambda=float(config.Lambda), kv=float(config.kv),
                     R_b=float(config.R_b), theta=float(config.theta), m_p=float(config.m_p))
    return PickupGains(head=head, robust=robust or RobustGains(), critic=critic or CriticGains(),
                       adaptive=adaptive or AdaptiveGains())
