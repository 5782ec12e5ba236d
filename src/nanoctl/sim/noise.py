"""Disturbances and measurement noise as objects of their own.

Each noise is a frozen record with ``sample(rng, n_steps, dim, dt)`` returning
an array ``(n_steps, dim)`` drawn once before a run, so compiled loops consume
a fixed sequence and the same seed replays the same run.

- :class:`GaussianNoise`: zero-mean, variance ``variance`` (paper 1, Sec. VI:
  variance 1e-9 N^2 on (4.1)-(4.2)).
- :class:`UniformNoise`: bounded uniform on ``[-bound, bound]`` (paper 5,
  Sec. V.A: [-0.02, 0.02], d_m = 0.02).
- :class:`DualToneNoise`: ``amplitude (sin t + 0.5 sin 3.33 t)``, the
  measurement noise of paper 1, Sec. VI (rho, amplitude 1e-6 m).
- :class:`NoNoise`: zeros.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["NoNoise", "GaussianNoise", "UniformNoise", "DualToneNoise", "make_noise"]


@dataclass(frozen=True, slots=True, kw_only=True)
class NoNoise:
    """No disturbance."""

    def sample(self, rng: np.random.Generator, n_steps: int, dim: int, dt: float) -> NDArray[np.float64]:
        """Zeros of shape ``(n_steps, dim)``."""
        return np.zeros((n_steps, dim))


@dataclass(frozen=True, slots=True, kw_only=True)
class GaussianNoise:
    """Zero-mean Gaussian noise of the given variance, independent per step and channel."""

    variance: float  # [unit^2]

    def __post_init__(self) -> None:
        if not self.variance >= 0:
            raise InputError(f"GaussianNoise: `variance` must be >= 0, got {self.variance}.")

    def sample(self, rng: np.random.Generator, n_steps: int, dim: int, dt: float) -> NDArray[np.float64]:
        """Draw ``(n_steps, dim)`` samples."""
        return rng.normal(0.0, np.sqrt(self.variance), size=(n_steps, dim))


@dataclass(frozen=True, slots=True, kw_only=True)
class UniformNoise:
    """Bounded uniform noise on ``[-bound, bound]``, independent per step and channel."""

    bound: float  # [unit]

    def __post_init__(self) -> None:
        if not self.bound >= 0:
            raise InputError(f"UniformNoise: `bound` must be >= 0, got {self.bound}.")

    def sample(self, rng: np.random.Generator, n_steps: int, dim: int, dt: float) -> NDArray[np.float64]:
        """Draw ``(n_steps, dim)`` samples."""
        return rng.uniform(-self.bound, self.bound, size=(n_steps, dim))


@dataclass(frozen=True, slots=True, kw_only=True)
class DualToneNoise:
    """Deterministic dual-tone noise ``amplitude (sin w1 t + ratio sin w2 t)``; Sec. VI, paper 1."""

    amplitude: float = 1e-6  # [m], Sec. VI, paper 1
    w1: float = 1.0  # [rad/s], Sec. VI, paper 1
    w2: float = 3.33  # [rad/s], Sec. VI, paper 1
    ratio: float = 0.5  # [-], Sec. VI, paper 1

    def sample(self, rng: np.random.Generator, n_steps: int, dim: int, dt: float) -> NDArray[np.float64]:
        """Evaluate at ``t = k dt``, the same on every channel (the paper adds it to both outputs)."""
        t = np.arange(n_steps) * dt
        v = self.amplitude * (np.sin(self.w1 * t) + self.ratio * np.sin(self.w2 * t))
        return np.repeat(v[:, None], dim, axis=1)


def make_noise(kind: str, level: float) -> NoNoise | GaussianNoise | UniformNoise:
    """Build a noise from a config pair: ``kind`` in {none, gaussian, uniform}, ``level`` variance or bound."""
    if kind == "none":
        return NoNoise()
    if kind == "gaussian":
        return GaussianNoise(variance=level)
    if kind == "uniform":
        return UniformNoise(bound=level)
    raise InputError(f"noise kind must be one of none, gaussian, uniform; got {kind!r}.")
