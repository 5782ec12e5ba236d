"""Online adaptive-critic (neural HDP) controller for affine discrete-time systems, paper 5.

State feedback, Sec. III, paper 5: an action NN gives the control, Eq. (9),
``u(k) = W_a^T phi_a(V_a^T s(k))``, tuned by Eq. (28),
``W_a(k+1) = W_a(k) - alpha_a phi_a(s(k)) (e_n(k+1) - l1 e_n(k) + Jbar(k))^T``;
a critic NN estimates the cost-to-go, Eq. (16), ``J(k) = W_c^T phi_c(V_c^T x(k))``,
tuned by Eq. (24), ``W_c(k+1) = W_c(k) - alpha_c gamma phi_c(x(k)) e_c(k)`` with
the Bellman error Eq. (15), ``e_c(k) = gamma J(k) - J(k-1) + r(k)``, and the
immediate cost Eq. (3), ``r(k) = e(k)^T Q e(k) + u(k)^T R u(k)``.

The same code serves every plant written in the affine form (1), paper 5:
the pendulum and the two-link arm of paper 5 and the AFM stage of paper 4.
The plant enters only through the *error mapping* from the measured
positions/velocities to the form (1):

- ``mapping = "as_printed"``: ``x1 = y``, ``x2 = y + T y'`` (so ``x1(k+1) ~ x2(k)``),
  ``e_n = x2 - y_d(k+1)``, action input ``s = [x1, x2, y_d(k), y_d(k+2)]``
  (Eq. (8), paper 5, n = 2), critic input ``x = [x1, x2]``.
- ``mapping = "filtered"`` (Deviation, see below): ``e_n = (y - y_d) + lambda (y' - y_d')``,
  ``s = [y, y', y_d, y_d']``, critic input ``[y - y_d, y' - y_d']``.

Symbols: ``m`` outputs, ``n_a``/``n_c`` hidden units, ``W_a`` (n_a, m), ``W_c`` (n_c,),
``V_a``/``V_c`` fixed random input weights (bias row last), ``l1`` design gain,
``gamma`` discount, ``Jbar = [J, ..., J]`` (m).

Deviations (configurable, all listed in the report):

- Deviation: critic update. Eq. (24) steps only along ``gamma phi_c(x(k))``;
  in effect it drives J(k) to (J(k-1) - r(k)) / gamma, a recursion of gain
  1/gamma = 2 at the paper's gamma = 0.5, and diverges. ``critic_rule =
  "residual_gradient"`` uses the full gradient of E_c = e_c^2 / 2, Eq. (20),
  with respect to the weights in both J(k) and J(k-1):
  ``W_c -= alpha_c (gamma phi_c(k) - phi_c(k-1)) e_c`` (Baird 1995).
- Deviation: ``jbar_weight`` scales the Jbar term of Eq. (28) (1 as printed).
  Jbar > 0 always biases the control by about J / g and feeds on itself
  through R u^2 in r(k); the working controller keeps a small weight.
- Deviation: ``mapping = "filtered"``. Taken literally (x2 = theta + T omega)
  g(x) is of order T^2 and u_d of Eq. (7) asks for near-deadbeat tracking
  (hundreds of N m for the pendulum); the filtered error e = y + lambda y'
  has g of order lambda T and a bounded u_d.
- Deviation: ``anti_windup``: while the applied control is saturated and the
  tuning error pushes further into saturation, the action update (28) is
  skipped (conditional integration, Astrom & Hagglund 1995, Sec. 3.5). The
  paper has no actuator bound.
- Deviation: ``kv``: an optional fixed feedback ``-kv e_n`` added to the action
  NN output (the structure of the filtered-error NN controllers of Lewis,
  Jagannathan & Yesildirek 1999, Ch. 4: u = W^T phi + K_v r). With kv = 0
  (as printed) the action NN alone must hold the two-link arm against
  gravity from zero weights and the arm falls before the NN has learned; the
  fixed term keeps the loop stable while the NN learns the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.nn.approximator import hidden_into, random_input_weights

__all__ = ["AdaptiveCriticConfig", "AdaptiveCriticState", "init", "step", "ac_features", "ac_features_into",
           "ac_act_and_learn",
           "MAPPINGS", "CRITIC_RULES", "CriticMap", "CriticHyper"]

MAPPINGS = {"as_printed": 0, "filtered": 1}
CRITIC_RULES = {"as_printed": 0, "residual_gradient": 1}


class CriticMap(NamedTuple):
    """The feature map the kernels read (:meth:`AdaptiveCriticConfig.map_params`), Eq. (1), (5) and (8), paper 5."""

    mapping: int  # MAPPINGS: 0 as printed, 1 the filtered error
    lam: float  # [s] lambda of the filtered error
    dt: float  # [s] sample time T
    wrap: bool  # wrap the position error to [-pi, pi)


class CriticHyper(NamedTuple):
    """The learning settings the kernels read (:meth:`AdaptiveCriticConfig.hyper`), Sec. III, paper 5."""

    alpha_a: float  # action rate, Eq. (28), paper 5
    alpha_c: float  # critic rate, Eq. (24), paper 5
    gamma: float  # discount, Eq. (2), paper 5
    l1: float  # Eq. (28), paper 5
    Q: float  # stage cost weights, Eq. (3), paper 5
    R: float
    jbar_weight: float  # weight of J in (28) (1 as printed)
    critic_rule: int  # CRITIC_RULES: 0 as printed, 1 residual gradient
    anti_windup: bool
    kv: float  # damping of the filtered-error mapping


@dataclass(frozen=True, slots=True, kw_only=True)
class AdaptiveCriticConfig:
    """Parameters of the adaptive-critic controller (defaults: Table 1, paper 5, pendulum)."""

    m: int = 1  # number of outputs/inputs [-]
    dt: float = 0.05  # [s], sample time T, Sec. V.A, paper 5
    n_a: int = 10  # action hidden units, Table 1, paper 5
    n_c: int = 10  # critic hidden units, Table 1, paper 5
    alpha_a: float = 0.1  # action gain, Table 1, paper 5
    alpha_c: float = 0.01  # critic gain, Table 1, paper 5
    gamma: float = 0.5  # discount, Table 1, paper 5
    l1: float = 0.1  # design gain l_1, Table 1, paper 5
    Q: float = 0.1  # output-error weight, Table 1, paper 5
    R: float = 0.1  # control weight, Table 1, paper 5
    mapping: Literal["as_printed", "filtered"] = "as_printed"
    lam: float = 0.5  # [s], filtered-error time constant (mapping="filtered" only)
    wrap_angle: bool = False  # wrap the measured position to [-pi, pi) (pendulum angle)
    critic_rule: Literal["as_printed", "residual_gradient"] = "as_printed"
    jbar_weight: float = 1.0  # weight of Jbar in Eq. (28), 1 as printed
    anti_windup: bool = False
    kv: float = 0.0  # [input unit / error unit], fixed feedback -kv e_n added to the action NN (0 as printed)
    u_max: tuple[float, ...] = (np.inf,)  # [input units], actuator bound per channel (inf = none)
    v_scale: float = 1.0  # V ~ U(-v_scale, v_scale)

    def __post_init__(self) -> None:
        if self.m < 1 or self.n_a < 1 or self.n_c < 1:
            raise ConfigError(f"AdaptiveCriticConfig: m, n_a, n_c must be >= 1, got {self.m}, {self.n_a}, {self.n_c}.")
        if not self.dt > 0:
            raise ConfigError(f"AdaptiveCriticConfig: `dt` must be > 0 s, got {self.dt}.")
        if not 0 <= self.gamma <= 1:
            raise ConfigError(f"AdaptiveCriticConfig: `gamma` must be in [0, 1] (Eq. (2), paper 5), got {self.gamma}.")
        if self.alpha_a < 0 or self.alpha_c < 0:
            raise ConfigError(f"AdaptiveCriticConfig: gains must be >= 0, got alpha_a={self.alpha_a}, alpha_c={self.alpha_c}.")
        if self.Q < 0 or self.R < 0:
            raise ConfigError(f"AdaptiveCriticConfig: Q and R must be >= 0, got {self.Q}, {self.R}.")
        if self.mapping not in MAPPINGS:
            raise ConfigError(f"AdaptiveCriticConfig: mapping must be one of {list(MAPPINGS)}, got {self.mapping!r}.")
        if self.critic_rule not in CRITIC_RULES:
            raise ConfigError(f"AdaptiveCriticConfig: critic_rule must be one of {list(CRITIC_RULES)}, got {self.critic_rule!r}.")
        if len(self.u_max) not in (1, self.m):
            raise ConfigError(f"AdaptiveCriticConfig: u_max needs 1 or m={self.m} entries, got {len(self.u_max)}.")
        if self.mapping == "filtered" and not self.lam > 0:
            raise ConfigError(f"AdaptiveCriticConfig: `lam` must be > 0 s, got {self.lam}.")

    @property
    def n_action_inputs(self) -> int:
        """Length of s(k): (n + 2) m with n = 2 (Eq. (8), paper 5)."""
        return 4 * self.m

    @property
    def n_critic_inputs(self) -> int:
        """Length of the critic input: n m with n = 2."""
        return 2 * self.m

    def map_params(self) -> CriticMap:
        """The feature map's settings, by name, for the kernels."""
        return CriticMap(mapping=MAPPINGS[self.mapping], lam=float(self.lam), dt=float(self.dt),
                         wrap=bool(self.wrap_angle))

    def hyper(self) -> CriticHyper:
        """The learning settings, by name, for the kernels."""
        return CriticHyper(alpha_a=float(self.alpha_a), alpha_c=float(self.alpha_c), gamma=float(self.gamma),
                           l1=float(self.l1), Q=float(self.Q), R=float(self.R), jbar_weight=float(self.jbar_weight),
                           critic_rule=CRITIC_RULES[self.critic_rule], anti_windup=bool(self.anti_windup),
                           kv=float(self.kv))

    def u_bound(self) -> NDArray[np.float64]:
        """Bound per channel as an array of length m."""
        b = np.asarray(self.u_max, dtype=float)
        return np.full(self.m, b[0]) if b.size == 1 else b

    def with_(self, **changes) -> "AdaptiveCriticConfig":
        """``dataclasses.replace`` shorthand."""
        return replace(self, **changes)


