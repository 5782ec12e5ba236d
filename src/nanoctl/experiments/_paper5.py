"""Shared machinery of the paper-5 experiments (pendulum, two-link arm): settings, trials, metrics.

A *trial* is one closed loop from the initial state with its own child seed:
``SeedSequence(seed).spawn(trials)[i].spawn(2)`` gives the disturbance stream
(shared by every controller of that trial: same plant, same noise) and the
NN-weight stream. Controllers:

- ``state_feedback`` / ``output_feedback``: our working adaptive critic (every
  departure from the paper is a ``Deviation:`` in ``nanoctl.control.adaptive_critic``
  and ``nanoctl.observers.nn_observer``);
- ``*_as_printed``: the scheme exactly as printed (Eq. (9), (15), (16), (24),
  (28), (36), (52), paper 5, with the literal mapping x2 = y + T y');
- baselines (linear state feedback ``u = u_ff(x) - K x``, zero control).
"""

from __future__ import annotations

from typing import Any, Callable, Literal

import numpy as np
from pydantic import Field

from nanoctl._jit import kernel, pure
from nanoctl.config import StrictModel
from nanoctl.control import adaptive_critic as ac
from nanoctl.control.optimum import zero_reference
from nanoctl.observers import nn_observer as nob
from nanoctl.sim.affine_loop import run_arrays
from nanoctl.sim.integrators import rk4_zoh
from nanoctl.sim.saturation import saturate

__all__ = ["CriticSettings", "ObserverSettings", "trial_streams", "run_critic_trial", "run_linear_trial", "linear_loop",
           "settle_index", "TrialResult", "map_trials"]


class CriticSettings(StrictModel):
    """Adaptive-critic parameters (see ``nanoctl.control.adaptive_critic``)."""

    n_a: int = Field(10, ge=1, le=1000)
    n_c: int = Field(10, ge=1, le=1000)
    alpha_a: float = Field(0.1, ge=0)
    alpha_c: float = Field(0.01, ge=0)
    gamma: float = Field(0.5, ge=0, le=1)
    l1: float = Field(0.1, ge=-1, le=1)
    Q: float = Field(0.1, ge=0)
    R: float = Field(0.1, ge=0)
    mapping: Literal["as_printed", "filtered"] = "as_printed"
    lam: float = Field(0.5, gt=0)
    critic_rule: Literal["as_printed", "residual_gradient"] = "as_printed"
    jbar_weight: float = Field(1.0, ge=0)
    anti_windup: bool = False
    kv: float = Field(0.0, ge=0)
    bounded: bool = True  # apply the experiment's torque bound (False: the paper's unbounded actuator)
    v_scale: float = Field(1.0, gt=0)


class ObserverSettings(StrictModel):
    """NN observer parameters (see ``nanoctl.observers.nn_observer``)."""

    kind: Literal["as_printed", "residual"] = "as_printed"
    n_o: int = Field(5, ge=1, le=1000)
    alpha_o: float = Field(0.8, ge=0)
    l2: float = 0.5
    L1: float = Field(0.8, gt=0, lt=2)
    L2: float = Field(0.4, gt=0, lt=4)
    b0: float = 1.0
    v_scale: float = Field(1.0, gt=0)


def trial_streams(seed: int, trials: int) -> list[tuple[np.random.Generator, np.random.Generator]]:
    """Per trial: (disturbance generator, NN-weight generator), independent and reproducible."""
    out = []
    for child in np.random.SeedSequence(seed).spawn(trials):
        a, b = child.spawn(2)
        out.append((np.random.default_rng(a), np.random.default_rng(b)))
    return out


def map_trials(fn: Callable[[int, np.random.Generator, np.random.Generator], Any], seed: int, trials: int, *,
               workers: int = 2, bar=None) -> list[Any]:
    """``[fn(i, disturbance_rng, weight_rng) for each trial]`` on local processes, results in trial order.

    :func:`nanoctl.experiments.executor.map_local`: forked processes, ``fn`` may be a closure; every trial
    has its own generators, so the results do not depend on the number of workers or their scheduling.
    """
    from nanoctl.experiments.executor import map_local

    streams = trial_streams(seed, trials)
    return map_local(lambda i: fn(i, *streams[i]), range(trials), workers=workers,
                     on_done=(lambda i, r: bar.update(1)) if bar is not None else None)


class TrialResult(dict):
    """Arrays of one trial: t, X, U, J, r, ec, En, Xhat, norms, n_done, diverged."""


def _ac_config(s: CriticSettings, *, m: int, dt: float, u_max: np.ndarray, wrap: bool) -> ac.AdaptiveCriticConfig:
    return ac.AdaptiveCriticConfig(m=m, dt=dt, n_a=s.n_a, n_c=s.n_c, alpha_a=s.alpha_a, alpha_c=s.alpha_c,
                                   gamma=s.gamma, l1=s.l1, Q=s.Q, R=s.R, mapping=s.mapping, lam=s.lam,
                                   wrap_angle=wrap, critic_rule=s.critic_rule, jbar_weight=s.jbar_weight,
                                   anti_windup=s.anti_windup, kv=s.kv, u_max=tuple(u_max if s.bounded else np.full(m, np.inf)),
                                   v_scale=s.v_scale)


