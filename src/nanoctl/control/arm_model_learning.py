"""Online model-learning critic for a two-joint control-affine arm (ours, not paper 5's scheme).

The arm counterpart of :mod:`nanoctl.control.model_learning_critic` (the working pendulum design), under the
same rules: online learning in a single trial from the first sample, no model and no offline phase; known are
the control-affine form (1) of the plant, the sample time T, the torque bound and the cost weights Q, R of
Eq. (3), paper 5. The input gain starts at a guess (by default a factor 2 below the true one at the start).

1. **Model** (learned online, recursive least squares with forgetting): the velocity increment of one
   sample in the control-affine form ``x(k+1) = f(x(k)) + g(x(k)) u(k)`` (Eq. (1), paper 5), local and
   affine in the angles and torques:
   ``q'(k+1) - q'(k) = W^T phi``, ``phi = [1, q1, q2, tau1 / u_max, tau2 / u_max]``,
   i.e. ``c + A_q q + B tau`` with ``B`` the (2, 2) input gain (true: ``T M(q)^-1``) and ``c + A_q q`` the
   drift (true: ``-T M^-1 (G(q) + V)``, gravity to first order about the visited angles). The angle follows
   as ``q(k+1) = q(k) + T q'(k) + (T/2) (q'(k+1) - q'(k))`` (constant acceleration over the sample). Only
   the input-gain entries start non-zero.
2. **Learned gravity**: the torque that holds the learned model still at ``q``,
   ``G_hat(q) = -B^-1 (c + A_q q)``. With ``v = tau - G_hat(q)`` the learned map is linear,
   ``x(k+1) = A x(k) + B_v v(k)``, ``A = [[I, T I], [0, I]]``, ``B_v = [[T/2 B], [B]]``, and the cost charged,
   ``Q |q|^2 + R |tau - G(q)|^2``, is ``Q |q|^2 + R |v|^2`` once ``G_hat = G``.
3. **Critic** (the cost-to-go ``V_k(x) = x^T P_k x``, a quadratic form in the state, i.e. linear in the
   parameters ``P_k``): the Bellman equation of the undiscounted cost (2)-(3), paper 5, through the learned
   model, ``V_k(x) = Q_k |q|^2 + min_v [R |v|^2 + V_{k+1}(A x + B_v v)]`` (the Riccati recursion), with the
   design goal of entering and holding the settling band by ``settle_time``: the angle weight is ``Q`` before
   that step and ``hold_weight Q`` from then on (the critic after it, ``P_hold``, solves the stationary
   Riccati equation, by the doubling algorithm). It is recomputed whenever the learned input gain moved by
   more than ``model_tol`` (relative) since the last time (the drift enters through ``G_hat`` only).
4. **Action**: ``v(k) = argmin_v R |v|^2 + V_{k+1}(A x + B_v v) = -K_k x``,
   ``tau(k) = sat(G_hat(q) + v(k))``; ``tau(0) = 0`` (before the first sample there is no model).
5. **Output feedback** (angles measured only): the learned model predicts the state, the measured angles
   correct the velocity, ``q'_hat += (L/T) (q - q_hat^-)`` (L = 1: ``q'_hat(k) = (q(k) - q(k-1))/T + dq'/2``,
   the constant-acceleration estimate). The model learns from the measured angles alone, by the second
   difference ``q(k) - 2 q(k-1) + q(k-2) = (T/2) (dq'(k-1) + dq'(k-2))`` (exact for constant acceleration
   over each sample), i.e. the features ``phi(k-1) + phi(k-2)``; the first sample uses ``q'(0) = 0``
   (the arm starts at rest). Unlike the pendulum design it does not learn from its own velocity estimates:
   that loop (certainty equivalence) ran away in the first samples, when the drift is still unknown.

``critic_on = False`` (the ``critic_off`` ablation) removes the critic's influence on the action:
``V_{k+1}`` is replaced by the next stage cost ``Q_{k+1} |q(k+1)|^2`` of the learned model, everything else equal.

Symbols: ``T`` sample time [s], ``W`` (5, 2) model weights, ``P`` (5, 5) RLS covariance, ``P_k`` (4, 4) the
critic, ``K_k`` (2, 4) its greedy gain, ``k_s`` the settling step, ``L`` the observer gain.

Deviation: the whole design departs from Sec. III, paper 5 (action NN tuned by Eq. (28), critic NN tuned by
Eq. (24)): there is no action network, the critic is computed through a model learned online rather than
from the temporal difference (15) alone, and it carries the settling goal. Paper 5's Theorems 1-2
(conditions (32)-(35), (53)-(54)) do not apply to it. Why: with the printed structure the action NN must
first build the 53 N m gravity torque; the fixed feedback (kv = 300) that holds the arm meanwhile costs about
368 times the optimum (docs/paper5.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.control.model_learning_critic import rls_step  # the pendulum design's RLS step
from nanoctl.errors import ConfigError
from nanoctl.numerics.integrators import rk4_zoh_into
from nanoctl.numerics.small import matmul_into, matmul_nt_into, matmul_tn_into, solve_into

__all__ = ["N_FEATURES", "ArmModelLearningConfig", "ArmHyper", "arm_loop", "run_trial"]

N_FEATURES = 5  # length of phi = [1, q1, q2, tau1/u_max, tau2/u_max]



class ArmHyper(NamedTuple):
    """The settings :func:`arm_loop` reads (:meth:`ArmModelLearningConfig.hyper`); fields as in the config."""

    dt: float  # [s] sample time T
    u_max: float  # [N m] per joint
    Q: float  # Eq. (3), paper 5
    R: float  # Eq. (3), paper 5
    settle_steps: int  # k_s = round(settle_time / T)
    hold_weight: float
    forgetting: float
    model_tol: float
    observer_gain: float  # L
    critic_on: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class ArmModelLearningConfig:
    """Parameters of the arm's model-learning critic (choices ours; Q, R, T from Table 2 and Sec. V.B, paper 5)."""

    dt: float = 1e-3  # [s], sample time T, Sec. V.B, paper 5 (known)
    u_max: float = 100.0  # [N m], torque bound per joint (known)
    Q: float = 1.0  # [1/rad^2], Eq. (3), Table 2, paper 5 (known)
    R: float = 2.0  # [1/(N m)^2], Eq. (3), Table 2, paper 5 (known)
    settle_time: float = 1.0  # [s], design goal: enter and hold the band from this time on
    hold_weight: float = 1e6  # [-], factor on Q from the settling time on
    input_gain_guess: tuple[float, float, float, float] = (0.58, -1.14, -1.14, 2.48)  # [rad/s^2 per N m], prior of M^-1 (row-major)
    rls_p0: float = 1e6  # initial RLS covariance (identity times this; the increments are ~1e-2, their noise ~1e-4)
    forgetting: float = 0.999  # RLS forgetting factor
    model_tol: float = 0.02  # the critic is recomputed once the input gain moved by this (relative)
    observer_gain: float = 1.0  # L of the output-feedback velocity correction [-]
    critic_on: bool = True  # False: the critic_off ablation (see the module docstring)

    def __post_init__(self) -> None:
        for name, unit in (("dt", "s"), ("u_max", "N m")):
            v = getattr(self, name)
            if not (v > 0 and np.isfinite(v)):
                raise ConfigError(f"ArmModelLearningConfig: `{name}` must be finite and > 0 {unit}, got {v}.")
        if not (self.Q > 0 and self.R > 0 and self.hold_weight >= 1):
            raise ConfigError("ArmModelLearningConfig: need Q > 0, R > 0 and hold_weight >= 1, got "
                             f"{self.Q}, {self.R}, {self.hold_weight}.")
        if not self.settle_time >= 0:
            raise ConfigError(f"ArmModelLearningConfig: `settle_time` must be >= 0 s, got {self.settle_time}.")
        if not (0 < self.forgetting <= 1 and self.rls_p0 > 0 and self.model_tol >= 0):
            raise ConfigError("ArmModelLearningConfig: need forgetting in (0, 1], rls_p0 > 0, model_tol >= 0.")
        if len(self.input_gain_guess) != 4:
            raise ConfigError("ArmModelLearningConfig: `input_gain_guess` must hold 4 entries (2 x 2, row-major).")
        if not 0 < self.observer_gain < 2:
            raise ConfigError(f"ArmModelLearningConfig: `observer_gain` must be in (0, 2), got {self.observer_gain}.")

    def hyper(self) -> ArmHyper:
        """The settings, by name, for :func:`arm_loop`."""
        return ArmHyper(dt=float(self.dt), u_max=float(self.u_max), Q=float(self.Q), R=float(self.R),
                        settle_steps=int(round(self.settle_time / self.dt)), hold_weight=float(self.hold_weight),
                        forgetting=float(self.forgetting), model_tol=float(self.model_tol),
                        observer_gain=float(self.observer_gain), critic_on=bool(self.critic_on))

    def with_(self, **changes) -> ArmModelLearningConfig:
        """``dataclasses.replace`` shorthand."""
        return replace(self, **changes)


