"""Internal adapter: the one place where the environments reach the plants' one-sample maps.

Every Gymnasium environment of :mod:`nanoctl.envs` advances its plant through these functions and
nothing else, so that a change of the simulator or of the plant parameter representation is
followed here once. Each function is a thin call of the package's own kernel (no second copy of any
equation):

- :func:`pendulum_step`: Eq. (55), paper 5, under zero-order hold with RK4 (:func:`nanoctl.sim.integrators.rk4_zoh`);
- :func:`two_link_step`, :func:`two_link_gravity`: Eq. (56), paper 5, likewise;
- :func:`pickup_step`, :func:`pickup_gap`, :func:`pickup_gap_rate`: Eqs. (4.1)-(4.3), paper 1
  (:func:`nanoctl.plants.pickup.step_plant`);
- :func:`pushing_step`: one sample of the paper-3 pushing plant (:func:`nanoctl.plants.pushing.pushing_step_k`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "pendulum_params",
    "pendulum_step",
    "pickup_gap",
    "pickup_gap_rate",
    "pickup_params",
    "pickup_step",
    "pushing_params_vector",
    "pushing_step",
    "two_link_gravity",
    "two_link_params",
    "two_link_step",
]


def pendulum_params(m: float, l: float):
    """The pendulum's kernel parameters (a record read by name) for mass ``m`` [kg] and length ``l`` [m]."""
    from nanoctl.plants.pendulum import PendulumParams

    return PendulumParams(m=m, l=l).as_array()


def pendulum_step(x: np.ndarray, F: np.ndarray, p, t: float, dt: float, substeps: int) -> np.ndarray:
    """``x(k+1)`` of the pendulum with the torque ``F`` [N m] held over ``dt`` [s] (RK4, ``substeps``)."""
    from nanoctl.plants.pendulum import pendulum_dynamics
    from nanoctl.sim.integrators import rk4_zoh

    return rk4_zoh(pendulum_dynamics, t, x, F, p, dt, substeps)


def two_link_params():
    """The arm's kernel parameters, a record read by name (Table 2, paper 5, as the ``two_link`` experiment uses it)."""
    from nanoctl.plants.two_link import TwoLinkParams

    return TwoLinkParams().as_array()


def two_link_step(x: np.ndarray, tau: np.ndarray, p, t: float, dt: float, substeps: int) -> np.ndarray:
    """``x(k+1)`` of the two-link arm with the joint torques ``tau`` [N m] held over ``dt`` [s]."""
    from nanoctl.plants.two_link import two_link_dynamics
    from nanoctl.sim.integrators import rk4_zoh

    return rk4_zoh(two_link_dynamics, t, x, tau, p, dt, substeps)


def two_link_gravity(q: np.ndarray, p) -> np.ndarray:
    """Gravity torque ``G(q)`` of Eq. (56), paper 5 [N m]."""
    from nanoctl.plants.two_link import two_link_gravity as G

    return G(np.ascontiguousarray(q, dtype=float), p)


def pickup_params(cfg):
    """``(PickupParams, kernel vector)`` of a ``pickup`` experiment configuration."""
    from nanoctl.experiments.pickup import plant_params

    P = plant_params(cfg)
    return P, P.as_array()


def pickup_step(x: np.ndarray, u: np.ndarray, p, h: float) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step ``h`` [s] of the pick-up with ``u = [F_ext, w_p, w_b]`` [N]; returns ``(x, [N_bp, N_bs])``."""
    from nanoctl.plants.pickup import step_plant

    return step_plant(x, u, p, h, 1)


def pickup_gap(x: np.ndarray, p) -> float:
    """Probe-ball gap ``D_2`` [m], Eq. (4.3), paper 1."""
    from nanoctl.plants.pickup import gap

    return float(gap(x, p))


def pickup_gap_rate(x: np.ndarray, p) -> float:
    """``D_2_dot`` [m/s], Eq. (5.2), paper 1."""
    from nanoctl.plants.pickup import gap_rate

    return float(gap_rate(x, p))


def pushing_params_vector(params):
    """The pushing plant's kernel record (:class:`~nanoctl.plants.pushing.PushingLoad`) of a
    :class:`~nanoctl.plants.pushing.PushingParams`."""
    return params.as_array()


def pushing_step(x, P, u, q, dt, substeps, modes, sc):
    """One sample of the pushing plant: returns ``(x, P, out, d)`` (:func:`nanoctl.plants.pushing.pushing_step_k`)."""
    from nanoctl.plants.pushing import pushing_step_k

    return pushing_step_k(x, P, u, q, dt, substeps, modes, sc)

