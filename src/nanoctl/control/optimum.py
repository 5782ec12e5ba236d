"""The known-model optimum: finite-horizon trajectory optimisation by iLQR with control limits.

Minimises the undiscounted cost ``sum_{k<N} c(x_k, u_k) + Q |e(x_N)|^2`` with
``c = Q |e(x)|^2 + R |u - u_ref(x)|^2`` (``e`` = the first m states, the output
error to a zero reference; ``u_ref`` = zero or, for the arm, the gravity
torque), subject to ``x_{k+1} = Phi_dt(x_k, u_k)`` (the same RK4 zero-order-
hold map as the closed loop) and ``|u| <= u_max``. Method: iterative LQR
(Li & Todorov 2004; Tassa, Mansard & Todorov 2014) with Levenberg-Marquardt
regularisation, a backtracking line search, and control limits by clamping in
the forward pass with the feedback rows of saturated inputs removed.
Jacobians of the discrete map by central differences (compiled kernel).

This knows the model and the initial state and is noise-free: the lowest cost
reachable with full knowledge, the yardstick of the learning controllers. It
is a local optimum: several starts are run and the best is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.numerics.integrators import rk4_zoh
from nanoctl.numerics.small import matmul_into, matmul_tn_into, matvec_into, matvec_tn_into

__all__ = ["OptimumResult", "ilqr", "linearize_trajectory", "rollout", "zero_reference", "trajectory_cost", "wrap_angles",
           "output_error"]


@kernel
def zero_reference(x, p):
    """``u_ref(x) = 0`` (m = half the state)."""
    return np.zeros(x.shape[0] // 2)


@kernel
def rollout(dyn, p, x0, dt, substeps, U):
    """States ``(N + 1, n)`` of the open-loop map under ``U`` (N, m)."""
    N = U.shape[0]
    X = np.empty((N + 1, x0.shape[0]))
    X[0] = x0
    for k in range(N):
        X[k + 1] = rk4_zoh(dyn, k * dt, X[k], U[k], p, dt, substeps)
    return X


@kernel
def _closed_rollout(dyn, p, x0, dt, substeps, Xb, Ub, kff, K, alpha, u_max):
    N, m = Ub.shape
    n = x0.shape[0]
    X = np.empty((N + 1, n))
    U = np.empty((N, m))
    X[0] = x0
    for k in range(N):
        dx = X[k] - Xb[k]
        for j in range(m):
            v = Ub[k, j] + alpha * kff[k, j]
            for i in range(n):
                v += K[k, j, i] * dx[i]
            U[k, j] = min(max(v, -u_max[j]), u_max[j])
        X[k + 1] = rk4_zoh(dyn, k * dt, X[k], U[k], p, dt, substeps)
    return X, U


@kernel
def linearize_trajectory(dyn, p, X, U, dt, substeps, uref_fn, h):
    """``A[k] = dF/dx``, ``B[k] = dF/du`` and ``Jr[k] = du_ref/dx`` along (X, U), central differences.

    Column ``c < n`` of ``[A[k], B[k]]`` perturbs state ``c``, column ``n + j`` input ``j``: one call of the
    map per side of the difference, so the map is compiled into this kernel once (cold start), not four times.
    """
    N, m = U.shape
    n = X.shape[1]
    A = np.empty((N, n, n))
    B = np.empty((N, n, m))
    Jr = np.empty((N + 1, m, n))
    for k in range(N + 1):
        if k < N:
            for c in range(n + m):
                xp = X[k].copy(); xm = X[k].copy()
                up = U[k].copy(); um = U[k].copy()
                if c < n:
                    xp[c] += h; xm[c] -= h
                else:
                    up[c - n] += h; um[c - n] -= h
                d = (rk4_zoh(dyn, k * dt, xp, up, p, dt, substeps) - rk4_zoh(dyn, k * dt, xm, um, p, dt, substeps)) / (2 * h)
                if c < n:
                    A[k, :, c] = d
                else:
                    B[k, :, c - n] = d
        for i in range(n):
            xp = X[k].copy(); xm = X[k].copy()
            xp[i] += h; xm[i] -= h
            Jr[k, :, i] = (uref_fn(xp, p) - uref_fn(xm, p)) / (2 * h)
    return A, B, Jr


def wrap_angles(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles wrapped to ``[-pi, pi)`` (the pendulum's charged error, ``nanoctl.plants.pendulum.wrap_angle``)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def output_error(X: NDArray[np.float64], m: int, wrap: bool) -> NDArray[np.float64]:
    """``e = `` the first m states of each row of ``X``, wrapped to ``[-pi, pi)`` when ``wrap``."""
    E = np.array(X[:, :m], dtype=float)
    return wrap_angles(E) if wrap else E


def trajectory_cost(X: NDArray[np.float64], U: NDArray[np.float64], Q: float, R: float, Uref: NDArray[np.float64],
                    Qf: float | None = None, wrap: bool = False, q_weights: NDArray[np.float64] | None = None) -> float:
    """``sum_k Q w_k |e_k|^2 + R |u_k - u_ref,k|^2 + Qf w_N |e_N|^2`` (e = first m states, wrapped when ``wrap``;
    Qf = Q by default; the step weights ``w`` (N + 1,) are 1 by default)."""
    m = U.shape[1]
    Qf = Q if Qf is None else Qf
    E = output_error(X, m, wrap)
    w = np.ones(X.shape[0]) if q_weights is None else np.asarray(q_weights, float)
    return float(Q * np.sum(w[:-1, None] * E[:-1] ** 2) + Qf * w[-1] * np.sum(E[-1] ** 2)
                 + R * np.sum((U - Uref[:-1]) ** 2))


def _uref_along(uref_fn, p, X):
    return np.array([uref_fn(x, p) for x in X])


@dataclass(frozen=True, slots=True, kw_only=True)
class OptimumResult:
    """Best solution found."""

    cost: float  # undiscounted cost, same r(k) as the closed loops
    U: NDArray[np.float64]  # (N, m)
    X: NDArray[np.float64]  # (N + 1, n)
    iterations: int  # iterations of the best start
    converged: bool  # the best start converged (relative decrease < tol)
    starts: int
    start_costs: tuple[float, ...] = ()  # final cost from each start, in the order given
    start_converged: tuple[bool, ...] = ()
    best_start: int = 0  # index of the start that gave the best cost


@kernel
def _cholesky_solve_into(L, b, y):
    """Solve ``L L^T y = b`` into ``y`` for the lower-triangular factor ``L`` (forward then back substitution)."""
    m = L.shape[0]
    for i in range(m):
        v = b[i]
        for j in range(i):
            v -= L[i, j] * y[j]
        y[i] = v / L[i, i]
    for i in range(m - 1, -1, -1):
        v = y[i]
        for j in range(i + 1, m):
            v -= L[j, i] * y[j]
        y[i] = v / L[i, i]


@kernel
def _cholesky(M, L):
    """Lower Cholesky factor of the symmetric ``M`` into ``L``; False when ``M`` is not positive definite."""
    m = M.shape[0]
    for i in range(m):
        for j in range(i + 1):
            v = M[i, j]
            for q in range(j):
                v -= L[i, q] * L[j, q]
            if i == j:
                if not v > 0.0:
                    return False
                L[i, i] = np.sqrt(v)
            else:
                L[i, j] = v / L[j, j]
        for j in range(i + 1, m):
            L[i, j] = 0.0
    return True


@kernel
def _backward_pass(X, U, Ur, A, B, Jr, Qv, R, mu, u_max, kff, K):
    """Riccati-like backward pass of iLQR (Tassa, Mansard & Todorov 2014, Sec. II-III) into ``kff``, ``K``.

    Quadratic model of the stage cost (Gauss-Newton in u_ref): ``l = Q |E x|^2 + R |u - u_ref(x)|^2`` with
    ``E`` the first m states; Levenberg-Marquardt term ``mu I`` on V_xx in Q_uu and Q_ux; inputs whose step
    would leave ``|u| <= u_max`` are clamped and lose their feedback row. Returns False when a Q_uu is not
    positive definite (the caller raises ``mu``), else True.
    """
    N, m = U.shape
    n = X.shape[1]
    Vx = np.zeros(n)
    Vxx = np.zeros((n, n))
    for i in range(m):
        Vx[i] = 2 * Qv[N] * X[N, i]
        Vxx[i, i] = 2 * Qv[N]
    L = np.zeros((m, m))
    du, Qu, kk, t_m = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    Qx, t_n = np.empty(n), np.empty(n)
    lxx, Vreg, Qxx, T_nn = np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    Quu, Qux, KK, T_mn = np.empty((m, m)), np.empty((m, n)), np.empty((m, n)), np.empty((m, n))
    T_nm, col, y = np.empty((n, m)), np.empty(m), np.empty(m)  # work buffers: nothing allocated per step
    for k in range(N - 1, -1, -1):
        Ak = A[k]
        Bk = B[k]
        Jk = Jr[k]
        Q = Qv[k]
        for j in range(m):
            du[j] = U[k, j] - Ur[k, j]
        # l_x = 2 Q E^T E x - 2 R J^T du, l_u = 2 R du, l_xx = 2 R J^T J + 2 Q E^T E; then the Q-function
        matvec_tn_into(Jk, du, t_n)
        for i in range(n):
            Qx[i] = (2 * Q * X[k, i] if i < m else 0.0) - 2 * R * t_n[i]
        matvec_tn_into(Ak, Vx, t_n)
        for i in range(n):
            Qx[i] += t_n[i]  # Q_x = l_x + A^T V_x
        matvec_tn_into(Bk, Vx, t_m)
        for j in range(m):
            Qu[j] = 2 * R * du[j] + t_m[j]  # Q_u = l_u + B^T V_x
        matmul_tn_into(Jk, Jk, lxx)
        for i in range(n):
            for j in range(n):
                lxx[i, j] *= 2 * R
                Vreg[i, j] = Vxx[i, j]
            if i < m:
                lxx[i, i] += 2 * Q
            Vreg[i, i] += mu
        matmul_into(Vxx, Ak, T_nn)
        matmul_tn_into(Ak, T_nn, Qxx)
        for i in range(n):
            for j in range(n):
                Qxx[i, j] += lxx[i, j]  # Q_xx = l_xx + A^T V_xx A
        matmul_into(Vreg, Bk, T_nm)
        matmul_tn_into(Bk, T_nm, Quu)
        for j in range(m):
            Quu[j, j] += 2 * R  # Q_uu = 2 R I + B^T (V_xx + mu I) B
        matmul_into(Vreg, Ak, T_nn)
        matmul_tn_into(Bk, T_nn, Qux)
        for j in range(m):
            for i in range(n):
                Qux[j, i] -= 2 * R * Jk[j, i]  # Q_ux = -2 R J + B^T (V_xx + mu I) A
        if not _cholesky(Quu, L):  # Q_uu must be positive definite, else raise the regularisation
            return False
        _cholesky_solve_into(L, Qu, y)
        for j in range(m):
            kk[j] = -y[j]
        for i in range(n):
            for j in range(m):
                col[j] = Qux[j, i]
            _cholesky_solve_into(L, col, y)
            for j in range(m):
                KK[j, i] = -y[j]
        # control limits: inputs that would saturate get no feedback (clamped step)
        for j in range(m):
            unew = U[k, j] + kk[j]
            if abs(unew) >= u_max[j]:
                kk[j] = min(max(unew, -u_max[j]), u_max[j]) - U[k, j]
                for i in range(n):
                    KK[j, i] = 0.0
        for j in range(m):
            kff[k, j] = kk[j]
            for i in range(n):
                K[k, j, i] = KK[j, i]
        # V_x = Q_x + K^T Q_uu k + K^T Q_u + Q_ux^T k
        matvec_into(Quu, kk, t_m)
        for i in range(n):
            a = 0.0
            b = 0.0
            c = 0.0
            for j in range(m):
                a += KK[j, i] * t_m[j]
                b += KK[j, i] * Qu[j]
                c += Qux[j, i] * kk[j]
            Vx[i] = Qx[i] + a + b + c
        # V_xx = Q_xx + K^T Q_uu K + K^T Q_ux + Q_ux^T K, symmetrised
        matmul_into(Quu, KK, T_mn)
        for i in range(n):
            for j in range(n):
                a = 0.0
                b = 0.0
                c = 0.0
                for q in range(m):
                    a += KK[q, i] * T_mn[q, j]
                    b += KK[q, i] * Qux[q, j]
                    c += Qux[q, i] * KK[q, j]
                T_nn[i, j] = Qxx[i, j] + a + b + c
        for i in range(n):
            for j in range(n):
                Vxx[i, j] = 0.5 * (T_nn[i, j] + T_nn[j, i])
    return True


def _errors_as_states(X, m, wrap):
    """``X`` with its first m columns replaced by the charged error (the backward pass reads X only there)."""
    if not wrap:
        return X
    Xe = X.copy()
    Xe[:, :m] = wrap_angles(X[:, :m])
    return Xe


def _ilqr_one(dyn, p, x0, U0, dt, substeps, Q, R, u_max, uref_fn, max_iter, tol, Qf, wrap=False, q_weights=None):
    N, m = U0.shape
    n = x0.shape[0]
    U = np.clip(U0, -u_max, u_max)
    X = rollout(dyn, p, x0, dt, substeps, U)
    Ur = _uref_along(uref_fn, p, X)
    w = np.ones(N + 1) if q_weights is None else np.asarray(q_weights, float)
    Qv = Q * w
    Qv[N] = Qf * w[N]
    cost = trajectory_cost(X, U, Q, R, Ur, Qf, wrap, w)
    mu, converged, it = 1e-6, False, 0
    kff = np.zeros((N, m))
    K = np.zeros((N, m, n))
    for it in range(1, max_iter + 1):
        A, B, Jr = linearize_trajectory(dyn, p, X, U, dt, substeps, uref_fn, 1e-6)
        # wrapped error: the gradient of Q wrap(theta)^2 is 2 Q wrap(theta), its curvature 2 Q (away from +-pi)
        ok = _backward_pass(_errors_as_states(X, m, wrap), U, Ur, A, B, Jr, Qv, float(R), float(mu), u_max, kff, K)
        if not ok:
            mu = max(mu * 10, 1e-4)
            if mu > 1e10:
                break
            continue
        accepted = False
        for alpha in (1.0, 0.5, 0.25, 0.1, 0.03, 0.01):
            Xn, Un = _closed_rollout(dyn, p, x0, dt, substeps, X, U, kff, K, alpha, u_max)
            if not np.all(np.isfinite(Xn)):
                continue
            Urn = _uref_along(uref_fn, p, Xn)
            cn = trajectory_cost(Xn, Un, Q, R, Urn, Qf, wrap, w)
            if cn < cost:
                accepted = True
                break
        if accepted:
            rel = (cost - cn) / max(abs(cost), 1e-12)
            X, U, Ur, cost = Xn, Un, Urn, cn
            mu = max(mu / 10, 1e-9)
            if rel < tol:
                converged = True
                break
        else:
            mu *= 10
            if mu > 1e10:
                converged = True  # no descent direction left at any regularisation
                break
    return X, U, cost, it, converged


def ilqr(dyn, p, x0, *, dt: float, substeps: int, n_steps: int, Q: float, R: float, u_max: NDArray[np.float64],
         uref_fn=zero_reference, initial_guesses: list[NDArray[np.float64]] | None = None,
         max_iter: int = 200, tol: float = 1e-7, Qf: float | None = None, wrap: bool = False,
         q_weights: NDArray[np.float64] | None = None) -> OptimumResult:
    """Run iLQR from each initial control sequence and keep the lowest cost (terminal weight ``Qf``, default Q).

    ``wrap``: the error charged is the first m states wrapped to ``[-pi, pi)`` (the pendulum angle), as
    the closed loops are charged; otherwise the states themselves. ``q_weights`` (N + 1,): a factor on the
    error weight of each step (a heavy one after a time makes the optimum hold the error near zero from then
    on: the penalty form of a settling constraint); ``cost`` is then that weighted cost.
    """
    Qf = Q if Qf is None else float(Qf)
    u_max = np.asarray(u_max, float)
    m = u_max.shape[0]
    x0 = np.asarray(x0, float)
    guesses = [np.asarray(g, float).reshape(n_steps, m) for g in (initial_guesses or [np.zeros((n_steps, m))])]
    bound = np.where(np.isfinite(u_max), u_max, 1e12)
    best, costs, convs, ib = None, [], [], 0
    for i, g in enumerate(guesses):
        X, U, c, it, conv = _ilqr_one(dyn, p, x0, g, dt, substeps, Q, R, bound, uref_fn, max_iter, tol, Qf, wrap,
                                      q_weights)
        costs.append(float(c))
        convs.append(bool(conv))
        if best is None or c < best[2]:
            best, ib = (X, U, c, it, conv), i
    X, U, c, it, conv = best
    return OptimumResult(cost=c, U=U, X=X, iterations=it, converged=conv, starts=len(guesses),
                         start_costs=tuple(costs), start_converged=tuple(convs), best_start=ib)
