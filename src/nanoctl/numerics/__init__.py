"""Numerical building blocks below the controllers: fixed-step integrators and ZOH discretisation.

Layering: numerics -> physics -> plants -> nn -> control/observers -> sim -> experiments -> cli.
Nothing here imports a plant, a controller or the simulator.
"""

from nanoctl.numerics.discretize import zoh
from nanoctl.numerics.integrators import rk4_step, rk4_step_into, rk4_zoh, rk4_zoh_into

__all__ = ["zoh", "rk4_step", "rk4_step_into", "rk4_zoh", "rk4_zoh_into"]