@kernel(inline=True)
def _features(q1, q2, t1, t2, us, phi):
    """``phi = [1, q1, q2, tau1/u_max, tau2/u_max]``."""
    phi[0] = 1.0
    phi[1] = q1
    phi[2] = q2
    phi[3] = t1 / us
    phi[4] = t2 / us


@kernel(inline=True)
def _input_gain(W, us, B):
    """The learned input gain ``B`` (2, 2) of the velocity increment: ``B[i, j] = W[3 + j, i] / u_max``."""
    for i in range(2):
        for j in range(2):
            B[i, j] = W[3 + j, i] / us


@kernel(inline=True)
def _gravity_hat(W, us, q1, q2, G):
    """``G_hat(q) = -B^-1 (c + A_q q)``: the torque that holds the learned model still at q (zero if B is singular)."""
    b00 = W[3, 0] / us
    b01 = W[4, 0] / us
    b10 = W[3, 1] / us
    b11 = W[4, 1] / us
    det = b00 * b11 - b01 * b10
    d0 = W[0, 0] + W[1, 0] * q1 + W[2, 0] * q2
    d1 = W[0, 1] + W[1, 1] * q1 + W[2, 1] * q2
    if det == 0.0:
        G[0] = 0.0
        G[1] = 0.0
        return
    G[0] = -(b11 * d0 - b01 * d1) / det
    G[1] = -(-b10 * d0 + b00 * d1) / det