@dataclass(frozen=True, slots=True, kw_only=True)
class AdaptiveCriticState:
    """Explicit controller state: fixed V's, tuned W's and the memory of step k-1."""

    Va: NDArray[np.float64]  # (4m + 1, n_a), fixed
    Vc: NDArray[np.float64]  # (2m + 1, n_c), fixed
    Wa: NDArray[np.float64]  # (n_a, m), tuned by Eq. (28), paper 5
    Wc: NDArray[np.float64]  # (n_c,), tuned by Eq. (24), paper 5
    phi_a_prev: NDArray[np.float64]  # phi_a(s(k-1))
    phi_c_prev: NDArray[np.float64]  # phi_c(x(k-1))
    e_prev: NDArray[np.float64]  # e_n(k-1)
    u_prev: NDArray[np.float64]  # unsaturated action output at k-1
    mem: NDArray[np.float64]  # [J(k-1), started]


def init(config: AdaptiveCriticConfig, rng: np.random.Generator) -> AdaptiveCriticState:
    """Draw the fixed input weights; output weights start at zero (Remark 2, paper 5)."""
    m = config.m
    return AdaptiveCriticState(
        Va=random_input_weights(rng, config.n_action_inputs, config.n_a, config.v_scale),
        Vc=random_input_weights(rng, config.n_critic_inputs, config.n_c, config.v_scale),
        Wa=np.zeros((config.n_a, m)), Wc=np.zeros(config.n_c),
        phi_a_prev=np.zeros(config.n_a), phi_c_prev=np.zeros(config.n_c),
        e_prev=np.zeros(m), u_prev=np.zeros(m), mem=np.zeros(2))


