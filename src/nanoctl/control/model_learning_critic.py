"""Online model-learning adaptive critic for a control-affine pendulum-type plant (ours, not paper 5's scheme).

Paper 5 tunes an action NN along the critic's *value* (the J-bar term of
Eq. (28)); measured on the pendulum, that critic does not shape the action
(docs/paper5.md). This design keeps paper 5's setting, online learning in a
single trial from the first sample with no model and no offline phase, and
what it assumes known: the control-affine form (1) of the plant, the sample
time T, the actuator bound and the cost weights Q, R of Eq. (3), paper 5.
It gives the critic the role of heuristic dynamic programming with a learned
model (Werbos 1992; Lewis & Vrabie 2009, "Reinforcement learning and adaptive
dynamic programming for feedback control", IEEE CAS Magazine 9(3)):

1. **Model** (learned online, recursive least squares): the discrete map of
   the sample, in the control-affine form ``x(k+1) = f(x(k)) + g(x(k)) u(k)``
   (Eq. (1), paper 5), with ``f`` and ``g`` linear in fixed features of the
   measured angle and velocity:
   ``theta(k+1) - theta(k) - T omega(k) = W_1^T phi(x, u)``,
   ``omega(k+1) - omega(k) = W_2^T phi(x, u)``,
   ``phi = [sin theta, omega cos theta, u]`` (the terms of a Taylor expansion
   of a rotational joint's sample map to second order in T; the third-order
   rest is below 0.003 rad/s per sample, a tenth of the disturbance). Only
   the input-gain entries start non-zero, at a guess (default a factor 2
   below the true 3/(4 m l^2)).
2. **Critic** (the cost-to-go ``V(x) = W_c^T phi_c(x)``): a linear-in-parameters
   network whose features ``phi_c`` are the bilinear hat functions of a grid
   over (wrapped theta, omega), denser near the upright; ``W_c`` are its node
   values. It is trained by Bellman sweeps through the learned model (value
   iteration): at every node ``V <- Q wrap(theta)^2 + min_{|u| <= u_max}
   [R u^2 + gamma V(f(x) + g(x) u)]`` (the Bellman equation of the cost
   (2)-(3), paper 5), a few sweeps per sample until the span of the change is
   below a tolerance, warm-started from the previous sample's critic, and
   again only once the model has moved (relative change of a weight above
   ``model_tol``). The features of the model are odd and the cost is even, so
   the critic is mirror-symmetric, ``V(-x) = V(x)``: every sweep visits half
   the grid and copies each value to the mirror node (see :func:`_sweep`).
3. **Action**: ``u(k) = argmin_{|u| <= u_max} R u^2 + V(f(x(k)) + g(x(k)) u)``,
   on a fine grid of candidates refined by a parabola (the bound is respected
   by construction).
4. **Output feedback** (angle measured only): the learned model predicts,
   the measured angle corrects, ``omega_hat += (L/T) (theta - theta_hat^-)``;
   the model learns from the estimates (certainty equivalence), as the
   observer of Sec. IV, paper 5, learns its NN from the output error.

``critic_on = False`` (the ``critic_off`` ablation) removes the critic's
influence on the action: the action minimises ``R u^2 + Q wrap(theta(k+1))^2``
of the learned model's next state (the critic's cost-to-go replaced by the
next stage cost, everything else equal).

Symbols: ``T`` sample time [s], ``W`` (3, 2) model weights, ``P`` (3, 3) RLS
covariance, ``V`` (n_theta, n_omega) critic node values, ``gamma`` discount.

Deviation: the whole design departs from Sec. III, paper 5 (action NN tuned
by Eq. (28), critic tuned by Eq. (24)): the critic is trained through a learned
model rather than from the temporal difference (15) alone, and there is no
action network (the action is the critic's greedy minimiser). Paper 5's
Theorems 1-2 (conditions (32)-(35), (53)-(54)) do not apply to it. Why: with
the printed structure the critic cannot reach the action (docs/paper5.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.numerics.integrators import rk4_step_into

__all__ = ["ModelLearningCriticConfig", "MLCHyper", "critic_grid", "critic_tables", "mlc_loop", "rls_step", "run_trial", "N_FEATURES"]

N_FEATURES = 3  # length of phi(x, u)



class MLCHyper(NamedTuple):
    """The settings :func:`mlc_loop` reads (:meth:`ModelLearningCriticConfig.hyper`); fields as in the config."""

    dt: float  # [s] sample time T
    u_max: float  # [N m]
    Q: float  # Eq. (3), paper 5
    R: float  # Eq. (3), paper 5
    gamma: float
    n_u_sweep: int
    n_u_act: int
    max_sweeps: int
    sweep_tol: float
    forgetting: float
    observer_gain: float  # L
    critic_on: bool
    boost_sweeps: int
    boost_steps: int
    eval_sweeps: int
    model_tol: float


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelLearningCriticConfig:
    """Parameters of the model-learning critic (choices ours; Q, R, T from Table 1 and Sec. V.A, paper 5)."""

    dt: float = 0.05  # [s], sample time T, Sec. V.A, paper 5 (known)
    u_max: float = 5.0  # [N m], actuator bound (known); also the search range of the action
    Q: float = 0.1  # Eq. (3), Table 1, paper 5 (known)
    R: float = 0.1  # Eq. (3), Table 1, paper 5 (known)
    gamma: float = 1.0  # discount of the critic's Bellman sweeps (1: the undiscounted cost charged)
    n_theta: int = 60  # critic grid nodes over the wrapped angle [-pi, pi)
    n_omega: int = 41  # critic grid nodes over [-omega_max, omega_max]
    omega_max: float = 8.0  # [rad/s]
    n_u_sweep: int = 7  # action candidates per node in a sweep
    n_u_act: int = 41  # action candidates of the applied action
    max_sweeps: int = 4  # Bellman sweeps per sample at most
    boost_sweeps: int = 4  # Bellman sweeps per sample at most during the first boost_steps samples
    boost_steps: int = 0
    eval_sweeps: int = 8  # policy-evaluation sweeps after each Bellman sweep (modified policy iteration)
    model_tol: float = 3e-2  # a settled critic is swept again once a model weight moved by this (relative)
    sweep_tol: float = 0.1  # stop sweeping when span(V_new - V_old) < sweep_tol
    input_gain_guess: float = 0.5  # [rad/s^2 per N m], prior of g (true 3/(4 m l^2) = 1)
    rls_p0: float = 100.0  # initial RLS covariance (identity times this)
    forgetting: float = 1.0  # RLS forgetting factor (1: none)
    observer_gain: float = 0.6  # L of the output-feedback velocity correction [-]
    critic_on: bool = True  # False: the critic_off ablation (see the module docstring)

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ConfigError(f"ModelLearningCriticConfig: `dt` must be > 0 s, got {self.dt}.")
        if not self.u_max > 0 or not np.isfinite(self.u_max):
            raise ConfigError(f"ModelLearningCriticConfig: `u_max` must be finite and > 0, got {self.u_max}.")
        if not 0 < self.gamma <= 1:
            raise ConfigError(f"ModelLearningCriticConfig: `gamma` must be in (0, 1], got {self.gamma}.")
        if self.n_theta < 4 or self.n_omega < 3 or self.n_u_sweep < 3 or self.n_u_act < 3:
            raise ConfigError("ModelLearningCriticConfig: need n_theta >= 4, n_omega >= 3, n_u_sweep >= 3 and "
                             f"n_u_act >= 3, got {self.n_theta}, {self.n_omega}, {self.n_u_sweep}, {self.n_u_act}.")
        if not self.omega_max > 0:
            raise ConfigError(f"ModelLearningCriticConfig: `omega_max` must be > 0 rad/s, got {self.omega_max}.")
        if self.max_sweeps < 0 or not 0 < self.forgetting <= 1 or not self.rls_p0 > 0:
            raise ConfigError("ModelLearningCriticConfig: need max_sweeps >= 0, forgetting in (0, 1], rls_p0 > 0.")

    def hyper(self) -> MLCHyper:
        """The settings, by name, for :func:`mlc_loop`."""
        return MLCHyper(dt=float(self.dt), u_max=float(self.u_max), Q=float(self.Q), R=float(self.R),
                        gamma=float(self.gamma), n_u_sweep=int(self.n_u_sweep), n_u_act=int(self.n_u_act),
                        max_sweeps=int(self.max_sweeps), sweep_tol=float(self.sweep_tol),
                        forgetting=float(self.forgetting), observer_gain=float(self.observer_gain),
                        critic_on=bool(self.critic_on), boost_sweeps=int(self.boost_sweeps),
                        boost_steps=int(self.boost_steps), eval_sweeps=int(self.eval_sweeps),
                        model_tol=float(self.model_tol))

    def with_(self, **changes) -> "ModelLearningCriticConfig":
        """``dataclasses.replace`` shorthand."""
        return replace(self, **changes)


def critic_grid(cfg: ModelLearningCriticConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Node positions: angles (n_theta,) in [-pi, pi) (periodic) and velocities (n_omega,) [rad/s].

    Quadratic spacing, dense at the upright: ``theta_j = pi sign(s_j) s_j^2`` with s uniform on [-1, 1),
    likewise ``omega_i = omega_max sign(s_i) s_i^2`` with s uniform on [-1, 1].
    """
    s = -1.0 + 2.0 * np.arange(cfg.n_theta) / cfg.n_theta
    th = np.pi * np.sign(s) * s**2
    so = np.linspace(-1.0, 1.0, cfg.n_omega)
    om = cfg.omega_max * np.sign(so) * so**2
    return th, om