@kernel(inline=True)
def _system(B, dt, A, Bv):
    """The learned linear map in (x, v): ``A = [[I, T I], [0, I]]``, ``B_v = [[T/2 B], [B]]``."""
    for i in range(4):
        for j in range(4):
            A[i, j] = 1.0 if i == j else 0.0
    A[0, 2] = dt
    A[1, 3] = dt
    for i in range(2):
        for j in range(2):
            Bv[i, j] = 0.5 * dt * B[i, j]
            Bv[2 + i, j] = B[i, j]


@kernel(inline=True)
def _gain(P, A, Bv, R, K, PA, PB):
    """``K = (R I + B_v^T P B_v)^-1 B_v^T P A`` (the minimiser of ``R |v|^2 + x+^T P x+``); PA, PB work buffers."""
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for m in range(4):
                acc += P[i, m] * A[m, j]
            PA[i, j] = acc
        for j in range(2):
            acc = 0.0
            for m in range(4):
                acc += P[i, m] * Bv[m, j]
            PB[i, j] = acc
    s00 = R
    s01 = 0.0
    s11 = R
    for m in range(4):
        s00 += Bv[m, 0] * PB[m, 0]
        s01 += Bv[m, 0] * PB[m, 1]
        s11 += Bv[m, 1] * PB[m, 1]
    det = s00 * s11 - s01 * s01
    for j in range(4):
        r0 = 0.0
        r1 = 0.0
        for m in range(4):
            r0 += Bv[m, 0] * PA[m, j]
            r1 += Bv[m, 1] * PA[m, j]
        K[0, j] = (s11 * r0 - s01 * r1) / det
        K[1, j] = (-s01 * r0 + s00 * r1) / det


