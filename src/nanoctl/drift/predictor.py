"""One-step-ahead drift predictors (Sec. III.C and IV, paper 2) and the baselines they are compared with.

Every predictor follows the :class:`Predictor` protocol: ``advance(t, drift,
temperature=None)`` receives the whole history of measurements so far and
returns ``(new_predictor, drift_next)``, the predictor's state after learning
from that history and its prediction at the next imaging instant. Predictors
are frozen; "learning" returns a new object.

- :class:`LastValuePredictor`: ``d_{k+1} = d_k``.
- :class:`ConstantVelocityPredictor`: ``d_{k+1} = 2 d_k - d_{k-1}``.
- :class:`KalmanCVPredictor`: a constant-velocity Kalman filter (the approach of
  Mokaberi and Requicha [1]_ that paper 2 argues against).
- :class:`NNPredictor`: the two-layer NN of Fig. 8, paper 2 (N = 8 past drifts
  plus optional temperature, N_2 = 50 tanh hidden units, linear output,
  weights initialised in [0, 1], Levenberg-Marquardt on the first 20
  measurements, then online retraining on the most recent 50).

Symbols: ``d_k`` drift measurement at ``t_k`` (per axis), ``N`` history length,
``N_2`` hidden units, ``V`` hidden weights (N_in + 1, N_2), ``W`` output weights (N_2 + 1,).

References
----------
.. [1] B. Mokaberi and A. A. G. Requicha, "Compensation of scanner creep and
   hysteresis for AFM nanomanipulation", IEEE T-ASE 5(2), 2008 (drift part:
   "Towards automatic nanomanipulation: drift compensation in scanning probe
   microscopes", ICRA 2004). DOI 10.1109/ROBOT.2004.1307197.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["Predictor", "LastValuePredictor", "ConstantVelocityPredictor", "KalmanCVPredictor", "NNPredictor",
           "one_step_predictions"]


@runtime_checkable
class Predictor(Protocol):
    """A one-step-ahead drift predictor (frozen; learning returns a new predictor)."""

    def advance(self, t: NDArray[np.float64], drift: NDArray[np.float64], *,
                temperature: NDArray[np.float64] | None = None) -> tuple[Predictor, NDArray[np.float64]]:
        """Learn from the history ``(t (K,), drift (K, m))`` and predict the drift at the next instant (m,)."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class LastValuePredictor:
    """``d_{k+1} = d_k`` (no drift between frames)."""

    def advance(self, t, drift, *, temperature=None):
        """See :class:`Predictor`."""
        d = np.asarray(drift, dtype=float)
        return self, d[-1].copy()


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstantVelocityPredictor:
    """``d_{k+1} = d_k + (d_k - d_{k-1}) dt_next / (t_k - t_{k-1})``, with the last spacing as ``dt_next``.

    With one sample it predicts the last value.
    """

    def advance(self, t, drift, *, temperature=None):
        """See :class:`Predictor`."""
        d = np.asarray(drift, dtype=float)
        if d.shape[0] < 2:
            return self, d[-1].copy()
        return self, 2.0 * d[-1] - d[-2]


@dataclass(frozen=True, slots=True, kw_only=True)
class KalmanCVPredictor:
    """Constant-velocity Kalman filter per axis; predicts ``x_{k+1|k}``.

    State ``[d, v]``, ``F = [[1, dt], [0, 1]]``, white-acceleration process noise
    ``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` with ``q = accel_std^2``, and
    measurement noise ``R = measurement_std^2``. The filter is re-run over the
    whole history at each call (it is cheap and keeps the object stateless).

    Parameters
    ----------
    measurement_std : float  [m]
        Standard deviation of a drift measurement (default 0.5 nm, our
        block-phase-correlation error on simulated frames of 1 nm pixels).
    accel_std : float  [m s^-1.5]
        Spectral density (square root) of the white drift acceleration.
        Default 2e-13: the velocity random walk grows by about 0.003 nm/s
        per 256 s frame, of the order of the paper's 0.01 to 0.1 nm/s range.
    """

    measurement_std: float = 0.5e-9
    accel_std: float = 2e-13

    def __post_init__(self) -> None:
        if not (self.measurement_std > 0 and self.accel_std > 0):
            raise InputError(f"KalmanCVPredictor: measurement_std and accel_std must be > 0, got "
                             f"{self.measurement_std}, {self.accel_std}.")

    def advance(self, t, drift, *, temperature=None):
        """See :class:`Predictor`."""
        t = np.asarray(t, dtype=float)
        d = np.asarray(drift, dtype=float)
        K, m = d.shape
        R = self.measurement_std ** 2
        q = self.accel_std ** 2
        dt_next = float(t[-1] - t[-2]) if K > 1 else 1.0
        out = np.empty(m)
        for j in range(m):
            x = np.array([d[0, j], 0.0])
            P = np.diag([R, (10 * self.measurement_std / dt_next) ** 2])
            for k in range(1, K):
                dt = t[k] - t[k - 1]
                F = np.array([[1.0, dt], [0.0, 1.0]])
                Q = q * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
                x = F @ x
                P = F @ P @ F.T + Q
                S = P[0, 0] + R
                Kg = P[:, 0] / S
                x = x + Kg * (d[k, j] - x[0])
                P = P - np.outer(Kg, P[0, :])
            out[j] = x[0] + dt_next * x[1]
        return self, out


