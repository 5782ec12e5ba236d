"""NN state observers for the output-feedback controller of paper 5, Sec. IV.

Two kinds, one interface (kernels ``obs_predict_correct`` at the start of step
k and ``obs_learn`` once u(k) is known):

- ``kind = "as_printed"``: Eq. (36), paper 5: ``x1^(k) = x2^(k-1)``,
  ``x2^(k) = W_o^T(k-1) phi_o(z^(k-1))`` with ``z^ = [x1^, x2^, u]``, tuned by
  Eq. (52): ``W_o(k+1) = W_o(k) - alpha_o phi_o(z^(k)) (W_o^T phi_o(z^(k)) + l2 x1~(k))^T``,
  ``x1~ = x1^ - y``. In the coordinates of (1) (``x2 = y + T y'``).
- ``kind = "residual"`` (Deviation): Eq. (36) has no output injection, and (52)
  drives x_n^ toward -l2 x1~ rather than toward the state; as printed it
  diverged in every trial we ran. Our observer predicts with a double
  integrator in physical coordinates ``[y^, v^]`` and lets the NN learn only the
  residual acceleration ``a = b0 u + W_o^T phi_o([y^, v^, u])``:
  ``y^- = y^ + T v^ + T^2/2 a``, ``v^- = v^ + T a``, innovation ``nu = y - y^-``,
  correction ``y^ = y^- + L1 nu``, ``v^ = v^- + L2 nu / T`` (an alpha-beta
  filter, stable for 0 < L1 < 2, 0 < L2 < 4 - 2 L1; Kalata 1984), and a
  normalised LMS update of W_o on the acceleration error ``2 nu / T^2``.
  ``b0`` is a nominal input gain (default 1: the observer knows how a unit
  input accelerates the plant, not f(x)).

Symbols: ``m`` outputs, ``n_o`` hidden units, ``W_o`` (n_o, m), ``V_o`` (3m + 1, n_o).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.nn.approximator import hidden, nn_output, random_input_weights

__all__ = ["NNObserverConfig", "NNObserverState", "init", "estimate", "learn", "obs_predict_correct", "obs_learn",
           "obs_outputs", "KINDS", "ObserverHyper"]

KINDS = {"as_printed": 0, "residual": 1}


class ObserverHyper(NamedTuple):
    """The observer settings its kernels read (:meth:`NNObserverConfig.hyper`), Sec. IV, paper 5."""

    kind: int  # KINDS: 0 as printed, 1 residual
    alpha_o: float  # learning rate, Eq. (52), paper 5
    l2: float  # design gain l_2, Eq. (52), paper 5
    L1: float  # position injection gain (residual)
    L2: float  # velocity injection gain (residual)
    b0: float  # nominal input gain (residual)
    dt: float  # [s] sample time T
    wrap: bool  # wrap the innovation to [-pi, pi)


@dataclass(frozen=True, slots=True, kw_only=True)
class NNObserverConfig:
    """Observer parameters (defaults: Table 1, paper 5, pendulum)."""

    m: int = 1
    dt: float = 0.05  # [s], Sec. V.A, paper 5
    kind: Literal["as_printed", "residual"] = "as_printed"
    n_o: int = 5  # hidden units, Table 1, paper 5
    alpha_o: float = 0.8  # observer gain, Table 1, paper 5
    l2: float = 0.5  # design gain l_2, Table 1, paper 5
    L1: float = 0.5  # position injection gain (kind="residual")
    L2: float = 0.2  # velocity injection gain (kind="residual")
    b0: float = 1.0  # nominal input gain [(unit of y'') / (unit of u)] (kind="residual")
    wrap_angle: bool = False
    v_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"NNObserverConfig: kind must be one of {list(KINDS)}, got {self.kind!r}.")
        if not self.dt > 0:
            raise ConfigError(f"NNObserverConfig: `dt` must be > 0 s, got {self.dt}.")
        if self.kind == "residual" and not (0 < self.L1 < 2 and 0 < self.L2 < 4 - 2 * self.L1):
            raise ConfigError(f"NNObserverConfig: need 0 < L1 < 2 and 0 < L2 < 4 - 2 L1, got L1={self.L1}, L2={self.L2}.")

    def hyper(self) -> ObserverHyper:
        """The settings, by name, for the kernels."""
        return ObserverHyper(kind=KINDS[self.kind], alpha_o=float(self.alpha_o), l2=float(self.l2),
                             L1=float(self.L1), L2=float(self.L2), b0=float(self.b0), dt=float(self.dt),
                             wrap=bool(self.wrap_angle))


@dataclass(frozen=True, slots=True, kw_only=True)
class NNObserverState:
    """Observer state: estimate, fixed V_o, tuned W_o and z^(k-1)."""

    xhat: NDArray[np.float64]  # (2m,): [x1^, x2^] (as printed) or [y^, v^] (residual)
    Vo: NDArray[np.float64]
    Wo: NDArray[np.float64]
    zprev: NDArray[np.float64]  # (3m,): [xhat(k-1), u(k-1)]


def init(config: NNObserverConfig, rng: np.random.Generator, y0: NDArray[np.float64]) -> NNObserverState:
    """Start from the first measurement with zero velocity; W_o = 0 (Remark 2, paper 5)."""
    m = config.m
    y0 = np.asarray(y0, dtype=float)
    xhat = np.concatenate([y0, y0]) if config.kind == "as_printed" else np.concatenate([y0, np.zeros(m)])
    return NNObserverState(xhat=xhat, Vo=random_input_weights(rng, 3 * m, config.n_o, config.v_scale),
                           Wo=np.zeros((config.n_o, m)), zprev=np.concatenate([xhat, np.zeros(m)]))


@kernel
def obs_predict_correct(hpo, Vo, Wo, xhat, zprev, y):
    """Estimate x(k) from x^(k-1), u(k-1) (in ``zprev``) and y(k); updates ``xhat`` (and W_o for kind residual)."""
    kind = hpo.kind
    m = y.shape[0]
    phi = hidden(Vo, zprev)
    out = nn_output(Wo, phi)
    if kind == 0:
        for i in range(m):
            xhat[i] = zprev[m + i]  # Eq. (36), paper 5: x1^(k) = x2^(k-1)
            xhat[m + i] = out[i]  # Eq. (36), paper 5: x2^(k) = W_o^T phi_o(z^(k-1))
        return
    alpha_o, L1, L2, b0, dt, wrap = hpo.alpha_o, hpo.L1, hpo.L2, hpo.b0, hpo.dt, hpo.wrap
    pn = 1.0
    for j in range(phi.shape[0]):
        pn += phi[j] * phi[j]
    for i in range(m):
        a = b0 * zprev[2 * m + i] + out[i]  # Deviation: residual NN on a double-integrator prediction
        yp = zprev[i] + dt * zprev[m + i] + 0.5 * dt * dt * a
        vp = zprev[m + i] + dt * a
        nu = y[i] - yp
        if wrap:
            nu = (nu + np.pi) % (2.0 * np.pi) - np.pi
        xhat[i] = yp + L1 * nu
        xhat[m + i] = vp + L2 * nu / dt
        gain = alpha_o * (2.0 * nu / (dt * dt)) / pn  # normalised LMS on the acceleration error
        for j in range(phi.shape[0]):
            Wo[j, i] += gain * phi[j]


@kernel
def obs_learn(hpo, Vo, Wo, xhat, zprev, y, u):
    """After u(k): Eq. (52), paper 5 (kind as printed); then store z^(k) = [x^(k), u(k)] in ``zprev``."""
    kind = hpo.kind
    m = y.shape[0]
    n = xhat.shape[0]
    for i in range(n):
        zprev[i] = xhat[i]
    for i in range(m):
        zprev[n + i] = u[i]
    if kind == 0:
        alpha_o, l2 = hpo.alpha_o, hpo.l2
        phi = hidden(Vo, zprev)
        out = nn_output(Wo, phi)
        for i in range(m):
            err = out[i] + l2 * (xhat[i] - y[i])  # Eq. (52), paper 5: W_o^T phi_o(z^(k)) + l2 x1~(k)
            for j in range(phi.shape[0]):
                Wo[j, i] -= alpha_o * phi[j] * err  # Eq. (52), paper 5


@kernel
def obs_outputs(hpo, xhat):
    """Estimated positions and velocities ``(y^, v^)`` in physical coordinates."""
    m = xhat.shape[0] // 2
    yh = xhat[:m].copy()
    vh = xhat[m:].copy()
    if hpo.kind == 0:
        for i in range(m):
            vh[i] = (xhat[m + i] - xhat[i]) / hpo.dt  # x2 = y + T y'  ->  y' = (x2 - x1) / T
    return yh, vh


def _copy(state: NNObserverState) -> NNObserverState:
    return NNObserverState(xhat=state.xhat.copy(), Vo=state.Vo, Wo=state.Wo.copy(), zprev=state.zprev.copy())


def estimate(config: NNObserverConfig, state: NNObserverState,
             y: NDArray[np.float64]) -> tuple[NNObserverState, NDArray[np.float64], NDArray[np.float64]]:
    """Step k, before the control: the new state and the estimated positions and velocities ``(y^, v^)``.

    The input state is not modified. Call :func:`learn` once u(k) is known.
    """
    new = _copy(state)
    hpo = config.hyper()
    obs_predict_correct(hpo, new.Vo, new.Wo, new.xhat, new.zprev, np.asarray(y, dtype=float))
    yh, vh = obs_outputs(hpo, new.xhat)
    return new, yh, vh


def learn(config: NNObserverConfig, state: NNObserverState, y: NDArray[np.float64],
          u: NDArray[np.float64]) -> NNObserverState:
    """Step k, after the control: Eq. (52), paper 5 (kind as printed) and z^(k) = [x^(k), u(k)]; a new state."""
    new = _copy(state)
    obs_learn(config.hyper(), new.Vo, new.Wo, new.xhat, new.zprev, np.asarray(y, dtype=float),
              np.asarray(u, dtype=float))
    return new