@kernel(inline=True)
def _riccati_step(P, qw, A, Bv, R, K, PA, PB, Pn):
    """One backward step of the Bellman equation through the learned model (in place on P; gain into K).

    ``P <- diag(qw, qw, 0, 0) + A^T P A - A^T P B_v K`` with K from :func:`_gain` (Riccati recursion).
    """
    _gain(P, A, Bv, R, K, PA, PB)
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for m in range(4):
                acc += A[m, i] * (PA[m, j] - PB[m, 0] * K[0, j] - PB[m, 1] * K[1, j])
            Pn[i, j] = acc
    for i in range(4):
        for j in range(4):
            P[i, j] = 0.5 * (Pn[i, j] + Pn[j, i])
    P[0, 0] += qw
    P[1, 1] += qw


@kernel
def _dare(A, Bv, qw, R, iters):
    """Stationary critic ``P = Q_h + A^T P A - A^T P B_v (R + B_v^T P B_v)^-1 B_v^T P A`` by the doubling
    algorithm (Chu, Fan, Lin & Wang 2004, "Structure-preserving algorithms for periodic discrete-time
    algebraic Riccati equations", Int. J. Control 77(8)): ``A_k, G_k, H_k`` with ``H_k -> P``.

    One step: ``M = I + G_k H_k``, ``A_k+1 = A_k M^-1 A_k``, ``G_k+1 = G_k + A_k M^-1 G_k A_k^T``,
    ``H_k+1 = H_k + A_k^T H_k M^-1 A_k``; the two products with ``M^-1`` come from one solve with the
    right-hand sides ``A_k`` and ``G_k A_k^T`` (the elimination acts on each column alike, so two calls of
    :func:`~nanoctl.numerics.small.solve_into` give the same numbers as one with both stacked).
    """
    Ak = A.copy()
    G = np.empty((4, 4))
    matmul_nt_into(Bv, Bv, G)
    for i in range(4):
        for j in range(4):
            G[i, j] /= R
    H = np.zeros((4, 4))
    H[0, 0] = qw
    H[1, 1] = qw
    M, LU, T, Z1, Z2 = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    An, Gn, Hn = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    for _ in range(iters):
        matmul_into(G, H, M)
        for i in range(4):
            M[i, i] += 1.0
        matmul_nt_into(G, Ak, T)
        # M = I + G H is nonsingular for G, H >= 0; the check is a guard
        if not (solve_into(M, Ak, LU, Z1) and solve_into(M, T, LU, Z2)):  # M^-1 A_k, M^-1 G_k A_k^T
            break
        matmul_into(Ak, Z1, An)
        matmul_into(Ak, Z2, Gn)
        matmul_tn_into(Ak, H, T)
        matmul_into(T, Z1, Hn)
        change = 0.0
        scale = 0.0
        for i in range(4):
            for j in range(4):
                Gn[i, j] += G[i, j]
                Hn[i, j] += H[i, j]
                change = max(change, abs(Hn[i, j] - H[i, j]))
                scale = max(scale, abs(Hn[i, j]))
        for i in range(4):
            for j in range(4):
                Ak[i, j] = An[i, j]
                G[i, j] = 0.5 * (Gn[i, j] + Gn[j, i])
                H[i, j] = 0.5 * (Hn[i, j] + Hn[j, i])
        if change <= 1e-12 * scale:
            break
    return H