@dataclass(frozen=True, slots=True, kw_only=True)
class NNPredictor:
    """The two-layer NN predictor of Fig. 8 and Sec. IV, paper 2, one network per axis.

    Parameters
    ----------
    n_history : int
        ``N``, past drift measurements fed to the input layer (8, Sec. IV, paper 2).
    n_hidden : int
        ``N_2``, tanh hidden units (50, Sec. IV, paper 2).
    use_temperature : bool
        Feed the temperature as an extra input (Sec. III.C, paper 2).
    n_initial : int
        Measurements used for the first, offline Levenberg-Marquardt fit (20, Sec. IV, paper 2).
    n_window : int
        Most recent measurements used for each online retraining (50, Sec. IV, paper 2).
    max_nfev : int
        Evaluation budget of the offline ``least_squares`` fit.
    max_nfev_online : int
        Evaluation budget of each online retraining (warm-started from the previous weights).
    seed : int
        Seed of the weight initialisation (uniform in [0, 1], Sec. IV, paper 2).
    weights : tuple of ndarray or None
        Learned parameter vector per axis (state; None before the first fit).

    Notes
    -----
    ``d_hat_{k+1} = W^T [tanh(V^T [x; 1]); 1]`` with
    ``x = [d_{k-N+1}, ..., d_k, T_k]``. Training minimises the squared one-step
    error with ``scipy.optimize.least_squares(method="lm")`` over all of ``V``
    and ``W``; each retraining starts from the previous weights.

    Deviation: the paper feeds raw drift values. A tanh network with weights in
    [0, 1] saturates on raw drift (hundreds of nm, growing without bound), and
    cannot extrapolate a growing drift beyond its training range. We feed the
    window relative to its last value, scaled by the spread of the training
    increments (``x = (d_{k-N+1..k} - d_k) / s``), and predict the increment
    ``(d_{k+1} - d_k) / s``; the temperature input is centred and scaled the same
    way. This is a change of variables of the same network, not a different model.

    Deviation: before ``n_initial`` measurements (and before ``N + 2``) there is
    nothing to train on; the predictor then falls back to constant velocity.
    """

    n_history: int = 8  # Sec. IV, paper 2
    n_hidden: int = 50  # Sec. IV, paper 2
    use_temperature: bool = False
    n_initial: int = 20  # Sec. IV, paper 2
    n_window: int = 50  # Sec. IV, paper 2
    max_nfev: int = 50
    max_nfev_online: int = 3
    seed: int = 0
    weights: tuple[NDArray[np.float64], ...] | None = None

    def __post_init__(self) -> None:
        if self.n_history < 1 or self.n_hidden < 1:
            raise InputError(f"NNPredictor: n_history and n_hidden must be >= 1, got {self.n_history}, {self.n_hidden}.")
        if self.n_window < self.n_history + 2 or self.n_initial < self.n_history + 2:
            raise InputError(f"NNPredictor: n_initial and n_window must be >= n_history + 2 = {self.n_history + 2}, "
                             f"got {self.n_initial}, {self.n_window}.")

    @property
    def n_inputs(self) -> int:
        """Input-layer size ``N`` (+1 with temperature)."""
        return self.n_history + (1 if self.use_temperature else 0)

    def _unpack(self, p: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        n_v = (self.n_inputs + 1) * self.n_hidden
        return p[:n_v].reshape(self.n_inputs + 1, self.n_hidden), p[n_v:]

    def _forward(self, p: NDArray[np.float64], X: NDArray[np.float64]) -> NDArray[np.float64]:
        V, W = self._unpack(p)
        h = np.tanh(X @ V[:-1] + V[-1])  # hidden layer, tanh (Sec. IV, paper 2)
        return h @ W[:-1] + W[-1]  # linear output layer

    def _init_weights(self, axis: int) -> NDArray[np.float64]:
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, axis]))
        n_p = (self.n_inputs + 1) * self.n_hidden + self.n_hidden + 1
        return rng.uniform(0.0, 1.0, size=n_p)  # initial weights in [0, 1], Sec. IV, paper 2

    @staticmethod
    def _scale(z: NDArray[np.float64]) -> float:
        inc = np.diff(z)
        s = float(np.std(inc)) + float(np.mean(np.abs(inc)))
        return s if s > 0 else 1.0

    def _pairs(self, z, tn, s):
        X, y = [], []
        N = self.n_history
        for i in range(N - 1, z.size - 1):
            # Deviation: the window relative to its last value and scaled, and the increment as the target
            # (the paper feeds raw drift; see the class Notes).
            w = (z[i - N + 1:i + 1] - z[i]) / s
            if tn is not None:
                w = np.append(w, tn[i])
            X.append(w)
            y.append((z[i + 1] - z[i]) / s)
        return np.array(X).reshape(len(X), self.n_inputs), np.array(y)

    def _jac(self, p: NDArray[np.float64], X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Analytic Jacobian of :meth:`_forward` with respect to the parameter vector."""
        V, W = self._unpack(p)
        h = np.tanh(X @ V[:-1] + V[-1])
        g = (1.0 - h * h) * W[:-1]  # (n, N2): d out / d pre-activation
        n = X.shape[0]
        Xb = np.hstack([X, np.ones((n, 1))])  # (n, N_in + 1)
        dV = (Xb[:, :, None] * g[:, None, :]).reshape(n, -1)  # d out / d V[i, j], row-major like V
        return np.hstack([dV, h, np.ones((n, 1))])

    def _fit(self, p0: NDArray[np.float64], X: NDArray[np.float64], y: NDArray[np.float64], max_nfev: int) -> NDArray[np.float64]:
        """Levenberg-Marquardt (MINPACK through ``scipy.optimize.least_squares(method="lm")``)."""
        from scipy.optimize import least_squares

        # Deviation: "lm" needs at least as many residuals as parameters; 20 measurements give 11 pairs for
        # about 500 weights. We append a small ridge residual lam * (p - p0) (lam = 1e-3), which keeps the
        # problem well posed for MINPACK's LM and anchors the online retraining to the previous weights.
        lam = 1e-3
        eye = lam * np.eye(p0.size)

        def resid(p):
            return np.concatenate([self._forward(p, X) - y, lam * (p - p0)])

        def jac(p):
            return np.vstack([self._jac(p, X), eye])

        return least_squares(resid, p0, jac=jac, method="lm", max_nfev=max_nfev).x

    def _pairs_axis(self, z: NDArray[np.float64], temp: NDArray[np.float64] | None):
        s = self._scale(z)
        tn = None
        if temp is not None:
            tn = (temp - float(np.mean(temp))) / (float(np.std(temp)) or 1.0)
        X, y = self._pairs(z, tn, s)
        return X, y

    def advance(self, t, drift, *, temperature=None):
        """See :class:`Predictor`. LM on the first ``n_initial`` samples, then retraining on the last ``n_window``."""
        d = np.asarray(drift, dtype=float)
        K, m = d.shape
        if self.use_temperature and temperature is None:
            raise InputError("NNPredictor(use_temperature=True) needs temperature samples.")
        temp = np.asarray(temperature, dtype=float).reshape(-1) if self.use_temperature else None
        if K < self.n_initial:
            # Deviation: nothing to train on yet; constant velocity until n_initial measurements exist.
            return self, (2.0 * d[-1] - d[-2]) if K >= 2 else d[-1].copy()
        weights = []
        pred = np.empty(m)
        for j in range(m):
            if self.weights is None:
                # offline Levenberg-Marquardt on the first n_initial measurements (Sec. IV, paper 2)
                sl = slice(0, self.n_initial)
                X, y = self._pairs_axis(d[sl, j], None if temp is None else temp[sl])
                pj = self._fit(self._init_weights(j), X, y, self.max_nfev)
            else:
                pj = self.weights[j]
            if K > self.n_initial:
                # online retraining on the most recent n_window measurements (Sec. IV, paper 2)
                sl = slice(max(0, K - self.n_window), K)
                X, y = self._pairs_axis(d[sl, j], None if temp is None else temp[sl])
                pj = self._fit(pj, X, y, self.max_nfev_online)
            weights.append(pj)
            # predict from the last N values, normalised like the training window
            sl = slice(max(0, K - self.n_window), K)
            z = d[sl, j]
            s = self._scale(z)
            x = (d[K - self.n_history:K, j] - d[K - 1, j]) / s
            if temp is not None:
                tw = temp[sl]
                x = np.append(x, (temp[K - 1] - float(np.mean(tw))) / (float(np.std(tw)) or 1.0))
            pred[j] = d[K - 1, j] + s * float(self._forward(pj, x[None, :])[0])
        return dataclasses.replace(self, weights=tuple(weights)), pred


def one_step_predictions(predictor: Predictor, t: NDArray[np.float64], drift: NDArray[np.float64], *,
                         temperature: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Run a predictor causally over a series: row ``k`` is the prediction of ``drift[k]`` from ``drift[:k]``.

    Parameters
    ----------
    predictor : Predictor
    t : ndarray, shape (K,)  [s]
    drift : ndarray, shape (K, m)
    temperature : ndarray, shape (K,), optional

    Returns
    -------
    ndarray, shape (K, m)
        Predictions; row 0 is NaN (nothing to predict from).
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(drift, dtype=float)
    if d.ndim == 1:
        d = d[:, None]
    out = np.full(d.shape, np.nan)
    p = predictor
    for k in range(1, d.shape[0]):
        p, out[k] = p.advance(t[:k], d[:k], temperature=None if temperature is None else temperature[:k])
    return out