@kernel(inline=True)
def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@kernel(inline=True)
def _features_f(th, om, phi):
    """The state features of f, ``[sin theta, omega cos theta]``, into phi[:2]; phi[2] is the input u."""
    phi[0] = np.sin(th)
    phi[1] = om * np.cos(th)


@kernel(inline=True)
def _predict_affine(W, dt, th, om, phi, ab):
    """Learned map at x: ``ab = [a_theta, a_omega, b_theta, b_omega]`` with ``x(k+1) = a + b u`` (Eq. (1), paper 5)."""
    _features_f(th, om, phi)
    ab[0] = th + dt * om + W[0, 0] * phi[0] + W[1, 0] * phi[1]
    ab[1] = om + W[0, 1] * phi[0] + W[1, 1] * phi[1]
    ab[2] = W[2, 0]
    ab[3] = W[2, 1]


def critic_tables(cfg: ModelLearningCriticConfig) -> tuple[NDArray[np.float64], ...]:
    """The grid and what the sweeps precompute once from it: ``(thn, thw, omn, omw, sth, cth)``.

    ``thn``, ``omn`` are :func:`critic_grid`; ``thw`` (n_theta,) and ``omw`` (n_omega - 1,) the inverse cell
    widths (the last angle cell closes at pi, periodic); ``sth``, ``cth`` (n_theta,) the sine and cosine of the
    node angles (the features of f at the nodes, Eq. (1), paper 5, do not change with the model).
    """
    thn, omn = critic_grid(cfg)
    return (thn, 1.0 / np.diff(np.append(thn, np.pi)), omn, 1.0 / np.diff(omn), np.sin(thn), np.cos(thn))