@kernel
def arm_loop(dyn, dyn_into, p, x0, substeps, dist, hp, use_obs, W, P, X, U, Xhat, Ghat, Replans, ModelErr):
    """Closed loop of the arm's model-learning critic on the plant ``dyn`` (state [q1, q2, q1', q2']), in place.

    ``dist`` (N, 2) is a torque added to the applied (saturated) torque. Writes X (N+1, 4), U (N, 2) (applied
    torque), Xhat (N, 4) (the estimate the controller used), Ghat (N, 2) (learned gravity at the estimate),
    Replans (N,) (1 where the critic was recomputed) and ModelErr (N,) (|one-step prediction error of q'|).
    W, P hold the final model. Returns the steps done.
    """
    dt, us, Q, R = hp.dt, hp.u_max, hp.Q, hp.R
    k_s, w_hold, lam, model_tol = hp.settle_steps, hp.hold_weight, hp.forgetting, hp.model_tol
    Lo, critic_on = hp.observer_gain, hp.critic_on
    n_steps = U.shape[0]
    n_plan = max(k_s, 1)
    Ktab = np.zeros((n_plan, 2, 4))  # the critic's greedy gains K_k up to the settling step
    Khold, Kk = np.zeros((2, 4)), np.zeros((2, 4))
    Pc, Pn, PA, A = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4))
    PB, Bv = np.zeros((4, 2)), np.zeros((4, 2))
    B, B_plan = np.zeros((2, 2)), np.zeros((2, 2))
    phi, Pphi = np.empty(N_FEATURES), np.empty(N_FEATURES)
    G, ua = np.empty(2), np.empty(2)
    xh, xt, dk, acc = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    x = x0.copy()
    for i in range(4):
        X[0, i] = x[i]
    planned = False
    xprev = np.zeros(4)
    uprev = np.zeros(2)
    pred = np.zeros(4)
    phi2 = np.zeros(N_FEATURES)
    qprev2 = np.zeros(2)
    for k in range(n_steps):
        # measurement and estimate
        xh[0] = x[0]
        xh[1] = x[1]
        if use_obs:
            for i in range(2):
                if k == 0:
                    xh[2 + i] = 0.0
                else:  # the learned model predicts, the measured angle corrects the velocity
                    xh[2 + i] = pred[2 + i] + (Lo / dt) * (x[i] - pred[i])
        else:
            xh[2] = x[2]
            xh[3] = x[3]
        for i in range(4):
            Xhat[k, i] = xh[i]
        if k > 0:
            ModelErr[k] = np.sqrt((xh[2] - pred[2]) ** 2 + (xh[3] - pred[3]) ** 2)
            # model learning: (x(k-1), tau(k-1)) -> q'(k) - q'(k-1), control-affine features
            _features(xprev[0], xprev[1], uprev[0], uprev[1], us, phi)
            if not use_obs:
                y0 = xh[2] - xprev[2]
                y1 = xh[3] - xprev[3]
            elif k == 1:  # from rest (q'_hat(0) = 0): q(1) - q(0) = T q'(0) + (T/2) (q'(1) - q'(0))
                y0 = (2.0 / dt) * (xh[0] - xprev[0] - dt * xprev[2])
                y1 = (2.0 / dt) * (xh[1] - xprev[1] - dt * xprev[3])
            else:  # measured angles only: q(k) - 2 q(k-1) + q(k-2) = (T/2) (dq'(k-1) + dq'(k-2))
                for m in range(N_FEATURES):
                    phi[m] += phi2[m]
                y0 = (2.0 / dt) * (xh[0] - 2.0 * xprev[0] + qprev2[0])
                y1 = (2.0 / dt) * (xh[1] - 2.0 * xprev[1] + qprev2[1])
            rls_step(W, P, phi, y0, y1, lam, Pphi)  # one inlined copy of the update for the three cases
        else:
            ModelErr[k] = 0.0
        # the critic is recomputed when the learned input gain moved
        _input_gain(W, us, B)
        moved = 0.0
        nb = 0.0
        for i in range(2):
            for j in range(2):
                nb = max(nb, abs(B_plan[i, j]))
        for i in range(2):
            for j in range(2):
                moved = max(moved, abs(B[i, j] - B_plan[i, j]) / (nb + 1e-300))
        Replans[k] = 0.0
        _system(B, dt, A, Bv)
        if (not planned) or moved > model_tol:
            planned = True
            Replans[k] = 1.0
            for i in range(2):
                for j in range(2):
                    B_plan[i, j] = B[i, j]
            Ph = _dare(A, Bv, Q * w_hold, R, 60)  # the critic from the settling step on
            if critic_on:
                _gain(Ph, A, Bv, R, Khold, PA, PB)
            for i in range(4):
                for j in range(4):
                    Pc[i, j] = Ph[i, j]
            # Riccati recursion of the critic back from the settling step to now
            for j in range(k_s - 1, k - 1, -1):
                _riccati_step(Pc, Q, A, Bv, R, Kk, PA, PB, Pn)
                for a in range(2):
                    for b in range(4):
                        Ktab[j, a, b] = Kk[a, b]
        if not critic_on:  # ablation: the next stage cost instead of the critic's cost-to-go
            for i in range(4):
                for j in range(4):
                    Pc[i, j] = 0.0
            Pc[0, 0] = Q * (w_hold if k + 1 >= k_s else 1.0)
            Pc[1, 1] = Pc[0, 0]
            _gain(Pc, A, Bv, R, Kk, PA, PB)
        elif k < k_s:
            for a in range(2):
                for b in range(4):
                    Kk[a, b] = Ktab[k, a, b]
        else:
            for a in range(2):
                for b in range(4):
                    Kk[a, b] = Khold[a, b]
        _gravity_hat(W, us, xh[0], xh[1], G)
        Ghat[k, 0] = G[0]
        Ghat[k, 1] = G[1]
        for a in range(2):
            v = 0.0
            for b in range(4):
                v -= Kk[a, b] * xh[b]
            u = G[a] + v if k > 0 else 0.0  # no model before the first sample: no torque
            U[k, a] = min(max(u, -us), us)
        # the learned model's prediction of the next state (for the observer and the prediction error)
        _features(xh[0], xh[1], U[k, 0], U[k, 1], us, phi)
        for i in range(2):
            dv = 0.0
            for m in range(N_FEATURES):
                dv += W[m, i] * phi[m]
            pred[2 + i] = xh[2 + i] + dv
            pred[i] = xh[i] + dt * xh[2 + i] + 0.5 * dt * dv
        _features(xprev[0], xprev[1], uprev[0], uprev[1], us, phi2)  # phi(k-1), for the next second difference
        qprev2[0] = xprev[0]
        qprev2[1] = xprev[1]
        for i in range(4):
            xprev[i] = xh[i]
        uprev[0] = U[k, 0]
        uprev[1] = U[k, 1]
        ua[0] = U[k, 0] + dist[k, 0]
        ua[1] = U[k, 1] + dist[k, 1]
        rk4_zoh_into(dyn, k * dt, x, ua, p, dt, substeps, xt, dk, acc, dyn_into)
        bad = False
        for i in range(4):
            X[k + 1, i] = x[i]
            if not np.isfinite(x[i]) or abs(x[i]) > 1e3:
                bad = True
        if bad:
            return k + 1
    return n_steps


