"""The small-matrix loops of nanoctl.numerics.small against NumPy/LAPACK, and the DARE of the arm's critic
against scipy's solver."""

import numpy as np
import pytest
import scipy.linalg as sl

from nanoctl._jit import kernel, pure
from nanoctl.numerics.small import (matmul_into, matmul_nt_into, matmul_tn_into, matvec_into, matvec_tn_into,
                                    norm_mat, norm_vec, solve_into)


@pytest.mark.parametrize("shape", [(2, 2, 2), (4, 4, 4), (3, 5, 2), (1, 2, 1)])
def test_products_match_numpy(shape):
    n, k, p = shape
    rng = np.random.default_rng(n * 100 + k * 10 + p)
    A, B = rng.standard_normal((n, k)), rng.standard_normal((k, p))
    out = np.empty((n, p))
    matmul_into(A, B, out)
    np.testing.assert_allclose(out, A @ B, rtol=1e-14, atol=1e-14)
    At = np.ascontiguousarray(A.T)  # (k, n)
    matmul_tn_into(At, B, out)
    np.testing.assert_allclose(out, A @ B, rtol=1e-14, atol=1e-14)
    Bt = np.ascontiguousarray(B.T)  # (p, k)
    matmul_nt_into(A, Bt, out)
    np.testing.assert_allclose(out, A @ B, rtol=1e-14, atol=1e-14)
    x, v = rng.standard_normal(k), np.empty(n)
    matvec_into(A, x, v)
    np.testing.assert_allclose(v, A @ x, rtol=1e-14, atol=1e-14)
    matvec_tn_into(At, x, v)
    np.testing.assert_allclose(v, A @ x, rtol=1e-14, atol=1e-14)


def test_products_sum_in_ascending_order():
    # 1 + 1e16 - 1e16 in this order is 0 in binary64; a sum that started elsewhere (or fused) would differ
    A = np.array([[1.0, 1e16, -1e16]])
    B = np.ones((3, 1))
    out = np.empty((1, 1))
    matmul_into(A, B, out)
    assert out[0, 0] == 0.0
    pure(matmul_into)(A, B, out)
    assert out[0, 0] == 0.0


def test_solve_pivots_and_refuses_singular():
    M = np.array([[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]])  # zero leading pivot: needs a row swap
    B = np.arange(6.0).reshape(3, 2)
    X, LU = np.empty((3, 2)), np.empty((3, 3))
    assert solve_into(M, B, LU, X)
    np.testing.assert_allclose(X, np.linalg.solve(M, B), rtol=1e-13, atol=1e-13)
    rng = np.random.default_rng(3)
    M4 = rng.standard_normal((4, 4)) + 4 * np.eye(4)
    B4 = rng.standard_normal((4, 8))
    X4, LU4 = np.empty((4, 8)), np.empty((4, 4))
    assert solve_into(M4, B4, LU4, X4)
    np.testing.assert_allclose(M4 @ X4, B4, rtol=1e-12, atol=1e-12)
    S = np.array([[1.0, 2.0], [2.0, 4.0]])  # rank 1: the second pivot is exactly zero
    assert not solve_into(S, np.ones((2, 1)), np.empty((2, 2)), np.empty((2, 1)))


@kernel
def _numba_sum_norm(W):
    return np.sqrt(np.sum(W * W))


def test_norms_are_the_sequential_sum():
    # the same bits as np.sqrt(np.sum(W * W)) in a kernel (numba adds the elements one by one, in order),
    # which the pushing loops used before: their recorded norms are unchanged
    rng = np.random.default_rng(7)
    W = rng.standard_normal((9, 3)) * 10.0 ** rng.integers(-8, 8, (9, 3))
    assert norm_mat(W) == _numba_sum_norm(W)
    w = W[:, 0].copy()
    assert norm_vec(w) == _numba_sum_norm(w)
    assert norm_mat(np.array([[3.0, 4.0]])) == 5.0


