"""The two-layer approximator of the papers: ``y = W^T phi(V^T [x; 1])``.

Eq. (2.1)-(2.2), paper 1 and Eq. (4), paper 5: the input-layer weights ``V``
(bias row included, "the first column ... include the bias vectors", paper 1)
are drawn at random once and held; only the output weights ``W`` are tuned
online; ``phi = tanh``. Used by every controller and observer.

Symbols: ``x`` input (n_in,), ``V`` (n_in + 1, n_hidden), ``W`` (n_hidden, n_out).

Deviation: the papers do not give the distribution of ``V``. We draw
``V ~ U(-v_scale, v_scale)`` per entry, with ``v_scale`` configurable
(default 1), a common choice (Lewis, Jagannathan & Yesildirek 1999, Sec. 4.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError

__all__ = ["hidden", "hidden_into", "nn_output", "TwoLayerNN", "random_input_weights"]


@kernel(inline=True)
def hidden_into(V, x, out):
    """Write ``phi(V^T [x; 1])`` into ``out`` (no allocation); Eq. (2.1), paper 1."""
    n_in = x.shape[0]
    for j in range(V.shape[1]):
        acc = V[n_in, j]  # bias row
        for i in range(n_in):
            acc += V[i, j] * x[i]
        out[j] = np.tanh(acc)  # Eq. (2.1), paper 1: sigma = tanh


@kernel
def hidden(V, x):
    """Hidden-layer activations ``phi(V^T [x; 1])`` with ``phi = tanh``; Eq. (2.1), paper 1."""
    out = np.empty(V.shape[1])
    hidden_into(V, x, out)
    return out


@kernel
def nn_output(W, phi):
    """Network output ``W^T phi``; Eq. (2.2), paper 1 / Eq. (9), paper 5."""
    nh, m = W.shape
    y = np.zeros(m)
    for j in range(nh):
        for i in range(m):
            y[i] += W[j, i] * phi[j]
    return y


def random_input_weights(rng: np.random.Generator, n_in: int, n_hidden: int, scale: float = 1.0) -> NDArray[np.float64]:
    """Fixed random ``V`` of shape ``(n_in + 1, n_hidden)``, entries ``U(-scale, scale)``."""
    if n_in < 1 or n_hidden < 1:
        raise ConfigError(f"random_input_weights: n_in and n_hidden must be >= 1, got {n_in}, {n_hidden}.")
    return rng.uniform(-scale, scale, size=(n_in + 1, n_hidden))


@dataclass(frozen=True, slots=True, kw_only=True)
class TwoLayerNN:
    """A two-layer NN with fixed ``V`` and given ``W`` (a value, not a learner)."""

    V: NDArray[np.float64]
    W: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.V.shape[1] != self.W.shape[0]:
            raise ConfigError(f"TwoLayerNN: V has {self.V.shape[1]} hidden units, W has {self.W.shape[0]} rows.")

    def features(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Hidden activations for one input or a batch ``(N, n_in)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return hidden(self.V, x)
        return np.tanh(x @ self.V[:-1] + self.V[-1])

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``W^T phi(V^T [x; 1])`` for one input or a batch."""
        return self.features(x) @ self.W

    @staticmethod
    def fit_output_weights(V: NDArray[np.float64], X: NDArray[np.float64], Y: NDArray[np.float64], ridge: float = 1e-8) -> "TwoLayerNN":
        """Least-squares ``W`` for fixed random ``V`` (the random-feature property of [18], paper 5)."""
        Phi = np.tanh(np.asarray(X, float) @ V[:-1] + V[-1])
        Y = np.asarray(Y, float)
        Y2 = Y[:, None] if Y.ndim == 1 else Y
        W = np.linalg.solve(Phi.T @ Phi + ridge * np.eye(Phi.shape[1]), Phi.T @ Y2)
        return TwoLayerNN(V=V, W=W)