@kernel(inline=True)
def _cell(nodes, invw, x, n_s, j_max, inv_upper):
    """Cell ``j`` and fraction ``t`` of ``x`` among the nodes ``c sign(s)|s|^2`` (s uniform; analytic inverse).

    ``invw`` are the inverse cell widths and ``inv_upper`` is 1/c (multiplications instead of divisions).
    """
    sx = np.sqrt(abs(x) * inv_upper)
    if x < 0.0:
        sx = -sx
    j = int((sx + 1.0) * 0.5 * n_s)
    if j > j_max:
        j = j_max
    if j < 0:
        j = 0
    # the node formula is monotone, but rounding may put x a hair outside cell j
    if x < nodes[j] and j > 0:
        j -= 1
    t = (x - nodes[j]) * invw[j]
    if t < 0.0:
        t = 0.0
    if t > 1.0:
        t = 1.0
    return j, t


@kernel(inline=True)
def _locate(thn, thw, omn, omw, th, om):
    """Grid cell and fractions ``(i, t_i, j, t_j)`` of the point (th, om): theta wrapped, omega clamped."""
    nth = thn.shape[0]
    nom = omn.shape[0]
    while th >= np.pi:
        th -= 2.0 * np.pi
    while th < -np.pi:
        th += 2.0 * np.pi
    w_max = omn[nom - 1]
    if om < -w_max:
        om = -w_max
    if om > w_max:
        om = w_max
    i, ti = _cell(thn, thw, th, float(nth), nth - 1, 1.0 / np.pi)
    j, tj = _cell(omn, omw, om, float(nom - 1), nom - 2, 1.0 / w_max)
    return i, ti, j, tj