def test_arm_critic_dare_matches_scipy():
    from nanoctl.control.arm_model_learning import _dare

    rng = np.random.default_rng(11)
    dt = 0.01
    for _ in range(4):
        B = rng.standard_normal((2, 2)) * 0.05
        A = np.eye(4)
        A[0, 2] = A[1, 3] = dt
        Bv = np.vstack([0.5 * dt * B, B])
        P = _dare(A, Bv, 3.0, 0.1, 60)
        want = sl.solve_discrete_are(A, Bv, np.diag([3.0, 3.0, 0.0, 0.0]), 0.1 * np.eye(2))
        assert np.max(np.abs(P - want)) <= 1e-12 * np.max(np.abs(want))


def _backward_pass_numpy(X, U, Ur, A, B, Jr, Qv, R, mu, u_max):
    """The iLQR backward pass in NumPy matrix notation (the formulation the loops replaced), as the reference."""
    N, m = U.shape
    n = X.shape[1]
    E = np.eye(n)[:m]
    Vx = 2 * Qv[N] * E.T @ E @ X[N]
    Vxx = 2 * Qv[N] * E.T @ E
    kff, K = np.empty((N, m)), np.empty((N, m, n))
    for k in range(N - 1, -1, -1):
        Ak, Bk, Jk, du = A[k], B[k], Jr[k], U[k] - Ur[k]
        lx = 2 * Qv[k] * E.T @ E @ X[k] - 2 * R * Jk.T @ du
        Vreg = Vxx + mu * np.eye(n)
        Qx, Qu = lx + Ak.T @ Vx, 2 * R * du + Bk.T @ Vx
        Qxx = 2 * R * Jk.T @ Jk + 2 * Qv[k] * E.T @ E + Ak.T @ Vxx @ Ak
        Quu = 2 * R * np.eye(m) + Bk.T @ Vreg @ Bk
        Qux = -2 * R * Jk + Bk.T @ Vreg @ Ak
        kk, KK = -np.linalg.solve(Quu, Qu), -np.linalg.solve(Quu, Qux)
        for j in range(m):
            if abs(U[k, j] + kk[j]) >= u_max[j]:
                kk[j] = np.clip(U[k, j] + kk[j], -u_max[j], u_max[j]) - U[k, j]
                KK[j] = 0.0
        kff[k], K[k] = kk, KK
        Vx = Qx + KK.T @ Quu @ kk + KK.T @ Qu + Qux.T @ kk
        Vxx = Qxx + KK.T @ Quu @ KK + KK.T @ Qux + Qux.T @ KK
        Vxx = 0.5 * (Vxx + Vxx.T)
    return kff, K


@pytest.mark.parametrize("n, m", [(2, 1), (4, 2)])
def test_ilqr_backward_pass_matches_the_numpy_formulation(n, m):
    from nanoctl.control.optimum import _backward_pass

    rng = np.random.default_rng(n)
    N = 60
    X, U, Ur = rng.standard_normal((N + 1, n)), rng.standard_normal((N, m)), rng.standard_normal((N, m))
    A = rng.standard_normal((N, n, n)) * 0.1 + np.eye(n)
    B, Jr = rng.standard_normal((N, n, m)), rng.standard_normal((N + 1, m, n)) * 0.1
    Qv, u_max = np.ones(N + 1), np.full(m, 2.5)  # some inputs saturate, some do not
    kff, K = np.empty((N, m)), np.empty((N, m, n))
    assert _backward_pass(X, U, Ur, A, B, Jr, Qv, 0.1, 1e-3, u_max, kff, K)
    kff_ref, K_ref = _backward_pass_numpy(X, U, Ur, A, B, Jr, Qv, 0.1, 1e-3, u_max)
    assert 0 < np.sum(np.all(K == 0.0, axis=2)) < N * m  # both branches of the control limits ran
    np.testing.assert_allclose(kff, kff_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(K, K_ref, rtol=1e-10, atol=1e-12)
