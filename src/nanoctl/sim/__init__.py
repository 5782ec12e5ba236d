"""Closed-loop simulation: integrators, ZOH discretisation, noise, saturation, costs, trajectories."""

from nanoctl.sim.cost import discounted_cost, immediate_cost, integral_quadratic_cost
from nanoctl.numerics.discretize import zoh
from nanoctl.numerics.integrators import rk4_step, rk4_zoh
from nanoctl.sim.noise import DualToneNoise, GaussianNoise, NoNoise, UniformNoise, make_noise
from nanoctl.sim.saturation import Saturation, saturate
from nanoctl.sim.trajectory import Trajectory, first_nonfinite, truncate_at_divergence

__all__ = [
    "discounted_cost", "immediate_cost", "integral_quadratic_cost", "zoh", "rk4_step", "rk4_zoh",
    "DualToneNoise", "GaussianNoise", "NoNoise", "UniformNoise", "make_noise", "Saturation", "saturate",
    "Trajectory", "first_nonfinite", "truncate_at_divergence",
]
