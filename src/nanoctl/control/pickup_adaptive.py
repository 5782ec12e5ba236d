"""Our adaptive NN pick-up controller whose tuning law learns F(X) (not in paper 1).

Paper 1's law (5.41) pulls the action NN toward ``r + k_1 R`` rather than
toward the unknown ``F(X)`` of (5.14) (see :mod:`nanoctl.control.pickup_critic`).
This controller uses the standard Lyapunov-derived law with e-modification
(Lewis, Jagannathan & Yesildirek 1999 [1]_, Thm. 4.2.3, one-layer case), on the
same plant, actuator bound and anti-windup signal as the robust controller:

F_hat = w_hat^T phi(X),   X = [Y_p, D_2] / input_scale
tau   = -F_hat - Lambda D_2_dot - k_v r,    v = sat(tau, v_max)          (as (5.30), (5.20))
e_Delta' = -k_v e_Delta + (v - tau),  e_u = r - e_Delta                    (as (5.21)-(5.22))
w_hat' = Gamma (phi(X) e_u - kappa |e_u| w_hat)                           ([1], e-mod)

With ``V = e_u^2/2 + w_tilde^T w_tilde / (2 Gamma)`` and ``e_u' = -k_v e_u +
w_tilde^T phi + eps`` (from (5.14), (5.23)), ``V' <= -k_v e_u^2 + |e_u| (eps_N +
kappa ||w_tilde|| ||w||) - kappa |e_u| ||w_tilde||^2``: UUB as in [1]_. The
learned ``F_hat`` does converge to ``F(X)`` (gravity, adhesion) along the path.

Notes
-----
Our choices (no paper value exists): ``Lambda = 5000 1/s`` and ``k_v = 20000 1/s``
(approach time constant 1/Lambda = 0.2 ms, so the gap closes in about a
millisecond from 100 um; the paper's ``k_v = 5``, ``Lambda = 1e-3`` give poles at
-5 and -1e-3 1/s, an open loop over 3.2 ms), ``Gamma = 2e7``: the
learning loop ``e_u' = -k_v e_u - F_tilde``, ``F_tilde' ~ Gamma ||phi||^2 e_u``
has the characteristic polynomial ``s^2 + k_v s + Gamma ||phi||^2``; with
``||phi||^2 ~ 3`` its roots are about -3.7e3 and -1.6e4 1/s (real, as long as
``Gamma ||phi||^2 < k_v^2 / 4``), so ``F_hat`` settles in ~0.3 ms; ``kappa = 1e-3``,
``input_scale = 100 um``, 10 tanh nodes, ``V ~ U(-1, 1)``, zero initial weights,
the robust controller's ``v_max = 1000 m/s^2``. Forward Euler at the sample.

Signals: ``[r, F_hat, e_u, |w_hat|]``.

References
----------
.. [1] F. L. Lewis, S. Jagannathan, A. Yesildirek, *Neural Network Control of
   Robot Manipulators and Nonlinear Systems*, Taylor & Francis, 1999.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.control.pickup_gains import AdaptiveGains, PickupGains, pickup_gains
from nanoctl.control.pickup_pd import check_header, errors_k, signals_k
from nanoctl.errors import ConfigError
from nanoctl.nn.approximator import hidden, random_input_weights

__all__ = ["AdaptiveConfig", "AdaptiveState", "init", "step", "step_k"]


@dataclass(frozen=True, slots=True, kw_only=True)
class AdaptiveConfig:
    """Our e-modification adaptive NN controller (module docstring)."""

    sample_time: float = 1e-6  # [s], as the other controllers
    Lambda: float = 5000.0  # [1/s], our choice (Notes)
    kv: float = 20000.0  # [1/s], our choice (Notes)
    R_b: float = 50e-6  # [m], Sec. VI, paper 1
    theta: float = 0.0  # [rad], Sec. VI, paper 1
    m_p: float = 1e-5  # [kg], Sec. VI, paper 1
    learning_rate: float = 2e7  # Gamma [1/s per (m/s)], our choice (Notes)
    e_modification: float = 1e-3  # kappa [s/m], our choice (Notes)
    input_scale: float = 100e-6  # [m], our choice (Notes)
    n_hidden: int = 10  # as the action NN of Sec. VI, paper 1
    v_scale: float = 1.0  # [-], V ~ U(-v_scale, v_scale)
    v_max: float = 1000.0  # [m/s^2], the robust controller's bound

    def __post_init__(self) -> None:
        check_header(self.sample_time, self.Lambda, self.kv, self.R_b, self.theta, self.m_p, "AdaptiveConfig")
        if self.n_hidden < 1:
            raise ConfigError(f"AdaptiveConfig: `n_hidden` must be >= 1, got {self.n_hidden}.")
        for name in ("learning_rate", "input_scale", "v_scale", "v_max"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"AdaptiveConfig: `{name}` must be > 0, got {getattr(self, name)}.")
        if not self.e_modification >= 0:
            raise ConfigError(f"AdaptiveConfig: `e_modification` must be >= 0, got {self.e_modification}.")

    def gains(self) -> PickupGains:
        """The named gains of the compiled step: the head and ``adaptive``."""
        return pickup_gains(self, adaptive=AdaptiveGains(
            learning_rate=float(self.learning_rate), e_modification=float(self.e_modification),
            input_scale=float(self.input_scale), n_hidden=int(self.n_hidden), v_max=float(self.v_max)))


@dataclass(frozen=True, slots=True, kw_only=True)
class AdaptiveState:
    """``w_hat`` (n,), ``e_Delta`` [m/s] and the fixed ``V`` (3, n)."""

    w: NDArray[np.float64]
    e_delta: float
    V: NDArray[np.float64]

    def as_array(self) -> NDArray[np.float64]:
        """``[e_Delta, w, V.ravel()]``."""
        return np.concatenate([[self.e_delta], self.w, self.V.ravel()])

    @staticmethod
    def from_array(s: NDArray[np.float64], n: int) -> "AdaptiveState":
        """Inverse of :meth:`as_array`."""
        return AdaptiveState(e_delta=float(s[0]), w=s[1:1 + n].copy(), V=s[1 + n:1 + 4 * n].reshape(3, n).copy())


def init(config: AdaptiveConfig, rng: np.random.Generator) -> AdaptiveState:
    """Zero weights, ``e_Delta = 0``, ``V`` drawn once from ``rng``."""
    return AdaptiveState(w=np.zeros(config.n_hidden), e_delta=0.0,
                         V=random_input_weights(rng, 2, config.n_hidden, config.v_scale))


@kernel
def step_k(c, s, y, D0):
    """One step; returns ``(s_new, v, [r, F_hat, e_u, |w|])``."""
    h, g = c.head, c.adaptive
    n = g.n_hidden
    V = np.ascontiguousarray(s[1 + n:1 + 4 * n]).reshape((3, n))
    w = s[1:1 + n]
    D2, D2d, e, r = errors_k(h, y, D0)
    X = np.empty(2)
    X[0] = y[0] / g.input_scale
    X[1] = D2 / g.input_scale
    phi = hidden(V, X)
    Fh = np.dot(w, phi)
    tau = -Fh - h.Lambda * D2d - h.kv * r  # as Eq. (5.30), paper 1
    v = min(max(tau, -g.v_max), g.v_max)  # as Eq. (5.20), paper 1
    e_u = r - s[0]  # as Eq. (5.22), paper 1
    a = np.exp(-h.kv * h.dt)
    s_new = s.copy()
    s_new[0] = a * s[0] + (1.0 - a) / h.kv * (v - tau) if h.kv > 0.0 else s[0] + h.dt * (v - tau)  # as (5.21)
    s_new[1:1 + n] = w + h.dt * g.learning_rate * (phi * e_u - g.e_modification * abs(e_u) * w)  # e-modification law, [1]
    return s_new, v, signals_k(r, Fh, e_u, np.sqrt(np.dot(w, w)))


def step(config: AdaptiveConfig, state: AdaptiveState, y: NDArray[np.float64], r: float) -> tuple[AdaptiveState, float, dict[str, float]]:
    """One control step; ``r`` is the reference gap ``D_0`` [m]; returns ``v`` [m/s^2]."""
    s, v, sig = step_k(config.gains(), state.as_array(), np.asarray(y, dtype=float), float(r))
    return (AdaptiveState.from_array(s, config.n_hidden), float(v),
            {"r": float(sig[0]), "F_hat": float(sig[1]), "e_u": float(sig[2]), "norm_w": float(sig[3])})
