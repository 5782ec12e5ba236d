"""High-gain observer of the pick-up, Eq. (5.57), paper 1.

x1' = x2 + (2/eps1)(y1 - x1)
x2' = -F_bp^VdW / m_b + v + (1/eps1^2)(y1 - x1),      y1 = Y_p + rho1
x3' = x4 + (2/eps2)(y2 - x3)
x4' = (F_bp^VdW - F_bs^VdW) / m_b + (1/eps2^2)(y2 - x3), y2 = D_1 + rho2

``x1, x2`` estimate ``Y_p`` and its rate, ``x3, x4`` ``D_1`` and its rate;
``eps1 = eps2 = 0.01`` (Sec. VI, paper 1). The van der Waals terms (3.1) are
evaluated at the estimated gaps ``D_2_hat = x1 - x3 - 2 R_b`` and ``x3``
(floored at ``D_0``), without roughness.

Notes
-----
Deviation: (5.57) prints ``v / m_p`` in the second line, but ``v`` is already
``F_ext / m_p`` (5.13); we add ``v`` [m/s^2].

``model``: ``"printed"`` (default) is (5.57) as printed (with the deviation
above): probe term ``-F_bp^VdW / m_b`` and no gravity; ``"consistent"`` uses
the model (4.1)-(4.2) the observer abbreviates: ``-F_bp^VdW / m_p - g + v`` and
``(F_bp^VdW - F_bs^VdW)/m_b - g``.

Integration: one classical RK4 step per control sample with ``y`` and ``v`` held.
Initial estimate (the paper gives none): positions from the first measurement,
rates zero.

Parameter vector ``q``: ``[eps1, eps2, A_bp, A_bs, R_b, m_b, m_p, g, D0, model(0/1)]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.physics.adhesion import AdhesionEnvironment, van_der_waals_sphere_plane_k

_ENV = AdhesionEnvironment()

__all__ = ["HighGainObserver", "observer_rhs", "observer_step", "MODELS"]

MODELS = ("printed", "consistent")


@kernel
def observer_rhs(xh, y1, y2, v, q):
    """Right-hand side of (5.57), paper 1."""
    eps1 = q[0]
    eps2 = q[1]
    D0 = q[8]
    D2h = max(xh[0] - xh[2] - 2.0 * q[4], D0)
    D1h = max(xh[2], D0)
    Fbp = van_der_waals_sphere_plane_k(q[2], q[4], D2h)  # Eq. (3.1), paper 1
    Fbs = van_der_waals_sphere_plane_k(q[3], q[4], D1h)
    d = np.empty(4)
    d[0] = xh[1] + (2.0 / eps1) * (y1 - xh[0])  # Eq. (5.57), paper 1
    d[2] = xh[3] + (2.0 / eps2) * (y2 - xh[2])  # Eq. (5.57), paper 1
    if q[9] == 0.0:
        d[1] = -Fbp / q[5] + v + (y1 - xh[0]) / (eps1 * eps1)  # Eq. (5.57), paper 1 (Deviation: v, not v/m_p)
        d[3] = (Fbp - Fbs) / q[5] + (y2 - xh[2]) / (eps2 * eps2)  # Eq. (5.57), paper 1
    else:
        d[1] = -Fbp / q[6] - q[7] + v + (y1 - xh[0]) / (eps1 * eps1)  # (4.1) as the nominal model
        d[3] = (Fbp - Fbs) / q[5] - q[7] + (y2 - xh[2]) / (eps2 * eps2)  # (4.2) as the nominal model
    return d


@kernel
def observer_step(xh, y1, y2, v, q, dt):
    """Advance the estimate over one sample ``dt`` (RK4, ``y`` and ``v`` held)."""
    k1 = observer_rhs(xh, y1, y2, v, q)
    k2 = observer_rhs(xh + 0.5 * dt * k1, y1, y2, v, q)
    k3 = observer_rhs(xh + 0.5 * dt * k2, y1, y2, v, q)
    k4 = observer_rhs(xh + dt * k3, y1, y2, v, q)
    return xh + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@dataclass(frozen=True, slots=True, kw_only=True)
class HighGainObserver:
    """Parameters of the observer (5.57), paper 1."""

    eps1: float = 0.01  # [s], Sec. VI, paper 1
    eps2: float = 0.01  # [s], Sec. VI, paper 1
    hamaker_bp: float = _ENV.hamaker_bp  # [J], the plant's nominal A_bp
    hamaker_bs: float = _ENV.hamaker_bs  # [J], the plant's nominal A_bs
    R_b: float = 50e-6  # [m], Sec. VI, paper 1
    m_b: float = 1e-7  # [kg], Sec. VI, paper 1
    m_p: float = 1e-5  # [kg], Sec. VI, paper 1
    g: float = 9.81  # [m/s^2]
    D0: float = 0.4e-9  # [m], Eq. (4.4), paper 1
    model: str = "printed"

    def __post_init__(self) -> None:
        for name in ("eps1", "eps2", "R_b", "m_b", "m_p", "D0"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"HighGainObserver: `{name}` must be finite and > 0, got {v}.")
        if self.model not in MODELS:
            raise ConfigError(f"HighGainObserver: `model` must be one of {MODELS}, got {self.model!r}.")

    def as_array(self) -> NDArray[np.float64]:
        """The parameter vector ``q`` of the kernels."""
        return np.array([self.eps1, self.eps2, self.hamaker_bp, self.hamaker_bs, self.R_b, self.m_b, self.m_p,
                         self.g, self.D0, float(MODELS.index(self.model))])

    def initial_estimate(self, y1: float, y2: float) -> NDArray[np.float64]:
        """``[y1, 0, y2, 0]``: positions from the first measurement, rates zero (our choice)."""
        return np.array([y1, 0.0, y2, 0.0])

    def step(self, xh: NDArray[np.float64], y1: float, y2: float, v: float, dt: float) -> NDArray[np.float64]:
        """Advance one sample (a new array)."""
        return observer_step(np.asarray(xh, dtype=float), float(y1), float(y2), float(v), self.as_array(), float(dt))