@kernel(inline=True)
def _interp(V, i, ti, j, tj):
    """Bilinear interpolation of the node values V in cell (i, j) at fractions (ti, tj); theta periodic."""
    i1 = i + 1 if i + 1 < V.shape[0] else 0
    return ((1.0 - ti) * ((1.0 - tj) * V[i, j] + tj * V[i, j + 1])
            + ti * ((1.0 - tj) * V[i1, j] + tj * V[i1, j + 1]))


@kernel(inline=True)
def _value(V, G, th, om):
    """Critic ``V(x) = W_c^T phi_c(x)``: bilinear hat functions on the grid ``G`` (theta periodic, omega clamped)."""
    i, ti, j, tj = _locate(G[0], G[1], G[2], G[3], th, om)
    return _interp(V, i, ti, j, tj)


@kernel(inline=True)
def _best_action(V, G, ab, u_max, R, Q, gamma, n_u, use_critic):
    """``argmin_{|u| <= u_max} R u^2 + gamma V(a + b u)`` (or ``+ Q wrap(a_theta + b_theta u)^2``).

    On ``n_u`` evenly spaced candidates, refined by the vertex of the parabola through the best one and its two
    neighbours (accepted when cheaper). Returns ``(u, cost, i, t_i, j, t_j)``: the action, its cost and the grid
    cell of its next state ``a + b u`` (critic on; zeros with the critic off).
    """
    thn, thw, omn, omw = G[0], G[1], G[2], G[3]
    best = np.inf
    ib = 0
    du = 2.0 * u_max / (n_u - 1)
    c_lo = 0.0
    c_hi = 0.0
    c_prev = np.inf
    ci, cti, cj, ctj = 0, 0.0, 0, 0.0
    u_b = 0.0
    # n_u candidates, then (step n_u) the vertex of the parabola through the best one and its neighbours
    for q in range(n_u + 1):
        if q < n_u:
            u = -u_max + q * du
        else:
            u_b = -u_max + ib * du
            curv = c_lo - 2.0 * best + c_hi  # the neighbours' costs from the candidates
            if not (0 < ib < n_u - 1 and curv > 1e-12):
                break
            u = u_b + 0.5 * du * (c_lo - c_hi) / curv
        th1 = ab[0] + ab[2] * u
        om1 = ab[1] + ab[3] * u
        if use_critic:
            i, ti, j, tj = _locate(thn, thw, omn, omw, th1, om1)
            c = R * u * u + gamma * _interp(V, i, ti, j, tj)
        else:
            i, ti, j, tj = 0, 0.0, 0, 0.0
            w = _wrap(th1)
            c = R * u * u + Q * w * w
        if q == n_u:
            if c < best:
                return u, c, i, ti, j, tj
            break
        if q == ib + 1:
            c_hi = c  # the right neighbour of the best so far (kept if the best does not move)
        if c < best:
            best = c
            ib = q
            c_lo = c_prev
            ci, cti, cj, ctj = i, ti, j, tj
        c_prev = c
    return -u_max + ib * du, best, ci, cti, cj, ctj