@kernel(inline=True)
def ac_features_into(mp, y, v, ref, s, xc, e_n, e_y):
    """Map measured positions ``y`` and velocities ``v`` (m each) to the affine form (1), paper 5, in place.

    ``ref = [y_d(k), y_d'(k), y_d(k+1), y_d(k+2)]`` stacked (4m). Writes the action
    input ``s`` (4m), the critic input ``xc`` (2m), the error of the last state
    ``e_n(k)`` (Eq. (5), paper 5) and the output error ``e_y = y - y_d`` used in r(k).
    """
    m = y.shape[0]
    mapping, lam, dt, wrap = mp.mapping, mp.lam, mp.dt, mp.wrap
    for i in range(m):
        yd, vd, yd1, yd2 = ref[i], ref[m + i], ref[2 * m + i], ref[3 * m + i]
        ey = y[i] - yd
        if wrap:
            ey = (ey + np.pi) % (2.0 * np.pi) - np.pi
        e_y[i] = ey
        if mapping == 0:
            # Paper 5, Eq. (1) and (5) with n = 2: x1 = y, x2 = y + T y' ~ y(k+1), x_2d = y_d(k+1).
            x1 = yd + ey
            x2 = x1 + dt * v[i]
            e_n[i] = x2 - yd1  # Eq. (5), paper 5
            s[i], s[m + i], s[2 * m + i], s[3 * m + i] = x1, x2, yd, yd2  # Eq. (8), paper 5
            xc[i], xc[m + i] = x1, x2  # Eq. (16), paper 5: critic input x(k)
        else:
            # Deviation: filtered tracking error e = (y - y_d) + lam (y' - y_d'), see module docstring.
            e_n[i] = ey + lam * (v[i] - vd)
            s[i], s[m + i], s[2 * m + i], s[3 * m + i] = yd + ey, v[i], yd, vd
            xc[i], xc[m + i] = ey, v[i] - vd


