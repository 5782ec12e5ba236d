"""The pendulum of the swing-up and balancing task, Eq. (55), paper 5.

``d omega/dt = 3/(4 m l^2) (F + m g l sin theta)``, ``d theta/dt = omega``;
``theta = 0`` is upright (unstable), ``theta = pi`` hangs down. State
``x = [theta, omega]`` [rad, rad/s], input ``u = [F]`` [N m] (a torque: the
paper calls it F).

Symbols: m mass [kg], l length [m], g gravity [m/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.plants.base import Plant, register_in_place

__all__ = ["PendulumParams", "PendulumKernelParams", "pendulum_dynamics", "pendulum_dynamics_into", "make_pendulum", "wrap_angle"]


class PendulumKernelParams(NamedTuple):
    """The parameters the kernels read by name (:meth:`PendulumParams.as_array`); SI units."""

    m: float  # mass [kg]
    l: float  # length [m]
    g: float  # gravity [m/s^2]


@dataclass(frozen=True, slots=True, kw_only=True)
class PendulumParams:
    """Pendulum parameters."""

    m: float = 1.0 / 3.0  # [kg], Sec. V.A, paper 5
    l: float = 1.5  # [m], Sec. V.A, paper 5
    g: float = 9.8  # [m/s^2], standard gravity as in Eq. (56), paper 5

    def __post_init__(self) -> None:
        for name in ("m", "l", "g"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"PendulumParams: `{name}` must be > 0, got {getattr(self, name)}.")

    def as_array(self) -> PendulumKernelParams:
        """The parameters ``p`` of the kernels, read by name (``p.m``); ``np.asarray(p)`` is ``[m, l, g]``."""
        return PendulumKernelParams(m=float(self.m), l=float(self.l), g=float(self.g))

    @property
    def input_gain(self) -> float:
        """``3 / (4 m l^2)`` [1/(kg m^2)], the factor multiplying F in Eq. (55), paper 5."""
        return 3.0 / (4.0 * self.m * self.l**2)


@kernel(inline=True)
def pendulum_dynamics_into(t, x, u, p, dx):
    """In-place form of :func:`pendulum_dynamics`: writes dx/dt of Eq. (55), paper 5, into ``dx``."""
    m, l, g = p.m, p.l, p.g
    dx[0] = x[1]
    dx[1] = 3.0 / (4.0 * m * l * l) * (u[0] + m * g * l * np.sin(x[0]))  # Eq. (55), paper 5


@kernel(inline=True)
def pendulum_dynamics(t, x, u, p):
    """Eq. (55), paper 5: ``[d theta, d omega] = [omega, 3/(4 m l^2) (F + m g l sin theta)]``."""
    out = np.empty(2)
    pendulum_dynamics_into(t, x, u, p, out)
    return out


register_in_place(pendulum_dynamics, pendulum_dynamics_into)


@kernel
def wrap_angle(a):
    """Wrap an angle to ``[-pi, pi)``."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def make_pendulum(params: PendulumParams | None = None) -> Plant:
    """The pendulum as a :class:`Plant`."""
    return Plant(name="pendulum", params=params or PendulumParams(), dynamics=pendulum_dynamics,
                 state_names=("theta", "omega"), state_units=("rad", "rad/s"),
                 input_names=("F",), input_units=("N m",))
