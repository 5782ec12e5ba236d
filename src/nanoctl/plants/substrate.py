"""Substrate topography ``z_sub(x, y)`` under the pushed particle (Sec. IV.C and VII, paper 3).

One job: the surface height as a sum of sinusoidal modes,

    z_sub(x, y) = sum_i a_i sin(kx_i x + ky_i y + phase_i),

which covers the three shapes the experiments use:

- :meth:`Substrate.flat`: no roughness (Fig. 6, paper 3);
- :meth:`Substrate.sinusoid`: "a sinusoid function with the amplitude of 1nm"
  (Sec. VII, paper 3) along one direction;
- :meth:`Substrate.sinusoid_2d`: ``z_sub = sin(0.1 x + 0.1 y)`` nm (x, y in nm), Sec. VI, paper 4;
- :meth:`Substrate.random_rough`: a random rough surface with a Gaussian
  spectrum of given RMS height and correlation length (a random-phase sum of
  modes; our extension).

The controller's estimate ``z_sub_hat`` (Sec. V, paper 3: from a prior AFM
image with about 1 nm resolution) is the same surface read at the nearest
pixel of a grid of spacing ``pixel`` (:func:`surface_estimate_k`).

Symbols: ``a`` amplitude [m], ``kx, ky`` wavenumbers [rad/m], ``phase`` [rad],
``b`` peak-to-peak height [m].

Notes
-----
Paper 3 gives the amplitude (1 nm) but not the wavelength of its sinusoid; we
take the wavenumber 0.1 rad/nm of paper 4, Sec. VI (wavelength 62.8 nm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError

__all__ = ["Substrate", "surface_height_k", "surface_estimate_k"]


@kernel
def surface_height_k(modes, x, y):
    """``sum_i a_i sin(kx_i x + ky_i y + phase_i)`` [m]; ``modes`` rows ``(a, kx, ky, phase)``."""
    z = 0.0
    for i in range(modes.shape[0]):
        z += modes[i, 0] * math.sin(modes[i, 1] * x + modes[i, 2] * y + modes[i, 3])
    return z


@kernel
def surface_estimate_k(modes, x, y, pixel):
    """``z_sub`` read at the nearest pixel centre of a grid of spacing ``pixel`` [m] (0 = exact)."""
    if pixel > 0.0:
        x = math.floor(x / pixel + 0.5) * pixel
        y = math.floor(y / pixel + 0.5) * pixel
    return surface_height_k(modes, x, y)


@dataclass(frozen=True, slots=True, kw_only=True)
class Substrate:
    """A surface ``z_sub(x, y)`` given by its sinusoidal modes."""

    kind: str
    modes: NDArray[np.float64]  # (n, 4): a [m], kx [rad/m], ky [rad/m], phase [rad]

    def __post_init__(self) -> None:
        m = np.asarray(self.modes, dtype=float).reshape(-1, 4)
        if not np.all(np.isfinite(m)):
            raise ConfigError("Substrate: `modes` must be finite.")
        m.setflags(write=False)
        object.__setattr__(self, "modes", m)

    @classmethod
    def flat(cls) -> "Substrate":
        """A perfectly flat substrate, ``z_sub = 0``."""
        return cls(kind="flat", modes=np.zeros((0, 4)))

    @classmethod
    def sinusoid(cls, *, amplitude: float = 1e-9, wavenumber: float = 0.1e9, direction: float = 0.0) -> "Substrate":
        """``a sin(k (x cos(theta) + y sin(theta)))``: 1 nm amplitude (Sec. VII, paper 3), k = 0.1 rad/nm (paper 4).

        Parameters
        ----------
        amplitude : float  [m]
        wavenumber : float  [rad/m]
        direction : float  [rad], direction of the wave vector from the x axis.

        Returns
        -------
        Substrate
        """
        _check(amplitude=amplitude, wavenumber=wavenumber)
        k = wavenumber
        return cls(kind="sinusoid", modes=np.array([[amplitude, k * math.cos(direction), k * math.sin(direction), 0.0]]))

    @classmethod
    def sinusoid_2d(cls, *, amplitude: float = 1e-9, kx: float = 0.1e9, ky: float = 0.1e9) -> "Substrate":
        """``a sin(kx x + ky y)``; the defaults are ``sin(0.1 x + 0.1 y)`` nm of Sec. VI, paper 4.

        Parameters
        ----------
        amplitude : float  [m]
        kx, ky : float  [rad/m]

        Returns
        -------
        Substrate
        """
        _check(amplitude=amplitude, wavenumber=math.hypot(kx, ky))
        return cls(kind="sinusoid_2d", modes=np.array([[amplitude, kx, ky, 0.0]]))

    @classmethod
    def random_rough(cls, rng: np.random.Generator, *, rms: float = 0.5e-9, correlation_length: float = 20e-9,
                     n_modes: int = 64) -> "Substrate":
        """A random rough surface: ``n_modes`` random-phase modes with a Gaussian spectrum.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of the random wave vectors and phases.
        rms : float  [m]
            RMS height (exact in expectation over phases: ``sum a_i^2 / 2 = rms^2``).
        correlation_length : float  [m]
            ``l`` of the Gaussian autocorrelation ``exp(-r^2 / l^2)``: wave vectors
            drawn from a 2-D normal of standard deviation ``sqrt(2) / l`` per axis.
        n_modes : int
            Number of modes (>= 1).

        Returns
        -------
        Substrate
        """
        if not (rms >= 0 and correlation_length > 0 and n_modes >= 1):
            raise ConfigError(f"Substrate.random_rough: need rms >= 0, correlation_length > 0, n_modes >= 1; "
                             f"got {rms}, {correlation_length}, {n_modes}.")
        k = rng.normal(0.0, math.sqrt(2.0) / correlation_length, size=(n_modes, 2))
        phase = rng.uniform(0.0, 2 * math.pi, size=n_modes)
        a = np.full(n_modes, rms * math.sqrt(2.0 / n_modes))
        return cls(kind="random", modes=np.column_stack([a, k, phase]))

    @property
    def peak_to_peak(self) -> float:
        """Bound on the peak-to-peak height ``b = 2 sum |a_i|`` [m] (exact for one sinusoid)."""
        return float(2.0 * np.abs(self.modes[:, 0]).sum())

    def height(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """``z_sub(x, y)`` [m] at points ``x, y`` [m] (broadcast)."""
        x = np.asarray(x, float)[..., None]
        y = np.asarray(y, float)[..., None]
        m = self.modes
        return (m[:, 0] * np.sin(m[:, 1] * x + m[:, 2] * y + m[:, 3])).sum(axis=-1)


def _check(*, amplitude: float, wavenumber: float) -> None:
    if not (np.isfinite(amplitude) and amplitude >= 0):
        raise ConfigError(f"Substrate: `amplitude` must be >= 0 m, got {amplitude}.")
    if not (np.isfinite(wavenumber) and wavenumber >= 0):
        raise ConfigError(f"Substrate: `wavenumber` must be >= 0 rad/m, got {wavenumber}.")
