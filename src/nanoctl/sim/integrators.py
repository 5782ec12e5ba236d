"""Re-export of :mod:`nanoctl.numerics.integrators` (the integrators live in the numerics layer)."""

from nanoctl.numerics.integrators import rk4_step, rk4_step_into, rk4_zoh, rk4_zoh_into

__all__ = ["rk4_step", "rk4_step_into", "rk4_zoh", "rk4_zoh_into"]
