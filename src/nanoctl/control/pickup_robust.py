"""The robust saturated pick-up controller, Eqs. (5.15), (5.20)-(5.24), paper 1.

tau = -F_hat(X) - Lambda D_2_dot - k_v r -/+ v_1          (5.15)
v   = sat(tau, v_max)                                      (5.20)
e_Delta_dot = -k_v e_Delta + Delta_u, Delta_u = v - tau    (5.21)
e_u = r - e_Delta                                          (5.22)
v_1 = -e_u F_M / |e_u| (|e_u| >= beta), -e_u F_M / beta (|e_u| < beta), 0 when saturated   (5.24)

with the simulation section's estimate ``F_hat = (F_bs^VdW - F_bp^VdW) / m_b``
and ``F_M = F_hat / 10``, ``beta = 0.1 um`` (Sec. VI, paper 1).

Symbols: ``tau`` desired control [m/s^2]; ``v_max`` actuator bound [m/s^2];
``e_Delta`` auxiliary state [m/s]; ``F_M`` uncertainty bound [m/s^2].

Notes
-----
Choices the paper leaves open, each a ``RobustConfig`` field:

- ``fhat_form``. Sec. VI prints ``F_hat = A_bs R_b / (6 m_b) (1/D_1 - 1/(6 D_2))``,
  dimensionally wrong (Deviation: a typo). ``"inverse_square"`` (default) is
  the printed left-hand side, ``(F_bs^VdW - F_bp^VdW)/m_b`` with (3.1) and the
  printed single constant ``A_bs``: ``A_bs R_b/(6 m_b) (1/D_1^2 - 1/D_2^2)``;
  ``"printed"`` is the printed right-hand side literally; ``"model"`` uses
  each interface's own Hamaker constant (``A_bs`` and ``A_bp``). Gaps are
  floored at ``D_0``.
- ``v1_sign``. (5.15) subtracts ``v_1`` but (5.17) and the proof (5.27) add it
  (only ``+v_1`` with (5.24) makes ``L_dot <= -k_v e_u^2``). ``"proof"``
  (default) adds, ``"printed"`` subtracts. Deviation from the printed (5.15).
- ``saturation_test``. (5.24) switches on ``|tau| <= v_max`` but ``tau`` contains
  ``v_1``. ``"nominal"`` (default) tests ``tau`` without ``v_1``; ``"previous"``
  the previous step's ``tau``; ``"with_v1"`` computes ``tau`` with ``v_1`` and
  drops ``v_1`` if that saturates.
- Deviation: ``F_M = |F_hat| / 10`` (a bound must be >= 0; Sec. VI prints ``F_hat/10``).
- Deviation: ``beta`` is printed as 0.1 um but is compared with ``e_u`` [m/s]; we use 1e-7 m/s.
- ``v_max`` is not given: 1000 m/s^2 (``F_ext`` <= 10 mN, 100 probe weights), our choice.
- (5.21) is integrated exactly over the sample (``Delta_u`` held): ``e_Delta+ =
  exp(-k_v dt) e_Delta + (1 - exp(-k_v dt)) Delta_u / k_v``.

Signals: ``[r, e_u, v_1, F_hat]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.control.pickup_gains import PickupGains, RobustGains, pickup_gains
from nanoctl.control.pickup_pd import (
    FilteredErrorHeader,
    check_header,
    errors_k,
    signals_k,
)
from nanoctl.errors import ConfigError
from nanoctl.physics.adhesion import AdhesionEnvironment

_ENV = AdhesionEnvironment()

__all__ = ["RobustConfig", "RobustState", "init", "step", "step_k", "f_hat_k", "FHAT_FORMS", "V1_SIGNS",
           "SATURATION_TESTS"]

FHAT_FORMS = ("inverse_square", "printed", "model")
V1_SIGNS = ("proof", "printed")
SATURATION_TESTS = ("nominal", "previous", "with_v1")


@kernel
def f_hat_k(form, D1, D2, A_bs, A_bp, R_b, m_b, D0):
    """The fixed estimate ``F_hat(X)`` of Sec. VI, paper 1 [m/s^2]; ``form`` 0/1/2 as ``FHAT_FORMS``."""
    D1c = max(D1, D0)
    D2c = max(D2, D0)
    if form == 0:
        # Sec. VI, paper 1: F_hat = (F_bs^VdW - F_bp^VdW)/m_b with (3.1) and the printed A_bs
        return A_bs * R_b / (6.0 * m_b) * (1.0 / (D1c * D1c) - 1.0 / (D2c * D2c))
    if form == 1:
        # Sec. VI, paper 1, right-hand side as printed (a typo, see Notes)
        return A_bs * R_b / (6.0 * m_b) * (1.0 / D1c - 1.0 / (6.0 * D2c))
    return (A_bs * R_b / (6.0 * D1c * D1c) - A_bp * R_b / (6.0 * D2c * D2c)) / m_b


@dataclass(frozen=True, slots=True, kw_only=True)
class RobustConfig(FilteredErrorHeader):
    """Robust saturated controller (Sec. V.B and VI, paper 1)."""

    m_b: float = 1e-7  # [kg], Sec. VI, paper 1
    hamaker_bs: float = _ENV.hamaker_bs  # [J], the plant's nominal A_bs (physics.adhesion)
    hamaker_bp: float = _ENV.hamaker_bp  # [J], the plant's nominal A_bp (used by fhat_form="model")
    v_max: float = 1000.0  # [m/s^2], our choice (Notes)
    # Deviation: Sec. VI prints beta = 0.1 um, but (5.24) compares it with e_u [m/s]; we take 1e-7 m/s.
    beta: float = 0.1e-6  # [m/s], Sec. VI, paper 1 ("0.1 um")
    bound_ratio: float = 0.1  # [-], F_M = |F_hat| / 10, Sec. VI, paper 1
    fhat_form: str = "inverse_square"
    v1_sign: str = "proof"
    saturation_test: str = "nominal"

    def __post_init__(self) -> None:
        check_header(self.sample_time, self.Lambda, self.kv, self.R_b, self.theta, self.m_p, "RobustConfig")
        for name in ("m_b", "v_max", "beta"):
            v = getattr(self, name)
            if not v > 0:
                raise ConfigError(f"RobustConfig: `{name}` must be > 0, got {v}.")
        if not (self.bound_ratio >= 0 and self.hamaker_bs >= 0 and self.hamaker_bp >= 0):
            raise ConfigError("RobustConfig: `bound_ratio`, `hamaker_bs`, `hamaker_bp` must be >= 0.")
        for name, allowed in (("fhat_form", FHAT_FORMS), ("v1_sign", V1_SIGNS), ("saturation_test", SATURATION_TESTS)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f"RobustConfig: `{name}` must be one of {allowed}, got {getattr(self, name)!r}.")

    def gains(self) -> PickupGains:
        """The named gains of the compiled step: the head and ``robust``."""
        return pickup_gains(self, robust=RobustGains(
            m_b=float(self.m_b), A_bs=float(self.hamaker_bs), A_bp=float(self.hamaker_bp), v_max=float(self.v_max),
            beta=float(self.beta), bound_ratio=float(self.bound_ratio), fhat_form=FHAT_FORMS.index(self.fhat_form),
            v1_sign=1.0 if self.v1_sign == "proof" else -1.0,
            saturation_test=SATURATION_TESTS.index(self.saturation_test)))


@dataclass(frozen=True, slots=True, kw_only=True)
class RobustState:
    """``e_Delta`` of (5.21) [m/s] and the previous ``tau`` [m/s^2]."""

    e_delta: float = 0.0
    tau_prev: float = 0.0

    def as_array(self) -> NDArray[np.float64]:
        """``[e_Delta, tau_prev]``."""
        return np.array([self.e_delta, self.tau_prev])


@kernel
def step_k(c, s, y, D0):
    """One robust-controller step; returns ``(s_new, v, [r, e_u, v_1, F_hat])``."""
    h, g = c.head, c.robust
    D2, D2d, e, r = errors_k(h, y, D0)
    Fh = f_hat_k(g.fhat_form, y[2], D2, g.A_bs, g.A_bp, h.R_b, g.m_b, D0)
    FM = abs(Fh) * g.bound_ratio  # Sec. VI, paper 1: F_M = F_hat / 10 (Deviation: |F_hat|)
    tau0 = -Fh - h.Lambda * D2d - h.kv * r  # Eq. (5.15), paper 1, without v_1
    e_u = r - s[0]  # Eq. (5.22), paper 1
    if abs(e_u) >= g.beta:
        v1 = -e_u * FM / abs(e_u)  # Eq. (5.24), paper 1, |e_u| >= beta
    else:
        v1 = -e_u * FM / g.beta  # Eq. (5.24), paper 1, |e_u| < beta
    if g.saturation_test == 0:
        tsat = abs(tau0)
    elif g.saturation_test == 1:
        tsat = abs(s[1])
    else:
        tsat = abs(tau0 + g.v1_sign * v1)
    if tsat > g.v_max:
        v1 = 0.0  # Eq. (5.24), paper 1, saturated case
    tau = tau0 + g.v1_sign * v1  # Eq. (5.15), paper 1 (sign: Notes)
    v = min(max(tau, -g.v_max), g.v_max)  # Eq. (5.20), paper 1
    du = v - tau
    a = np.exp(-h.kv * h.dt)
    if h.kv > 0.0:
        ed = a * s[0] + (1.0 - a) / h.kv * du  # Eq. (5.21), paper 1, exact over the held sample
    else:
        ed = s[0] + h.dt * du
    s_new = np.empty(2)
    s_new[0] = ed
    s_new[1] = tau
    return s_new, v, signals_k(r, e_u, v1, Fh)


def init(config: RobustConfig, rng: np.random.Generator | None = None) -> RobustState:
    """``e_Delta(0) = 0`` (the paper gives no initial value; zero is the natural one)."""
    return RobustState()


def step(config: RobustConfig, state: RobustState, y: NDArray[np.float64], r: float) -> tuple[RobustState, float, dict[str, float]]:
    """One control step; ``r`` is the reference gap ``D_0`` [m]; returns ``v`` [m/s^2]."""
    s, v, sig = step_k(config.gains(), state.as_array(), np.asarray(y, dtype=float), float(r))
    return (RobustState(e_delta=float(s[0]), tau_prev=float(s[1])), float(v),
            {"r": float(sig[0]), "e_u": float(sig[1]), "v1": float(sig[2]), "F_hat": float(sig[3])})

