"""The two-link planar robot arm, Eq. (56), paper 5 (Lewis, Jagannathan & Yesildirek [5]).

``M(q) q'' + V(q, q') + G(q) = tau`` with point masses at the distal ends:

    M = [[a + b + 2 h cos q2, b + h cos q2], [b + h cos q2, b]]
    V = [-h (2 q1' q2' + q2'^2) sin q2, h q1'^2 sin q2]
    G = [a e1 cos q1 + h e1 cos(q1 + q2), h e1 cos(q1 + q2)]

``a = (m1 + m2) a1^2``, ``b = m2 a2^2``, ``h = m2 a1 a2``, ``e1 = g / a1``
(the paper's alpha, beta, eta). ``q = 0`` is the arm stretched horizontally, so
holding it there needs the torque ``G(0)``. State ``x = [q1, q2, q1', q2']``
[rad, rad, rad/s, rad/s], input ``tau`` [N m].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.plants.base import Plant

__all__ = ["TwoLinkParams", "TwoLinkKernelParams", "two_link_dynamics", "two_link_gravity", "two_link_gravity_of_state", "two_link_mass",
           "make_two_link"]


class TwoLinkKernelParams(NamedTuple):
    """The parameters the kernels read by name (:meth:`TwoLinkParams.as_array`); SI units."""

    m1: float  # mass of link 1 [kg]
    m2: float  # mass of link 2 [kg]
    a1: float  # length of link 1 [m]
    a2: float  # length of link 2 [m]
    g: float  # gravity [m/s^2]


@dataclass(frozen=True, slots=True, kw_only=True)
class TwoLinkParams:
    """Two-link arm parameters, Table 2, paper 5."""

    m1: float = 0.8  # [kg], Table 2, paper 5
    m2: float = 2.3  # [kg], Table 2, paper 5
    a1: float = 1.0  # [m], Table 2, paper 5
    a2: float = 1.0  # [m], Table 2, paper 5
    g: float = 9.8  # [m/s^2], Sec. V.B, paper 5

    def __post_init__(self) -> None:
        for name in ("m1", "m2", "a1", "a2", "g"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"TwoLinkParams: `{name}` must be > 0, got {getattr(self, name)}.")

    def as_array(self) -> TwoLinkKernelParams:
        """The parameters ``p`` of the kernels, read by name (``p.m1``); ``np.asarray(p)`` is
        ``[m1, m2, a1, a2, g]``."""
        return TwoLinkKernelParams(m1=float(self.m1), m2=float(self.m2), a1=float(self.a1), a2=float(self.a2),
                                   g=float(self.g))


@kernel
def two_link_mass(q, p):
    """Inertia matrix ``M(q)`` of Eq. (56), paper 5."""
    m1, m2, a1, a2 = p.m1, p.m2, p.a1, p.a2
    al = (m1 + m2) * a1 * a1
    be = m2 * a2 * a2
    et = m2 * a1 * a2
    c2 = np.cos(q[1])
    M = np.empty((2, 2))
    M[0, 0] = al + be + 2.0 * et * c2
    M[0, 1] = be + et * c2
    M[1, 0] = be + et * c2
    M[1, 1] = be
    return M


@kernel
def two_link_gravity(q, p):
    """Gravity torque ``G(q)`` of Eq. (56), paper 5 [N m]."""
    m1, m2, a1, a2, g = p.m1, p.m2, p.a1, p.a2, p.g
    al = (m1 + m2) * a1 * a1
    et = m2 * a1 * a2
    e1 = g / a1
    G = np.empty(2)
    G[0] = al * e1 * np.cos(q[0]) + et * e1 * np.cos(q[0] + q[1])
    G[1] = et * e1 * np.cos(q[0] + q[1])
    return G


@kernel
def two_link_dynamics(t, x, u, p):
    """Eq. (56), paper 5 solved for ``q''``: ``q'' = M^{-1} (tau - V - G)``."""
    m2, a1, a2 = p.m2, p.a1, p.a2
    et = m2 * a1 * a2
    q = x[0:2]
    dq1, dq2 = x[2], x[3]
    s2 = np.sin(x[1])
    M = two_link_mass(q, p)
    G = two_link_gravity(q, p)
    v1 = -et * (2.0 * dq1 * dq2 + dq2 * dq2) * s2  # Eq. (56), paper 5: Coriolis/centripetal
    v2 = et * dq1 * dq1 * s2
    r1 = u[0] - v1 - G[0]
    r2 = u[1] - v2 - G[1]
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    out = np.empty(4)
    out[0] = dq1
    out[1] = dq2
    out[2] = (M[1, 1] * r1 - M[0, 1] * r2) / det
    out[3] = (-M[1, 0] * r1 + M[0, 0] * r2) / det
    return out


def make_two_link(params: TwoLinkParams | None = None) -> Plant:
    """The two-link arm as a :class:`Plant`."""
    return Plant(name="two_link", params=params or TwoLinkParams(), dynamics=two_link_dynamics,
                 state_names=("q1", "q2", "dq1", "dq2"), state_units=("rad", "rad", "rad/s", "rad/s"),
                 input_names=("tau1", "tau2"), input_units=("N m", "N m"))


@kernel
def two_link_gravity_of_state(x, p):
    """``G(q)`` for the full state ``x = [q, q']`` (the u_ref of the optimum's cost beyond gravity)."""
    return two_link_gravity(x[0:2], p)
