"""The adaptive critic NN pick-up controller and its output-feedback version, Sec. V.C-D, paper 1.

State feedback, Eqs. (5.29)-(5.30), (5.37)-(5.38), (5.41)-(5.42):

F_hat = w1_hat^T phi(X),  X = [Y_p, D_2]                         (5.29)
v = -F_hat - Lambda D_2_dot - k_v r                               (5.30)
z = int_0^t r^2,  R = w2_hat^T sigma(z)                           (5.37), (5.38)
w1_hat' = phi(X) (r - w1_hat^T phi(X) + k_1 R)                    (5.41)
w2_hat' = -sigma(z) (r + R)                                       (5.42)

UUB (Theorem 2, paper 1) if ``k_v > 1/2`` (5.43) and ``0 < k_1 < 1`` (5.44):
:func:`gain_conditions` evaluates both and warns when one fails.

Output feedback (Sec. V.D): the same with ``X``, ``r``, ``z`` replaced by
their estimates from the high-gain observer (5.57) of
:mod:`nanoctl.observers.high_gain`: ``D_2_hat = x1 - x3 - 2 R_b``,
``D_2_hat_dot = x2 - x4``, ``r_hat = D_2_hat_dot + Lambda (D_2_hat - D_0)``
(5.58)-(5.60); only ``y1 = Y_p + rho1`` and ``y2 = D_1 + rho2`` are read.

Symbols: ``phi`` action features (n1 = 10 tanh nodes), ``sigma`` critic
features (n2 = 5 tanh nodes), ``V1`` (3, n1), ``V2`` (2, n2) fixed random
input weights with a bias row (Eq. (2.1), paper 1), ``k_1`` critic weight.

Notes
-----
Not given by the paper, our choices (``CriticConfig`` fields): initial weights
``w1_hat = w2_hat = 0``; ``V ~ U(-1, 1)`` (as :mod:`nanoctl.nn`); the learning
rates of (5.41)-(5.42) are 1 as printed (``action_rate``, ``critic_rate``);
the NN input is ``X`` in metres as printed, scaled by ``1 / input_scale``
(default 1). The laws are integrated by forward Euler at the control sample.

Note (an observation, not a deviation): (5.41) drives ``w1_hat^T phi`` toward
``r + k_1 R`` (a velocity), not toward ``F(X)``, so ``F_hat`` does not learn the
unknown dynamics; see :mod:`nanoctl.control.pickup_adaptive` for a law that does.

Signals: ``[r, F_hat, R, |w1_hat|]``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.control.pickup_gains import CriticGains, PickupGains, pickup_gains
from nanoctl.control.pickup_pd import (
    FilteredErrorHeader,
    check_header,
    errors_k,
    signals_k,
)
from nanoctl.errors import ConfigError
from nanoctl.nn.approximator import hidden, random_input_weights
from nanoctl.observers.high_gain import HighGainObserver, observer_step

__all__ = ["CriticConfig", "CriticState", "init", "step", "step_k", "gain_conditions"]



@dataclass(frozen=True, slots=True, kw_only=True)
class CriticConfig(FilteredErrorHeader):
    """Adaptive critic NN controller (Sec. V.C, VI, paper 1); ``output_feedback`` adds (5.57)-(5.60)."""

    k1: float = 0.8  # [-], Sec. VI, paper 1
    n_action: int = 10  # Sec. VI, paper 1
    n_critic: int = 5  # Sec. VI, paper 1
    action_rate: float = 1.0  # [-], (5.41) as printed (unit rate)
    critic_rate: float = 1.0  # [-], (5.42) as printed (unit rate)
    input_scale: float = 1.0  # [m], X / input_scale is fed to the NN; 1 = metres as printed
    v_scale: float = 1.0  # [-], V ~ U(-v_scale, v_scale) (nanoctl.nn)
    output_feedback: bool = False
    observer: HighGainObserver = field(default_factory=HighGainObserver)

    def __post_init__(self) -> None:
        check_header(self.sample_time, self.Lambda, self.kv, self.R_b, self.theta, self.m_p, "CriticConfig")
        if self.n_action < 1 or self.n_critic < 1:
            raise ConfigError(f"CriticConfig: n_action and n_critic must be >= 1, got {self.n_action}, {self.n_critic}.")
        for name in ("action_rate", "critic_rate", "input_scale", "v_scale"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"CriticConfig: `{name}` must be > 0, got {getattr(self, name)}.")
        gain_conditions(self, warn=True, stacklevel=4)

    def gains(self) -> PickupGains:
        """The named gains of the compiled step: the head and ``critic`` (with the observer's ``q``)."""
        return pickup_gains(self, critic=CriticGains(
            k1=float(self.k1), action_rate=float(self.action_rate), critic_rate=float(self.critic_rate),
            input_scale=float(self.input_scale), n_action=int(self.n_action), n_critic=int(self.n_critic),
            output_feedback=bool(self.output_feedback),
            observer=np.ascontiguousarray(self.observer.as_array(), dtype=float)))


def gain_conditions(config: CriticConfig, *, warn: bool = True, stacklevel: int = 2) -> dict[str, bool]:
    """Evaluate the conditions of Theorem 2, paper 1: (5.43) ``k_v > 1/2`` and (5.44) ``0 < k_1 < 1``.

    Parameters
    ----------
    config : CriticConfig
        The gains.
    warn : bool
        Issue a ``UserWarning`` naming each violated condition and its value.
    stacklevel : int
        Passed to :func:`warnings.warn`.

    Returns
    -------
    dict
        ``{"(5.43) k_v > 1/2": bool, "(5.44) 0 < k_1 < 1": bool}``.
    """
    res = {"(5.43) k_v > 1/2": config.kv > 0.5, "(5.44) 0 < k_1 < 1": 0.0 < config.k1 < 1.0}
    if warn:
        if not res["(5.43) k_v > 1/2"]:
            warnings.warn(f"Theorem 2, paper 1: condition (5.43) k_v > 1/2 violated (k_v = {config.kv}).",
                          stacklevel=stacklevel)
        if not res["(5.44) 0 < k_1 < 1"]:
            warnings.warn(f"Theorem 2, paper 1: condition (5.44) 0 < k_1 < 1 violated (k_1 = {config.k1}).",
                          stacklevel=stacklevel)
    return res


@dataclass(frozen=True, slots=True, kw_only=True)
class CriticState:
    """Online weights, critic input, observer estimate and the fixed random input weights."""

    z: float
    w1: NDArray[np.float64]  # (n1,)
    w2: NDArray[np.float64]  # (n2,)
    xh: NDArray[np.float64]  # (4,) observer estimate (unused in state feedback)
    started: bool
    V1: NDArray[np.float64]  # (3, n1)
    V2: NDArray[np.float64]  # (2, n2)

    def as_array(self) -> NDArray[np.float64]:
        """``[z, w1, w2, xh, started, V1.ravel(), V2.ravel()]``."""
        return np.concatenate([[self.z], self.w1, self.w2, self.xh, [1.0 if self.started else 0.0],
                               self.V1.ravel(), self.V2.ravel()])

    @staticmethod
    def from_array(s: NDArray[np.float64], n1: int, n2: int) -> "CriticState":
        """Inverse of :meth:`as_array`."""
        i = 1 + n1 + n2
        return CriticState(z=float(s[0]), w1=s[1:1 + n1].copy(), w2=s[1 + n1:i].copy(), xh=s[i:i + 4].copy(),
                           started=bool(s[i + 4] != 0.0), V1=s[i + 5:i + 5 + 3 * n1].reshape(3, n1).copy(),
                           V2=s[i + 5 + 3 * n1:i + 5 + 3 * n1 + 2 * n2].reshape(2, n2).copy())


def init(config: CriticConfig, rng: np.random.Generator) -> CriticState:
    """Zero weights and critic input; ``V1``, ``V2`` drawn once from ``rng``."""
    V1 = random_input_weights(rng, 2, config.n_action, config.v_scale)
    V2 = random_input_weights(rng, 1, config.n_critic, config.v_scale)
    return CriticState(z=0.0, w1=np.zeros(config.n_action), w2=np.zeros(config.n_critic), xh=np.zeros(4),
                       started=False, V1=V1, V2=V2)


@kernel
def step_k(c, s, y, D0):
    """One step of (5.29)-(5.30), (5.41)-(5.42) (or (5.57)-(5.60)); returns ``(s_new, v, sig)``."""
    h, g = c.head, c.critic
    n1, n2 = g.n_action, g.n_critic
    i = 1 + n1 + n2
    V1 = np.ascontiguousarray(s[i + 5:i + 5 + 3 * n1]).reshape((3, n1))
    V2 = np.ascontiguousarray(s[i + 5 + 3 * n1:i + 5 + 3 * n1 + 2 * n2]).reshape((2, n2))
    s_new = s.copy()
    xh = s[i:i + 4].copy()
    if g.output_feedback:
        if s[i + 4] == 0.0:
            xh[0] = y[0]
            xh[1] = 0.0
            xh[2] = y[2]
            xh[3] = 0.0
            s_new[i + 4] = 1.0
        D2 = xh[0] - xh[2] - 2.0 * h.R_b  # Sec. V.D, paper 1: D_2_hat = x1 - x3 - 2 R_b
        D2d = xh[1] - xh[3]  # Sec. V.D, paper 1
        r = D2d + h.Lambda * (D2 - D0)  # Sec. V.D, paper 1: r_hat
        Yp = xh[0]
    else:
        D2, D2d, e, r = errors_k(h, y, D0)
        Yp = y[0]
    X = np.empty(2)
    X[0] = Yp / g.input_scale
    X[1] = D2 / g.input_scale
    w1 = s[1:1 + n1]
    w2 = s[1 + n1:i]
    phi = hidden(V1, X)
    Fh = np.dot(w1, phi)  # Eq. (5.29), paper 1
    zz = np.empty(1)
    zz[0] = s[0]
    sig_c = hidden(V2, zz)
    R = np.dot(w2, sig_c)  # Eq. (5.38), paper 1
    v = -Fh - h.Lambda * D2d - h.kv * r  # Eq. (5.30), paper 1 / (5.58)
    s_new[1:1 + n1] = w1 + h.dt * g.action_rate * phi * (r - Fh + g.k1 * R)  # Eq. (5.41), paper 1 / (5.59)
    s_new[1 + n1:i] = w2 - h.dt * g.critic_rate * sig_c * (r + R)  # Eq. (5.42), paper 1 / (5.60)
    s_new[0] = s[0] + h.dt * r * r  # Eq. (5.37), paper 1: z = int r^2
    if g.output_feedback:
        s_new[i:i + 4] = observer_step(xh, y[0], y[2], v, g.observer, h.dt)  # Eq. (5.57), paper 1
    return s_new, v, signals_k(r, Fh, R, np.sqrt(np.dot(w1, w1)))


def step(config: CriticConfig, state: CriticState, y: NDArray[np.float64], r: float) -> tuple[CriticState, float, dict[str, float]]:
    """One control step; ``r`` is the reference gap ``D_0`` [m]; returns ``v`` [m/s^2]."""
    s, v, sig = step_k(config.gains(), state.as_array(), np.asarray(y, dtype=float), float(r))
    new = CriticState.from_array(s, config.n_action, config.n_critic)
    return new, float(v), {"r": float(sig[0]), "F_hat": float(sig[1]), "R": float(sig[2]), "norm_w1": float(sig[3])}
