"""Small fixed-size vectors and matrices inside kernels: products and a linear solve written as loops.

numba compiles ``A @ B`` and ``np.linalg.inv`` through its BLAS/LAPACK bindings: about a second of
compiling per shape in every kernel that uses them (``_dot2_codegen``, the LAPACK wrappers), for matrices of
2 x 2 to 5 x 5 where the call costs more than the arithmetic. These loops compile in a fraction of that and
run faster at these sizes. Each sum runs over the inner index in ascending order from 0.0 (the order a
reader would write), so results differ from BLAS's (blocked, fused multiply-add) in the last bits only.
"""

import numpy as np

from nanoctl._jit import kernel

__all__ = ["vec4", "norm_vec", "norm_mat", "matmul_into", "matmul_tn_into", "matmul_nt_into", "matvec_into",
           "matvec_tn_into", "solve_into"]


@kernel(inline=True)
def vec4(a, b, c, d):
    """``np.array([a, b, c, d])`` as float64, without the list a kernel would otherwise build."""
    out = np.empty(4)
    out[0] = a
    out[1] = b
    out[2] = c
    out[3] = d
    return out


@kernel(inline=True)
def norm_vec(w):
    """``sqrt(sum w^2)`` of a vector, summed in order without a temporary (``np.sqrt(np.sum(w * w))``)."""
    acc = 0.0
    for i in range(w.shape[0]):
        acc += w[i] * w[i]
    return np.sqrt(acc)


@kernel(inline=True)
def norm_mat(W):
    """Frobenius norm of a matrix, summed in row-major order without a temporary: the same sum, in the same
    order, as ``np.sqrt(np.sum(W * W))`` in a kernel (numba's ``np.sum`` adds the elements one by one)."""
    acc = 0.0
    for i in range(W.shape[0]):
        for j in range(W.shape[1]):
            acc += W[i, j] * W[i, j]
    return np.sqrt(acc)


@kernel
def matmul_into(A, B, out):
    """``out = A B`` (A (n, k), B (k, p), out (n, p))."""
    n, kk = A.shape
    p = B.shape[1]
    for i in range(n):
        for j in range(p):
            acc = 0.0
            for q in range(kk):
                acc += A[i, q] * B[q, j]
            out[i, j] = acc


@kernel
def matmul_tn_into(A, B, out):
    """``out = A^T B`` (A (k, n), B (k, p), out (n, p))."""
    kk, n = A.shape
    p = B.shape[1]
    for i in range(n):
        for j in range(p):
            acc = 0.0
            for q in range(kk):
                acc += A[q, i] * B[q, j]
            out[i, j] = acc


@kernel
def matmul_nt_into(A, B, out):
    """``out = A B^T`` (A (n, k), B (p, k), out (n, p))."""
    n, kk = A.shape
    p = B.shape[0]
    for i in range(n):
        for j in range(p):
            acc = 0.0
            for q in range(kk):
                acc += A[i, q] * B[j, q]
            out[i, j] = acc


@kernel
def matvec_into(A, x, out):
    """``out = A x`` (A (n, k), x (k,), out (n,))."""
    n, kk = A.shape
    for i in range(n):
        acc = 0.0
        for q in range(kk):
            acc += A[i, q] * x[q]
        out[i] = acc


@kernel
def matvec_tn_into(A, x, out):
    """``out = A^T x`` (A (k, n), x (k,), out (n,))."""
    kk, n = A.shape
    for i in range(n):
        acc = 0.0
        for q in range(kk):
            acc += A[q, i] * x[q]
        out[i] = acc


@kernel
def solve_into(M, B, LU, X):
    """``X = M^-1 B`` (M (n, n), B (n, p)) by Gaussian elimination with partial pivoting (Golub & Van Loan,
    Matrix Computations, 4th ed., Alg. 3.4.1, then forward and back substitution); ``LU`` (n, n) is work
    space. Returns False when a pivot is exactly zero (M singular), X then undefined."""
    n = M.shape[0]
    p = B.shape[1]
    for i in range(n):
        for j in range(n):
            LU[i, j] = M[i, j]
        for j in range(p):
            X[i, j] = B[i, j]
    for c in range(n):
        r = c  # the pivot: the largest magnitude in column c at or below the diagonal
        for i in range(c + 1, n):
            if abs(LU[i, c]) > abs(LU[r, c]):
                r = i
        if LU[r, c] == 0.0:
            return False
        if r != c:
            for j in range(n):
                LU[c, j], LU[r, j] = LU[r, j], LU[c, j]
            for j in range(p):
                X[c, j], X[r, j] = X[r, j], X[c, j]
        for i in range(c + 1, n):
            f = LU[i, c] / LU[c, c]
            for j in range(c, n):
                LU[i, j] -= f * LU[c, j]
            for j in range(p):
                X[i, j] -= f * X[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(p):
            acc = X[c, j]
            for q in range(c + 1, n):
                acc -= LU[c, q] * X[q, j]
            X[c, j] = acc / LU[c, c]
    return True
