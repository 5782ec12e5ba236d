"""NN adaptive force controller for AFM nanoparticle pushing, Sec. V-VI, paper 3 (Fig. 5).

One job: the control (5.13) with the weight tuning (5.15),

    tau = W_hat^T phi(s) + Omega^-2 g(s) - K_v r + K_f zeta_e,          Eq. (5.13)
    W_hat' = -F phi(s) r^T,                                            Eq. (5.15)

with ``r = e' + Lambda e`` (5.1), ``g(s) = Omega Q^-1 s' + s_d'' - Lambda e'`` (5.5),
``zeta_e = zeta_z - zeta_d`` and ``zeta_d = 12.77 nm`` (Sec. VII). The one-layer
NN ``f_hat = W_hat^T phi(V^T s)`` (5.9)-(5.10) has fixed random input weights
``V``. Drift is embedded by the caller through the reference,
``s_d = [x_d + x_c, y_d + y_c, z_d]`` (Sec. VI), and ``z_d = -z_sub_hat``
(Sec. V) from the estimated surface.

Discretised at the sample time ``dt`` (paper 4 calls this "the traditional NN
controller ... discretized", T = 1e-5 s): the control is held over a sample
and (5.15) is integrated by forward Euler, ``W_hat(k+1) = W_hat(k) - dt F phi r^T``.

Interface (STYLE.md Sec. 3): ``init(config, rng) -> NNForceState``,
``step(config, state, y, r) -> (state, u, signals)``; the kernels
:func:`nn_force_control_k` and :func:`nn_force_update_k` are what a compiled
loop calls (paper 4 reuses them).

Symbols: ``s`` (3,) [m]; ``W_hat`` (n, 3) [m]; ``V`` (4, n) (bias row last);
``phi`` (n,); ``F`` learning rate [1/s per (m/s)... see Notes]; ``n`` hidden units.

Notes
-----
Deviation: NN input scaling. ``phi(V^T s)`` with ``s`` in metres is constant
(``|s| ~ 1e-6``); the NN sees ``s / input_scale`` with ``input_scale = 1 um``
on every axis (the size of the workspace). A 1-nm scale on z (the surface
range) makes every feature swing with the roughness and couples it into the
x-y outputs (measured: 2-4x larger x-y error on the rough surface).

Parameters the paper does not give are taken from paper 4, Table 1 (same
stage): ``F = 0.1``, ``Lambda = 100 1/s``, ``n = 20`` hidden units; ``K_v``
and ``K_f`` as in :mod:`nanoctl.control.pushing_pd` (r-loop pole one decade
above Lambda, ``K_f = (0, 0, 1)``). ``F`` multiplies ``phi r^T`` with ``r``
in m/s, so ``F`` has units [1/s] per unit feature when ``W_hat`` is in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.control.pushing_pd import (
    StageGains,
    check_stage_gains,
    filtered_error_k,
    split_measurement,
)
from nanoctl.errors import ConfigError
from nanoctl.nn.approximator import hidden, nn_output, random_input_weights

__all__ = ["NNForceConfig", "NNForceState", "init", "step", "nn_force_control_k", "nn_force_update_k",
           "band_gains", "expected_feature_power"]


@dataclass(frozen=True, slots=True, kw_only=True)
class NNForceConfig(StageGains):
    """Gains, NN size and sample time of the NN force controller (sample time and gains: :class:`StageGains`)."""

    learning_rate: float = 0.1  # F = 0.1 I, Table 1, paper 4
    n_hidden: int = 20  # n_a, Table 1, paper 4
    input_scale: tuple[float, float, float] = (1e-6, 1e-6, 1e-6)  # [m] (Deviation: NN input scaling)
    v_scale: float = 1.0  # V ~ U(-v_scale, v_scale) (nanoctl.nn default)
    zeta_d: float = 12.77e-9  # [m], Sec. VII, paper 3

    def __post_init__(self) -> None:
        check_stage_gains(self, ("input_scale",))
        if not self.learning_rate >= 0:
            raise ConfigError(f"NNForceConfig: `learning_rate` must be >= 0, got {self.learning_rate}.")
        if not self.n_hidden >= 1:
            raise ConfigError(f"NNForceConfig: `n_hidden` must be >= 1, got {self.n_hidden}.")

    def arrays(self) -> tuple[NDArray[np.float64], ...]:
        """``(omega, Q, Lambda, K_v, K_f, input_scale)`` as float arrays for the kernels."""
        return (np.array(self.omega, float), np.array(self.quality, float), np.array(self.lam, float),
                np.array(self.k_v, float), np.array(self.k_f, float), np.array(self.input_scale, float))


@dataclass(frozen=True, slots=True, kw_only=True)
class NNForceState:
    """Tuned output weights ``W_hat`` (n, 3) [m] and the fixed input weights ``V`` (4, n)."""

    W_hat: NDArray[np.float64]
    V: NDArray[np.float64]


@kernel
def nn_force_control_k(W_hat, V, s, s_dot, s_d, sd_dot, sd_ddot, zeta, zeta_d, omega, Q, lam, kv, kf, in_scale):
    """Control (5.13), paper 3; returns ``(tau, r, phi, f_hat)``."""
    e, r, g = filtered_error_k(s, s_dot, s_d, sd_dot, sd_ddot, omega, Q, lam)
    # Deviation: the NN sees s / input_scale (s in metres would leave phi constant), see Notes
    phi = hidden(V, s / in_scale)  # Eq. (5.9), paper 3
    f_hat = nn_output(W_hat, phi)  # Eq. (5.10), paper 3
    zeta_e = zeta - zeta_d
    tau = f_hat + g / (omega * omega) - kv * r + kf * zeta_e  # Eq. (5.13), paper 3
    return tau, r, phi, f_hat


@kernel
def nn_force_update_k(W_hat, phi, r, F, dt):
    """``W_hat - dt F phi r^T``: Eq. (5.15), paper 3, forward Euler over one sample."""
    n, m = W_hat.shape
    W = W_hat.copy()
    for j in range(n):
        for i in range(m):
            W[j, i] -= dt * F * phi[j] * r[i]  # Eq. (5.15), paper 3
    return W


def init(config: NNForceConfig, rng: np.random.Generator) -> NNForceState:
    """``W_hat = 0`` and ``V`` drawn once from ``rng`` (Sec. V, paper 3: input weights random, held)."""
    V = random_input_weights(rng, 3, config.n_hidden, config.v_scale)
    return NNForceState(W_hat=np.zeros((config.n_hidden, 3)), V=V)


def step(config: NNForceConfig, state: NNForceState, y: NDArray[np.float64],
         r: NDArray[np.float64]) -> tuple[NNForceState, NDArray[np.float64], dict[str, NDArray[np.float64]]]:
    """One control sample: ``tau`` from (5.13) at the current weights, then the update (5.15).

    Parameters
    ----------
    config : NNForceConfig
    state : NNForceState
    y : ndarray, shape (7,)
        Measurement ``[x_s, y_s, z_s, x_s', y_s', z_s', zeta_z]`` [m, m/s, m].
    r : ndarray, shape (9,)
        Reference ``[s_d, s_d', s_d'']`` [m, m/s, m/s^2] (drift embedded by the caller).

    Returns
    -------
    state, u, signals
        New state, ``tau`` (3,) [m], and ``{"r", "f_hat", "norm_W"}``.
    """
    s, s_dot, zeta, s_d, sd_dot, sd_ddot = split_measurement("nn_force.step", y, r)
    om, q, lam, kv, kf, sc = config.arrays()
    tau, rr, phi, f_hat = nn_force_control_k(state.W_hat, state.V, s, s_dot, s_d, sd_dot, sd_ddot, zeta,
                                             config.zeta_d, om, q, lam, kv, kf, sc)
    W = nn_force_update_k(state.W_hat, phi, rr, config.learning_rate, config.dt)
    return NNForceState(W_hat=W, V=state.V), tau, {"r": rr, "f_hat": f_hat, "norm_W": np.array(np.linalg.norm(W))}


def expected_feature_power(n_hidden: int, v_scale: float = 1.0) -> float:
    """``E ||phi||^2`` at ``s = 0`` for ``V ~ U(-v, v)``: ``n (1 - tanh(v) / v)``.

    At ``s = 0`` only the bias row acts: ``phi_j = tanh(b_j)``, ``b_j ~ U(-v, v)``, and
    ``E tanh^2(b) = (1/v) int_0^v tanh^2 = 1 - tanh(v) / v``.
    """
    if not (n_hidden >= 1 and v_scale > 0):
        raise ConfigError(f"expected_feature_power: need n_hidden >= 1 and v_scale > 0, got {n_hidden}, {v_scale}.")
    return n_hidden * (1.0 - np.tanh(v_scale) / v_scale)


def band_gains(*, omega: tuple[float, float, float], lam: float, n_hidden: int, v_scale: float, speed: float,
               band: float, feature_power: float | None = None) -> tuple[float, tuple[float, float, float]]:
    """``(F, K_v)`` from a ramp-lag requirement and a critically damped adaptation loop (our design rule).

    Parameters
    ----------
    omega : (3,)  [rad/s]
        Stage resonances.
    lam : float  [1/s]
        ``Lambda``.
    n_hidden : int
    v_scale : float
        NN input-weight range.
    speed : float  [m/s]
        Push speed (the rate at which ``f(s) ~ s`` changes).
    band : float  [m]
        Allowed steady tracking lag.
    feature_power : float, optional
        ``||phi||^2`` to design with (e.g. at the start point with the drawn ``V``);
        default :func:`expected_feature_power`.

    Returns
    -------
    F : float
        Learning rate.
    K_v : (3,)  [s]

    Notes
    -----
    Linearising (5.14)-(5.15) with a slowly varying ``phi`` (``c = F ||phi||^2``):
    ``r' = -w^2 (K_v r + f_tilde)``, ``f_tilde' = c r + f'``. A ramp ``f' = v`` leaves the lag
    ``e = v / (c Lambda)``; ``e <= band`` gives ``c = v / (band Lambda)``. The loop polynomial
    ``s^2 + w^2 K_v s + w^2 c`` is critically damped for ``K_v = 2 sqrt(c) / w``.
    """
    if not (speed > 0 and band > 0 and lam > 0):
        raise ConfigError(f"band_gains: speed, band and lam must be > 0, got {speed}, {band}, {lam}.")
    c = speed / (band * lam)
    power = expected_feature_power(n_hidden, v_scale) if feature_power is None else float(feature_power)
    if not power > 0:
        raise ConfigError(f"band_gains: feature_power must be > 0, got {power}.")
    F = c / power
    kv = tuple(float(2.0 * np.sqrt(c) / w) for w in omega)
    return float(F), kv  # type: ignore[return-value]