def run_trial(dyn, p, cfg: ArmModelLearningConfig, *, x0: NDArray[np.float64], n_steps: int,
              dist: NDArray[np.float64], substeps: int, output_feedback: bool) -> dict:
    """One single-trial run from x0: no model, the prior guess of the input gain only.

    Returns ``t, X (n+1, 4), U (n, 2), Xhat (n, 4), G_hat (n, 2), replans (n,), model_error (n,)``, the final
    model weights ``W`` (5, 2), ``n_done`` and ``diverged``.
    """
    from nanoctl.plants.base import in_place_form

    W = np.zeros((N_FEATURES, 2))
    g = np.asarray(cfg.input_gain_guess, float).reshape(2, 2)
    W[3:5, :] = (cfg.dt * cfg.u_max * g).T  # prior: B = T g, in the scaled features tau / u_max
    P = np.eye(N_FEATURES) * cfg.rls_p0
    X = np.zeros((n_steps + 1, 4))
    U = np.zeros((n_steps, 2))
    Xhat = np.zeros((n_steps, 4))
    Gh = np.zeros((n_steps, 2))
    rep = np.zeros(n_steps)
    merr = np.zeros(n_steps)
    d = np.ascontiguousarray(np.asarray(dist, float).reshape(n_steps, 2))
    n = int(arm_loop(dyn, in_place_form(dyn), p, np.asarray(x0, float), int(substeps), d,
                     cfg.hyper(), bool(output_feedback), W, P, X, U, Xhat, Gh, rep, merr))
    return {"t": np.arange(n + 1) * cfg.dt, "X": X[:n + 1], "U": U[:n], "Xhat": Xhat[:n], "G_hat": Gh[:n],
            "replans": rep[:n], "model_error": merr[:n], "W": W, "n_done": n, "diverged": n < n_steps}

