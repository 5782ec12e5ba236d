"""PD control of the pick-up on the filtered tracking error, Sec. VI, paper 1; shared pick-up helpers.

``v = -Lambda D_2_dot - k_v r`` with ``r = e_dot + Lambda e`` (5.8), ``e = D_2 - D_0``
(5.5), ``v = F_ext / m_p`` (5.13); the paper's gains ``k_v = 5``, ``Lambda = 1e-3``.

Every pick-up controller (this module, :mod:`~nanoctl.control.pickup_robust`,
:mod:`~nanoctl.control.pickup_critic`, :mod:`~nanoctl.control.pickup_adaptive`)
has the same shape (STYLE.md Sec. 3): a frozen ``Config``, a frozen ``State``,
``init(config, rng) -> State`` and ``step(config, state, y, r) -> (State, v, signals)``
where ``y = [Y_p, Y_p_dot, D_1, D_1_dot]`` (measured) and ``r`` is the reference
gap ``D_0`` [m]. The arithmetic is a numba kernel ``step_k(c, s, y, D0) -> (s, v,
sig)`` on the named gains ``c`` (``Config.gains()``, a :class:`~nanoctl.control.pickup_gains.PickupGains`:
the shared ``c.head`` and the controller's own section) and a flat state (``State.as_array()``), so the
closed loop of :mod:`nanoctl.experiments.pickup` runs compiled; ``step`` wraps it.

Symbols: ``e``, ``r`` (filtered error, m/s), ``Lambda`` [1/s], ``k_v`` [1/s], ``v`` [m/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.control.pickup_gains import PickupGains, pickup_gains
from nanoctl.errors import ConfigError
from nanoctl.numerics.small import vec4

__all__ = ["PDConfig", "PDState", "init", "step", "step_k", "errors_k", "N_SIGNALS", "SIGNALS", "signals_k"]

N_SIGNALS = 4
SIGNALS = ("r", "e", "aux1", "aux2")  # per-controller meaning in each module's docstring


@kernel
def errors_k(h, y, D0):
    """``(D_2, D_2_dot, e, r)`` from the measurement and the head gains ``h``: Eqs. (4.3), (5.5), (5.6), (5.8),
    paper 1."""
    cth = np.cos(h.theta)
    D2 = (y[0] - y[2] - h.R_b) / cth - h.R_b  # Eq. (4.3), paper 1
    D2d = (y[1] - y[3]) / cth  # Eq. (5.2), paper 1
    e = D2 - D0  # Eq. (5.5), paper 1
    r = D2d + h.Lambda * e  # Eq. (5.8), paper 1
    return D2, D2d, e, r


def check_header(sample_time: float, Lambda: float, kv: float, R_b: float, theta: float, m_p: float, who: str) -> None:
    """Validate the common controller parameters (raises ``ValueError`` naming the key)."""
    for name, v in (("sample_time", sample_time), ("R_b", R_b), ("m_p", m_p)):
        if not (np.isfinite(v) and v > 0):
            raise ConfigError(f"{who}: `{name}` must be finite and > 0, got {v}.")
    for name, v in (("Lambda", Lambda), ("kv", kv)):
        if not (np.isfinite(v) and v >= 0):
            raise ConfigError(f"{who}: `{name}` must be finite and >= 0 1/s, got {v}.")
    if not abs(theta) < np.pi / 2:
        raise ConfigError(f"{who}: `theta` must be in (-pi/2, pi/2), got {theta}.")


@dataclass(frozen=True, slots=True, kw_only=True)
class FilteredErrorHeader:
    """The fields every pick-up controller on the filtered error (5.8), paper 1, shares (PD, robust, critic)."""

    sample_time: float = 1e-6  # [s], our choice (the paper is continuous-time)
    Lambda: float = 1e-3  # [1/s], Sec. VI, paper 1
    kv: float = 5.0  # [1/s], Sec. VI, paper 1
    R_b: float = 50e-6  # [m], Sec. VI, paper 1
    theta: float = 0.0  # [rad], Sec. VI, paper 1
    m_p: float = 1e-5  # [kg], Sec. VI, paper 1


@dataclass(frozen=True, slots=True, kw_only=True)
class PDConfig(FilteredErrorHeader):
    """PD on the filtered error (Sec. VI, paper 1)."""

    def __post_init__(self) -> None:
        check_header(self.sample_time, self.Lambda, self.kv, self.R_b, self.theta, self.m_p, "PDConfig")

    def gains(self) -> PickupGains:
        """The named gains of the compiled step (the head only)."""
        return pickup_gains(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class PDState:
    """The PD is static; the state is an empty placeholder."""

    def as_array(self) -> NDArray[np.float64]:
        """A one-element dummy (kernels need a non-empty array)."""
        return np.zeros(1)


signals_k = vec4  # the four diagnostic signals of a pick-up controller step (SIGNALS; meaning per controller)


@kernel
def step_k(c, s, y, D0):
    """PD step: ``v = -Lambda D_2_dot - k_v r`` (Sec. VI, paper 1). Signals ``[r, e, 0, 0]``."""
    D2, D2d, e, r = errors_k(c.head, y, D0)
    v = -c.head.Lambda * D2d - c.head.kv * r  # Sec. VI, paper 1: PD on the filtered tracking error
    return s.copy(), v, signals_k(r, e, 0.0, 0.0)


def init(config: PDConfig, rng: np.random.Generator | None = None) -> PDState:
    """The (empty) initial state."""
    return PDState()


def step(config: PDConfig, state: PDState, y: NDArray[np.float64], r: float) -> tuple[PDState, float, dict[str, float]]:
    """One control step; ``r`` is the reference gap ``D_0`` [m]; returns ``v`` [m/s^2]."""
    _, v, sig = step_k(config.gains(), state.as_array(), np.asarray(y, dtype=float), float(r))
    return state, float(v), {"r": float(sig[0]), "e": float(sig[1])}
