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

from nanoctl.config import StrictModel
from nanoctl.control import adaptive_critic as ac
from nanoctl.control.linear import LinearFeedbackParams, linear_feedback_step
from nanoctl.control.optimum import zero_reference
from nanoctl.observers import nn_observer as nob
from nanoctl.plants.base import in_place_form
from nanoctl.sim.affine_loop import run_arrays
from nanoctl.sim.closed_loop import run_closed_loop

__all__ = ["CriticSettings", "ObserverSettings", "trial_streams", "run_critic_trial", "run_linear_trial",
           "critic_config", "observer_config", "settle_index", "TrialResult", "map_trials"]


class CriticSettings(StrictModel):
    """Adaptive-critic parameters (see ``nanoctl.control.adaptive_critic``)."""

    n_a: int = Field(10, ge=1, le=1000)  # [-], action NN hidden units, Table 1, paper 5
    n_c: int = Field(10, ge=1, le=1000)  # [-], critic NN hidden units, Table 1, paper 5
    alpha_a: float = Field(0.1, ge=0)  # [-], action NN learning rate, Table 1, paper 5
    alpha_c: float = Field(0.01, ge=0)  # [-], critic NN learning rate, Table 1, paper 5
    gamma: float = Field(0.5, ge=0, le=1)  # [-], discount factor of the cost-to-go, Table 1, paper 5
    l1: float = Field(0.1, ge=-1, le=1)  # [-], design gain l_1 of Eq. (28), Table 1, paper 5
    Q: float = Field(0.1, ge=0)  # [1/(output unit)^2], output-error weight of the cost, Table 1, paper 5
    R: float = Field(0.1, ge=0)  # [1/(input unit)^2], control weight of the cost, Table 1, paper 5
    mapping: Literal["as_printed", "filtered"] = "as_printed"  # error mapping: x2 = y + T y' as printed, or the filtered error
    lam: float = Field(0.5, gt=0)  # [s], filtered-error time constant (mapping = filtered only)
    critic_rule: Literal["as_printed", "residual_gradient"] = "as_printed"  # critic update: Eq. (24) as printed, or the residual gradient
    jbar_weight: float = Field(1.0, ge=0)  # [-], weight of J-bar in Eq. (28), 1 as printed
    anti_windup: bool = False  # stop the action NN learning while the input saturates
    kv: float = Field(0.0, ge=0)  # [input unit / error unit], fixed feedback -kv e_n beside the action NN (0 as printed)
    bounded: bool = True  # apply the experiment's torque bound (False: the paper's unbounded actuator)
    v_scale: float = Field(1.0, gt=0)  # [-], fixed random input weights V ~ U(-v_scale, v_scale)


class ObserverSettings(StrictModel):
    """NN observer parameters (see ``nanoctl.observers.nn_observer``)."""

    kind: Literal["as_printed", "residual"] = "as_printed"  # observer: Eq. (52) as printed, or the residual alpha-beta observer
    n_o: int = Field(5, ge=1, le=1000)  # [-], observer NN hidden units, Table 1, paper 5
    alpha_o: float = Field(0.8, ge=0)  # [-], observer NN learning rate, Table 1, paper 5
    l2: float = 0.5  # [-], design gain l_2 of Eq. (52), Table 1, paper 5
    L1: float = Field(0.8, gt=0, lt=2)  # [-], position injection gain (kind = residual; 0 < L1 < 2)
    L2: float = Field(0.4, gt=0, lt=4)  # [-], velocity injection gain (kind = residual; 0 < L2 < 4 - 2 L1)
    b0: float = 1.0  # [(unit of y'') / (unit of u)], nominal input gain (kind = residual)
    v_scale: float = Field(1.0, gt=0)  # [-], fixed random input weights V ~ U(-v_scale, v_scale)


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


def observer_config(o: ObserverSettings, *, m: int, dt: float, wrap: bool) -> nob.NNObserverConfig:
    """The NN observer configuration of the settings ``o``."""
    return nob.NNObserverConfig(m=m, dt=dt, kind=o.kind, n_o=o.n_o, alpha_o=o.alpha_o, l2=o.l2, L1=o.L1, L2=o.L2,
                                b0=o.b0, wrap_angle=wrap, v_scale=o.v_scale)