def run_critic_trial(*, dyn, p, x0: np.ndarray, dt: float, substeps: int, n_steps: int, dist: np.ndarray,
                     dist_mode: int, u_max: np.ndarray, wrap: bool, critic: CriticSettings,
                     observer: ObserverSettings | None, weight_rng: np.random.Generator,
                     x_bound: float = 1e6, compiled: bool = True) -> TrialResult:
    """One closed loop of the adaptive critic (with the NN observer when ``observer`` is given)."""
    m = u_max.shape[0]
    cfg = _ac_config(critic, m=m, dt=dt, u_max=u_max, wrap=wrap)
    ocfg = None
    if observer is not None:
        ocfg = nob.NNObserverConfig(m=m, dt=dt, kind=observer.kind, n_o=observer.n_o, alpha_o=observer.alpha_o,
                                    l2=observer.l2, L1=observer.L1, L2=observer.L2, b0=observer.b0, wrap_angle=wrap,
                                    v_scale=observer.v_scale)
    a = run_arrays(dyn, p, cfg, ocfg, x0=x0, n_steps=n_steps, rng=weight_rng, dist=dist, dist_mode=dist_mode,
                   substeps=substeps, x_bound=x_bound, compiled=compiled)
    return TrialResult(**a)


@kernel
def linear_loop(dyn, p, x0, dt, substeps, dist, dist_mode, u_max, K, wrap, uref_fn, x_bound, X, U):
    """Closed loop ``u = sat(u_ref(x) - K [e; x'])`` into ``X`` (n+1, 2m) and ``U`` (n, m); returns the steps done.

    ``e`` is the position error to zero (wrapped to (-pi, pi] when ``wrap``); ``u_ref`` a kernel
    ``(x, p) -> u`` (zero, or the gravity torque of the arm); the disturbance enters the input
    (``dist_mode`` 1) or the velocities after each sample (0), as in the learning controllers' loop.
    """
    n_steps, m = U.shape
    x = x0.copy()
    X[0] = x
    e = np.empty(2 * m)
    for k in range(n_steps):
        for i in range(2 * m):
            e[i] = x[i]
        if wrap:
            for i in range(m):
                e[i] = (e[i] + np.pi) % (2 * np.pi) - np.pi
        u = uref_fn(x, p) - K @ e
        u = saturate(u, u_max)
        ua = u + dist[k] if dist_mode == 1 else u
        x = rk4_zoh(dyn, k * dt, x, ua, p, dt, substeps)
        if dist_mode == 0:
            for i in range(m):
                x[m + i] += dist[k, i]
        U[k] = u
        X[k + 1] = x
        big = False
        for i in range(2 * m):
            if not np.isfinite(x[i]) or abs(x[i]) > x_bound:
                big = True
        if big:
            return k + 1
    return n_steps


def run_linear_trial(*, dyn, p, x0: np.ndarray, dt: float, substeps: int, n_steps: int, dist: np.ndarray,
                     dist_mode: int, u_max: np.ndarray, K: np.ndarray, wrap: bool,
                     uref_fn=zero_reference, x_bound: float = 1e6, compiled: bool = True) -> TrialResult:
    """``u = sat(u_ref(x) - K [e; x'])`` with e the (wrapped) position error; same plant and noise.

    ``uref_fn`` is a kernel ``(x, p) -> u`` (default zero; the arm's gravity feed-forward is
    ``nanoctl.plants.two_link.two_link_gravity_of_state``). ``compiled=False`` runs the same source uncompiled.
    """
    m = u_max.shape[0]
    X = np.zeros((n_steps + 1, 2 * m))
    U = np.zeros((n_steps, m))
    loop = linear_loop if compiled else pure(linear_loop)
    dist2 = np.ascontiguousarray(np.asarray(dist, float).reshape(n_steps, -1))
    n = int(loop(dyn, p, np.asarray(x0, float), float(dt), int(substeps), dist2, int(dist_mode), np.asarray(u_max, float),
                 np.ascontiguousarray(K, dtype=float), bool(wrap), uref_fn, float(x_bound), X, U))
    return TrialResult(t=np.arange(n + 1) * dt, X=X[:n + 1], U=U[:n], n_done=n, diverged=n < n_steps)


def settle_index(err: np.ndarray, tol: float) -> int | None:
    """First index after which ``max|err| < tol`` holds to the end (None if the last sample is outside)."""
    a = np.max(np.abs(err.reshape(err.shape[0], -1)), axis=1)
    bad = np.flatnonzero(a >= tol)
    if bad.size == 0:
        return 0
    if bad[-1] == a.shape[0] - 1:
        return None
    return int(bad[-1] + 1)


def summarize_costs(values: list[float]) -> dict[str, Any]:
    """Mean, worst (max), std over finite values and the count of non-finite ones."""
    v = np.asarray(values, float)
    f = v[np.isfinite(v)]
    return {"mean": float(f.mean()) if f.size else None, "worst": float(f.max()) if f.size else None,
            "std": float(f.std()) if f.size else None, "n_finite": int(f.size), "n_diverged": int(v.size - f.size)}
