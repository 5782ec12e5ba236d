"""The three-axis piezoelectric stage of an AFM, Eq. (4.7), (4.9) and (5.2)-(5.3), paper 3.

One job: the stage's own dynamics, one lightly damped second-order axis per
direction,

    (1/w_i^2) s_i'' + (1/(w_i Q_i)) s_i' + s_i = u_i,   i = x, y, z,

where ``u_i`` is the driving input ``tau_i`` minus the loads (contact forces
and the bounded disturbance ``d``, composed by :mod:`nanoctl.plants.pushing`).
In matrix form ``Omega^-2 s'' + Omega^-1 Q^-1 s' + s = u`` (Eq. (5.2)-(5.3), paper 3).

Symbols: ``s = [x_s, y_s, z_s]`` stage position [m]; ``w`` (``Omega``) resonant
frequencies [rad/s]; ``Q`` amplification factors [-]; ``u`` input, expressed as
the static displacement it produces [m]; ``k_stage`` [N/m] converts contact
forces to that unit; ``d_N`` disturbance bound [m].

Notes
-----
Deviation (Eq. (4.7), paper 3): the printed equation adds forces [N] to
displacements [m]. We divide every force by a stage stiffness ``k_stage``
[N/m]; the default ``k_stage = 1 N/m`` reproduces the printed equation read in
SI units (a force of 1 nN acts like 1 nm of input). A real piezo tube is
10^4-10^6 N/m stiff, which would make the contact loads negligible; the
experiment reports the consequence.

Paper 3 gives no stage numbers; the defaults are those of the same stage in
paper 4, Table 1 (``w_x = w_y = 1570 rad/s``, ``w_z = 117.6 rad/s``, ``Q = 20``,
``d_m = 1e-10``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError

__all__ = ["PiezoStageParams", "stage_dynamics", "stage_frequency_response", "stage_transfer_functions"]


@dataclass(frozen=True, slots=True, kw_only=True)
class PiezoStageParams:
    """Parameters of the three-axis piezo stage."""

    omega: tuple[float, float, float] = (1570.0, 1570.0, 117.6)  # [rad/s], w_x, w_y, w_z: Table 1, paper 4
    quality: tuple[float, float, float] = (20.0, 20.0, 20.0)  # [-], Q_x, Q_y, Q_z: Table 1, paper 4
    k_stage: float = 1.0  # [N/m], force -> input displacement; 1 N/m = Eq. (4.7) as printed (Deviation)
    disturbance_bound: float = 1e-10  # [m], d_N: d_m of Table 1, paper 4

    def __post_init__(self) -> None:
        if len(self.omega) != 3 or len(self.quality) != 3:
            raise ConfigError("PiezoStageParams: `omega` and `quality` need 3 entries (x, y, z).")
        if not all(np.isfinite(w) and w > 0 for w in self.omega):
            raise ConfigError(f"PiezoStageParams: `omega` must be > 0 rad/s, got {self.omega}.")
        if not all(np.isfinite(q) and q > 0 for q in self.quality):
            raise ConfigError(f"PiezoStageParams: `quality` must be > 0, got {self.quality}.")
        if not (np.isfinite(self.k_stage) and self.k_stage > 0):
            raise ConfigError(f"PiezoStageParams: `k_stage` must be > 0 N/m, got {self.k_stage}.")
        if not self.disturbance_bound >= 0:
            raise ConfigError(f"PiezoStageParams: `disturbance_bound` must be >= 0 m, got {self.disturbance_bound}.")

    def as_array(self) -> NDArray[np.float64]:
        """``[w_x, w_y, w_z, Q_x, Q_y, Q_z]`` for :func:`stage_dynamics`."""
        return np.array([*self.omega, *self.quality], dtype=float)


@kernel
def stage_dynamics(t, x, u, p):
    """``d/dt [s, s'] = [s', w^2 (u - s) - (w/Q) s']`` per axis; Eq. (4.7) / (5.2), paper 3.

    ``x = [x_s, y_s, z_s, x_s', y_s', z_s']`` [m, m/s], ``u`` (3,) [m],
    ``p = [w_x, w_y, w_z, Q_x, Q_y, Q_z]``.
    """
    dx = np.empty(6)
    for i in range(3):
        w = p[i]
        q = p[3 + i]
        dx[i] = x[3 + i]
        dx[3 + i] = w * w * (u[i] - x[i]) - (w / q) * x[3 + i]  # Eq. (4.7), paper 3
    return dx


def stage_frequency_response(params: PiezoStageParams, omega: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Complex response ``s_i / u_i = 1 / (1 - (w/w_i)^2 + j w / (w_i Q_i))``, shape ``(len(omega), 3)``.

    Parameters
    ----------
    params : PiezoStageParams
        Stage.
    omega : ndarray  [rad/s]
        Frequencies.

    Returns
    -------
    ndarray, complex
        Response per axis; its magnitude at ``w = w_i`` is the amplification factor ``Q_i``.
    """
    w = np.asarray(omega, float)[:, None]
    wi = np.asarray(params.omega)[None, :]
    qi = np.asarray(params.quality)[None, :]
    return 1.0 / (1.0 - (w / wi) ** 2 + 1j * w / (wi * qi))


def stage_transfer_functions(params: PiezoStageParams):
    """python-control transfer functions ``w_i^2 / (s^2 + (w_i/Q_i) s + w_i^2)``, one per axis (lazy import)."""
    import control

    return [control.tf([w * w], [1.0, w / q, w * w]) for w, q in zip(params.omega, params.quality)]