@kernel
def ac_features(mp, y, v, ref):
    """Allocating form of :func:`ac_features_into`: returns ``(s, xc, e_n, e_y)``."""
    m = y.shape[0]
    s = np.empty(4 * m)
    xc = np.empty(2 * m)
    e_n = np.empty(m)
    e_y = np.empty(m)
    ac_features_into(mp, y, v, ref, s, xc, e_n, e_y)
    return s, xc, e_n, e_y


@kernel(inline=True)
def ac_act_and_learn(hp, u_max, Va, Vc, Wa, Wc, phi_a_prev, phi_c_prev, e_prev, u_prev, mem, s, xc, e_n, e_y, u_out,
                     phi_c=None):
    """One controller step at time k, updating the weights and memories in place.

    Order: (28) with e_n(k) as the "e_n(k+1)" of step k-1; the control (9);
    the critic output (16), the cost (3), the Bellman error (15) and the
    critic update (24) (or its residual-gradient variant). Returns
    ``(J(k), r(k), e_c(k))`` and writes the applied (saturated) control to ``u_out``.
    ``phi_c`` (n_c), optional, is a work buffer for the critic's hidden layer (allocated when omitted).
    """
    alpha_a, alpha_c, gamma, l1, Q, R, jw = hp.alpha_a, hp.alpha_c, hp.gamma, hp.l1, hp.Q, hp.R, hp.jbar_weight
    rule = hp.critic_rule
    aw = hp.anti_windup
    kv = hp.kv
    m = e_n.shape[0]
    na = Wa.shape[0]
    nc = Wc.shape[0]
    started = mem[1] > 0.5
    J_prev = mem[0]
    if started:
        for i in range(m):
            err = e_n[i] - l1 * e_prev[i] + jw * J_prev  # Eq. (28), paper 5 (jw = 1 as printed)
            sat_hi = u_prev[i] >= u_max[i] and err < 0.0
            sat_lo = u_prev[i] <= -u_max[i] and err > 0.0
            if aw and (sat_hi or sat_lo):
                continue  # Deviation: conditional integration (anti-windup), see module docstring
            for j in range(na):
                Wa[j, i] -= alpha_a * phi_a_prev[j] * err  # Eq. (28), paper 5
    hidden_into(Va, s, phi_a_prev)  # phi_a(s(k)); the old one was used above
    if phi_c is None:
        phi_c = np.empty(nc)
    hidden_into(Vc, xc, phi_c)  # phi_c(x(k))
    for i in range(m):
        ui = -kv * e_n[i]  # Deviation: optional fixed feedback -kv e_n (kv = 0 as printed)
        for j in range(na):
            ui += Wa[j, i] * phi_a_prev[j]  # Eq. (9), paper 5: u = W_a^T phi_a(s(k))
        u_prev[i] = ui
        u_out[i] = min(max(ui, -u_max[i]), u_max[i])  # actuator bound (nanoctl.sim.saturation)
    J = 0.0
    for j in range(nc):
        J += Wc[j] * phi_c[j]  # Eq. (16), paper 5
    r = 0.0
    for i in range(m):
        r += Q * e_y[i] * e_y[i] + R * u_out[i] * u_out[i]  # Eq. (3), paper 5
    ec = 0.0
    if started:
        ec = gamma * J - J_prev + r  # Eq. (15), paper 5
        for j in range(nc):
            if rule == 0:
                Wc[j] -= alpha_c * gamma * phi_c[j] * ec  # Eq. (24), paper 5
            else:
                Wc[j] -= alpha_c * (gamma * phi_c[j] - phi_c_prev[j]) * ec  # Deviation: residual gradient of (20)
    for j in range(nc):
        phi_c_prev[j] = phi_c[j]
    for i in range(m):
        e_prev[i] = e_n[i]
    mem[0] = J
    mem[1] = 1.0
    return J, r, ec