@kernel(inline=True)
def _half_columns(i, nth, nom):
    """Nodes of angle column ``i`` that a sweep over half the grid visits (see :func:`_sweep`).

    The columns theta = -pi and theta = 0 are their own mirror image: half of their nodes (rounded up).
    """
    if i == 0 or 2 * i == nth:
        return (nom + 1) // 2
    return nom


@kernel(inline=True)
def _evaluate(V, C, ix, tw, gamma):
    """One Gauss-Seidel sweep of policy evaluation, ``V <- c(x, pi(x)) + gamma V(x')``, on stored cells of x'.

    Over half the grid, each value copied to the mirror node (see :func:`_sweep`).
    """
    nth = V.shape[0]
    nom = V.shape[1]
    for i in range(nth // 2 + 1):
        mi = (nth - i) % nth
        for j in range(_half_columns(i, nth, nom)):
            a = ix[i, j, 0]
            b = ix[i, j, 1]
            ta = tw[i, j, 0]
            tb = tw[i, j, 1]
            a1 = a + 1 if a + 1 < nth else 0
            v = C[i, j] + gamma * ((1.0 - ta) * ((1.0 - tb) * V[a, b] + tb * V[a, b + 1])
                                   + ta * ((1.0 - tb) * V[a1, b] + tb * V[a1, b + 1]))
            V[i, j] = v
            V[mi, nom - 1 - j] = v


@kernel(inline=True)
def _sweep(V, C, ix, tw, G, W, dt, u_max, Q, R, gamma, n_u, ab):
    """One Gauss-Seidel Bellman sweep of the critic through the learned model; returns span(V_new - V_old).

    Stores, per node, the stage cost ``C`` of the greedy action and the grid cell of its next state
    (``ix``, ``tw``) for the policy-evaluation sweeps that follow.

    Over half the grid: the features ``[sin theta, omega cos theta, u]`` are odd, so the learned map is odd,
    ``f(-x) + g(-x)(-u) = -(f(x) + g(x) u)``, whatever its weights, and the cost ``Q theta^2 + R u^2`` is even;
    the grid is symmetric (node ``(i, j)`` mirrors to ``((n_theta - i) mod n_theta, n_omega - 1 - j)``) and so
    are the action candidates. The Bellman operator therefore maps a critic with ``V(-x) = V(x)`` to one, the
    zero start has it, and each node's new value is also its mirror node's (half the look-ups of a full sweep).
    """
    thn, thw, omn, omw, sth, cth = G
    nth = thn.shape[0]
    nom = omn.shape[0]
    dmax = -np.inf
    dmin = np.inf
    b0 = W[2, 0]
    b1 = W[2, 1]
    ab[2] = b0
    ab[3] = b1
    for i in range(nth // 2 + 1):
        mi = (nth - i) % nth
        th = thn[i]
        f0 = th + W[0, 0] * sth[i]  # the learned map at the node, Eq. (1), paper 5 (features precomputed)
        f1 = W[0, 1] * sth[i]
        g0 = dt + W[1, 0] * cth[i]
        g1 = 1.0 + W[1, 1] * cth[i]
        for j in range(_half_columns(i, nth, nom)):
            om = omn[j]
            ab[0] = f0 + g0 * om
            ab[1] = f1 + g1 * om
            u, c, a, ta, b, tb = _best_action(V, G, ab, u_max, R, Q, gamma, n_u, True)
            C[i, j] = Q * th * th + R * u * u
            ix[i, j, 0] = a
            ix[i, j, 1] = b
            tw[i, j, 0] = ta
            tw[i, j, 1] = tb
            new = Q * th * th + c  # Bellman equation of (2)-(3), paper 5, at the node
            d = new - V[i, j]
            V[i, j] = new
            V[mi, nom - 1 - j] = new
            if d > dmax:
                dmax = d
            if d < dmin:
                dmin = d
    return dmax - dmin


@kernel(inline=True)
def rls_step(W, P, phi, y0, y1, lam, Pphi):
    """Recursive least squares ``W += K (y - W^T phi)^T``, ``K = P phi / (lam + phi^T P phi)``, ``P`` updated in
    place with forgetting ``lam`` (Ljung 1999, Sec. 11.2); two outputs ``y = (y0, y1)``, shared by the arm design."""
    n = phi.shape[0]
    den = lam
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += P[i, j] * phi[j]
        Pphi[i] = acc
        den += phi[i] * acc
    e0 = y0
    e1 = y1
    for i in range(n):
        e0 -= W[i, 0] * phi[i]
        e1 -= W[i, 1] * phi[i]
    for i in range(n):
        k = Pphi[i] / den
        W[i, 0] += k * e0
        W[i, 1] += k * e1
    for i in range(n):
        for j in range(n):
            P[i, j] = (P[i, j] - Pphi[i] * Pphi[j] / den) / lam


@kernel
def mlc_loop(dyn, dyn_into, p, x0, substeps, dist, hp, use_obs, W, P, V, G, X, U, Xhat,
             Sweeps, ModelErr):
    """Closed loop of the model-learning critic on the plant ``dyn`` (state [theta, omega]), in place.

    ``dist`` (N,) is added to omega after each sample (the d(k) of Eq. (1), paper 5). Writes X (N+1, 2),
    U (N,), Xhat (N, 2) (the estimate the controller used), Sweeps (N,) (Bellman sweeps done) and ModelErr (N,)
    (|one-step prediction error of omega|); W, P, V hold the final model and critic. ``G`` is the grid of
    :func:`critic_tables`. Returns the steps done.
    """
    dt, u_max, Q, R, gamma = hp.dt, hp.u_max, hp.Q, hp.R, hp.gamma
    n_u_sweep, n_u_act, max_sweeps = hp.n_u_sweep, hp.n_u_act, hp.max_sweeps
    tol, lam, Lo, critic_on = hp.sweep_tol, hp.forgetting, hp.observer_gain, hp.critic_on
    boost_sweeps, boost_steps, eval_sweeps = hp.boost_sweeps, hp.boost_steps, hp.eval_sweeps
    model_tol = hp.model_tol
    C = np.zeros(V.shape)
    ix = np.zeros((V.shape[0], V.shape[1], 2), dtype=np.int64)
    tw = np.zeros((V.shape[0], V.shape[1], 2))
    W_settled = W.copy()
    settled = False
    n_steps = U.shape[0]
    x = x0.copy()
    X[0, 0] = x[0]
    X[0, 1] = x[1]
    phi = np.empty(3)
    Pphi = np.empty(3)
    ab = np.empty(4)
    ua = np.empty(1)
    xt = np.empty(2)
    dk = np.empty(2)
    acc = np.empty(2)
    h_sub = dt / substeps
    th_prev = 0.0
    om_prev = 0.0
    u_prev = 0.0
    pred_th = 0.0
    pred_om = 0.0
    for k in range(n_steps):
        y = _wrap(x[0])  # the measured (wrapped) angle
        if use_obs:
            if k == 0:
                om_h = 0.0
            else:
                om_h = pred_om + (Lo / dt) * _wrap(y - pred_th)  # correction by the measured angle
        else:
            om_h = x[1]
        th_h = y
        Xhat[k, 0] = th_h
        Xhat[k, 1] = om_h
        if k > 0:
            # model learning: (x(k-1), u(k-1)) -> x(k), control-affine features
            _features_f(th_prev, om_prev, phi)
            phi[2] = u_prev
            ModelErr[k] = abs(om_h - pred_om)
            rls_step(W, P, phi, _wrap(th_h - th_prev) - dt * om_prev, om_h - om_prev, lam, Pphi)
        else:
            ModelErr[k] = 0.0
        ns = 0
        # the critic is re-swept only while it has not settled or the model has moved since it last settled
        moved = 0.0
        for i in range(W.shape[0]):
            for q in range(2):
                dm = abs(W[i, q] - W_settled[i, q]) / (abs(W_settled[i, q]) + 1e-3)
                if dm > moved:
                    moved = dm
        if critic_on and (not settled or moved > model_tol):
            settled = False
            for _ in range(boost_sweeps if k < boost_steps else max_sweeps):
                span = _sweep(V, C, ix, tw, G, W, dt, u_max, Q, R, gamma, n_u_sweep, ab)
                ns += 1
                if span < tol:
                    settled = True
                    for i in range(W.shape[0]):
                        for q in range(2):
                            W_settled[i, q] = W[i, q]
                    break
                for _e in range(eval_sweeps):  # modified policy iteration (Puterman 1994, Sec. 6.5)
                    _evaluate(V, C, ix, tw, gamma)
        Sweeps[k] = ns
        _predict_affine(W, dt, th_h, om_h, phi, ab)
        u = _best_action(V, G, ab, u_max, R, Q, gamma, n_u_act, critic_on)[0]
        if u > u_max:
            u = u_max
        if u < -u_max:
            u = -u_max
        pred_th = ab[0] + ab[2] * u
        pred_om = ab[1] + ab[3] * u
        th_prev = th_h
        om_prev = om_h
        u_prev = u
        U[k] = u
        ua[0] = u
        for j in range(substeps):
            rk4_step_into(dyn, k * dt + j * h_sub, x, ua, p, h_sub, xt, dk, acc, dyn_into)
        x[1] += dist[k]
        X[k + 1, 0] = x[0]
        X[k + 1, 1] = x[1]
        if not (np.isfinite(x[0]) and np.isfinite(x[1])) or abs(x[1]) > 1e3:
            return k + 1
    return n_steps


def run_trial(dyn, p, cfg: ModelLearningCriticConfig, *, x0: NDArray[np.float64],
              n_steps: int, dist: NDArray[np.float64], substeps: int, output_feedback: bool,
              model0: NDArray[np.float64] | None = None) -> dict:
    """One single-trial run from x0: no model, zero critic, the prior guess of the input gain only.

    Returns arrays ``t, X (n+1, 2), U (n, 1), Xhat (n, 2), sweeps (n,), model_error (n,)``, the final
    model weights ``W`` and critic ``V``, ``n_done`` and ``diverged``.
    """
    from nanoctl.plants.base import in_place_form

    W = np.zeros((N_FEATURES, 2))
    W[2, 0] = 0.5 * cfg.dt ** 2 * cfg.input_gain_guess  # prior: theta row, T^2/2 g (ZOH double integrator)
    W[2, 1] = cfg.dt * cfg.input_gain_guess  # prior: omega row, T g
    if model0 is not None:  # diagnostics only: start from given model weights (3, 2)
        W[:] = model0
    P = np.eye(N_FEATURES) * cfg.rls_p0
    G = critic_tables(cfg)
    V = np.zeros((cfg.n_theta, cfg.n_omega))
    X = np.zeros((n_steps + 1, 2))
    U = np.zeros(n_steps)
    Xhat = np.zeros((n_steps, 2))
    sweeps = np.zeros(n_steps)
    merr = np.zeros(n_steps)
    d = np.ascontiguousarray(np.asarray(dist, float).reshape(n_steps))
    n = int(mlc_loop(dyn, in_place_form(dyn), p, np.asarray(x0, float), int(substeps), d,
                     cfg.hyper(), bool(output_feedback), W, P, V, G, X, U, Xhat, sweeps, merr))
    return {"t": np.arange(n + 1) * cfg.dt, "X": X[:n + 1], "U": U[:n].reshape(-1, 1), "Xhat": Xhat[:n],
            "sweeps": sweeps[:n], "model_error": merr[:n], "W": W, "V": V, "n_done": n, "diverged": n < n_steps}