def critic_config(s: CriticSettings, *, m: int, dt: float, u_max: np.ndarray, wrap: bool) -> ac.AdaptiveCriticConfig:
    """The adaptive-critic configuration of the settings ``s`` (``u_max`` unless ``s.bounded`` is False)."""
    return _ac_config(s, m=m, dt=dt, u_max=u_max, wrap=wrap)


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
    ocfg = None if observer is None else observer_config(observer, m=m, dt=dt, wrap=wrap)
    a = run_arrays(dyn, p, cfg, ocfg, x0=x0, n_steps=n_steps, rng=weight_rng, dist=dist, dist_mode=dist_mode,
                   substeps=substeps, x_bound=x_bound, compiled=compiled)
    return TrialResult(**a)


def run_linear_trial(*, dyn, p, x0: np.ndarray, dt: float, substeps: int, n_steps: int, dist: np.ndarray,
                     dist_mode: int, u_max: np.ndarray, K: np.ndarray, wrap: bool,
                     uref_fn=zero_reference, x_bound: float = 1e6, compiled: bool = True) -> TrialResult:
    """``u = sat(u_ref(x) - K [e; x'])`` with e the (wrapped) position error; same plant and noise.

    Runs the generic loop :func:`nanoctl.sim.closed_loop.run_closed_loop` with the controller step
    :func:`nanoctl.control.linear.linear_feedback_step`. ``uref_fn`` is a kernel ``(x, p) -> u`` (default
    zero; the arm's gravity feed-forward is ``nanoctl.plants.two_link.two_link_gravity_of_state``).
    ``compiled=False`` runs the same source uncompiled.
    """
    m = u_max.shape[0]
    x0 = np.asarray(x0, float)
    X = np.zeros((n_steps + 1, x0.shape[0]))
    U = np.zeros((n_steps, m))
    dist2 = np.ascontiguousarray(np.asarray(dist, float).reshape(n_steps, -1))
    c = LinearFeedbackParams(K=np.ascontiguousarray(K, dtype=float), wrap=bool(wrap))
    n = int(run_closed_loop(dyn, in_place_form(dyn), p, linear_feedback_step, c, np.zeros(0), uref_fn, x0, float(dt),
                            int(substeps), np.zeros((n_steps, x0.shape[0])), dist2, int(dist_mode),
                            np.asarray(u_max, float), float(x_bound), X, U, np.zeros((n_steps, 0)), compiled=compiled))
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


def theorem_conditions(dyn, p, X: np.ndarray, cfg: Any, name: str, key: str) -> dict[str, Any]:
    """The conditions of Theorems 1 and 2, paper 5 ((32)-(35), (53)-(54)) for the critic row ``name`` with the
    settings ``cfg.<key>``, the input gain range ``[g_min, g_max]`` taken along the states ``X`` (its observer:
    ``cfg.observer_as_printed`` for an ``*_as_printed`` row, else ``cfg.observer``)."""
    from nanoctl.control.gain_check import check_theorem1, check_theorem2, input_gain_range

    s = getattr(cfg, key)
    gmin, gmax = input_gain_range(dyn, p, X, dt=cfg.dt, substeps=cfg.substeps, mapping=s.mapping, lam=s.lam)
    common = dict(alpha_a=s.alpha_a, alpha_c=s.alpha_c, gamma=s.gamma, l1=s.l1, n_a=s.n_a, n_c=s.n_c,
                  g_min=gmin, g_max=gmax)
    o = cfg.observer_as_printed if name.endswith("as_printed") else cfg.observer
    return {"applies": True, "g_min": gmin, "g_max": gmax, "theorem1": check_theorem1(where=name, **common),
            "theorem2": check_theorem2(alpha_o=o.alpha_o, n_o=o.n_o, where=name.replace("state", "output"),
                                       **common)}


def summarize_costs(values: list[float]) -> dict[str, Any]:
    """Mean, worst (max), std over finite values and the count of non-finite ones."""
    v = np.asarray(values, float)
    f = v[np.isfinite(v)]
    return {"mean": float(f.mean()) if f.size else None, "worst": float(f.max()) if f.size else None,
            "std": float(f.std()) if f.size else None, "n_finite": int(f.size), "n_diverged": int(v.size - f.size)}