def step(config: AdaptiveCriticConfig, state: AdaptiveCriticState, y: NDArray[np.float64],
         r: NDArray[np.float64]) -> tuple[AdaptiveCriticState, NDArray[np.float64], dict[str, float]]:
    """One step: measurement ``y = [positions (m), velocities (m)]``, reference
    ``r = [y_d(k), y_d'(k), y_d(k+1), y_d(k+2)]`` (4m). Returns the new state,
    the applied control and the signals ``J_hat``, ``cost_r``, ``e_c``, ``norm_Wa``, ``norm_Wc``.
    The input state is not modified.
    """
    m = config.m
    y = np.asarray(y, dtype=float)
    ref = np.asarray(r, dtype=float)
    s, xc, e_n, e_y = ac_features(config.map_params(), y[:m].copy(), y[m:2 * m].copy(), ref)
    new = AdaptiveCriticState(Va=state.Va, Vc=state.Vc, Wa=state.Wa.copy(), Wc=state.Wc.copy(),
                              phi_a_prev=state.phi_a_prev.copy(), phi_c_prev=state.phi_c_prev.copy(),
                              e_prev=state.e_prev.copy(), u_prev=state.u_prev.copy(), mem=state.mem.copy())
    u = np.zeros(m)
    J, cost_r, ec = ac_act_and_learn(config.hyper(), config.u_bound(), new.Va, new.Vc, new.Wa, new.Wc,
                                     new.phi_a_prev, new.phi_c_prev, new.e_prev, new.u_prev, new.mem,
                                     s, xc, e_n, e_y, u)
    return new, u, {"J_hat": J, "cost_r": cost_r, "e_c": ec, "e_n": e_n.copy(),
                    "norm_Wa": float(np.linalg.norm(new.Wa)), "norm_Wc": float(np.linalg.norm(new.Wc))}
