"""PD control of the pushing stage on the filtered tracking error, Eq. (5.1) and (5.6), paper 3 (Figs. 6-7).

One job: the baseline the NN force controller is compared with. With the
filtered tracking error (5.1)

    e = s - s_d,   r = e' + Lambda e,

and ``g(s) = Omega Q^-1 s' + s_d'' - Lambda e'`` (5.5), the control is (5.6)
with the contact dynamics left out, i.e. only the stage's own spring term of
``f(s)`` is known:

    tau = s + Omega^-2 g(s) - K_v r + K_f zeta_e,     zeta_e = zeta_z - zeta_d.

``-K_v r = -K_v e' - K_v Lambda e`` is the PD part; the force loop ``K_f zeta_e``
is the same as the NN controller's.

Symbols: ``s, s'`` stage position [m] and velocity [m/s]; ``s_d`` reference [m];
``Lambda`` (3,) [1/s]; ``K_v`` (3,) [s]; ``K_f`` (3,) [-]; ``Omega``, ``Q`` stage
resonances [rad/s] and amplification [-]; ``zeta_z`` measured deflection [m].

Notes
-----
Deviation: the paper does not define its "traditional PD controller". Taken
as (5.13) with the NN removed (``f_hat = 0``) it has a steady error of the
whole ``f(s) ~ s`` (micrometres) for any sensible gain, so we give it the
known linear part of ``f(s)``, the stage spring ``s`` of (4.7) (the same model
knowledge, ``Omega`` and ``Q``, that (5.6) assumes). What it lacks is exactly
the unknown contact part that the NN learns.

Deviation: gains. Paper 3 gives none; ``Lambda = 100 1/s`` is paper 4's
(Table 1, same stage); ``K_v`` places the pole of the ``r`` loop,
``Omega^2 K_v``, one decade above ``Lambda`` (``K_v,i = 10 Lambda_i / w_i^2``);
``K_f = (0, 0, 1)`` acts on z only (the deflection is a z measurement, Eq. (4.5)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError, InputError

__all__ = ["StageGains", "check_stage_gains", "PushingPDConfig", "PushingPDState", "init", "step", "split_measurement", "filtered_error_k", "pd_control_k",
           "gains_from_bandwidth"]


def gains_from_bandwidth(omega: tuple[float, float, float], lam: tuple[float, float, float],
                         ratio: float) -> tuple[float, float, float]:
    """``K_v,i = ratio Lambda_i / w_i^2`` [s]: the ``r`` loop pole ``w_i^2 K_v,i`` at ``ratio`` times ``Lambda_i``."""
    if not ratio > 0:
        raise ConfigError(f"gains_from_bandwidth: `ratio` must be > 0, got {ratio}.")
    return tuple(float(ratio * l / (w * w)) for w, l in zip(omega, lam))  # type: ignore[return-value]


@dataclass(frozen=True, slots=True, kw_only=True)
class StageGains:
    """Sample time and filtered-error gains shared by the stage controllers of paper 3 (PD, NN force)."""

    dt: float = 1e-5  # [s], sample time: T of Sec. VI, paper 4 (the discretized "traditional" controller)
    omega: tuple[float, float, float] = (1570.0, 1570.0, 117.6)  # [rad/s], Table 1, paper 4
    quality: tuple[float, float, float] = (20.0, 20.0, 20.0)  # [-], Table 1, paper 4
    lam: tuple[float, float, float] = (100.0, 100.0, 100.0)  # [1/s], Lambda: Table 1, paper 4
    k_v_explicit: tuple[float, float, float] | None = None  # [s], K_v given directly (overrides kv_ratio)
    kv_ratio: float = 10.0  # [-], r-loop pole / Lambda (our choice: one decade)
    k_f: tuple[float, float, float] = (0.0, 0.0, 1.0)  # [-], force-loop gain K_f (our choice)

    @property
    def k_v(self) -> tuple[float, float, float]:
        """``K_v`` [s] from :func:`gains_from_bandwidth` (``K_v,i = kv_ratio Lambda_i / w_i^2``)."""
        if self.k_v_explicit is not None:
            return tuple(float(v) for v in self.k_v_explicit)  # type: ignore[return-value]
        return gains_from_bandwidth(self.omega, self.lam, self.kv_ratio)


def check_stage_gains(cfg: StageGains, extra_positive: tuple[str, ...] = ()) -> None:
    """Validate the :class:`StageGains` fields of ``cfg`` (and the 3-vectors ``extra_positive``)."""
    who = type(cfg).__name__
    if not (np.isfinite(cfg.dt) and cfg.dt > 0):
        raise ConfigError(f"{who}: `dt` must be > 0 s, got {cfg.dt}.")
    for name in ("omega", "quality", "lam", *extra_positive):
        v = getattr(cfg, name)
        if len(v) != 3 or not all(np.isfinite(a) and a > 0 for a in v):
            raise ConfigError(f"{who}: `{name}` needs 3 entries > 0, got {v}.")
    if len(cfg.k_f) != 3:
        raise ConfigError(f"{who}: `k_f` needs 3 entries, got {cfg.k_f}.")
    gains_from_bandwidth(cfg.omega, cfg.lam, cfg.kv_ratio)
    if cfg.k_v_explicit is not None and (len(cfg.k_v_explicit) != 3 or not all(
            np.isfinite(v) and v > 0 for v in cfg.k_v_explicit)):
        raise ConfigError(f"{who}: `k_v_explicit` needs 3 entries > 0 s, got {cfg.k_v_explicit}.")


@dataclass(frozen=True, slots=True, kw_only=True)
class PushingPDConfig(StageGains):
    """Gains and model of the PD pushing controller (see the module Deviations)."""

    zeta_d: float = 12.77e-9  # [m], desired deflection, Sec. VII, paper 3

    def __post_init__(self) -> None:
        check_stage_gains(self)

    def arrays(self) -> tuple[NDArray[np.float64], ...]:
        """``(omega, Q, Lambda, K_v, K_f)`` as float arrays for the kernels."""
        return (np.array(self.omega, float), np.array(self.quality, float), np.array(self.lam, float),
                np.array(self.k_v, float), np.array(self.k_f, float))


@dataclass(frozen=True, slots=True, kw_only=True)
class PushingPDState:
    """The PD controller has no memory; the state records the last filtered error (diagnostic)."""

    r: NDArray[np.float64]


@kernel
def filtered_error_k(s, s_dot, s_d, sd_dot, sd_ddot, omega, Q, lam):
    """``(e, r, g)``: ``r = e' + Lambda e`` (5.1) and ``g = Omega Q^-1 s' + s_d'' - Lambda e'`` (5.5), paper 3."""
    e = s - s_d
    ed = s_dot - sd_dot
    r = ed + lam * e  # Eq. (5.1), paper 3
    g = (omega / Q) * s_dot + sd_ddot - lam * ed  # Eq. (5.5), paper 3
    return e, r, g


@kernel
def pd_control_k(s, s_dot, s_d, sd_dot, sd_ddot, zeta, zeta_d, omega, Q, lam, kv, kf):
    """``tau = s + Omega^-2 g - K_v r + K_f zeta_e`` (Eq. (5.6) without the contact model); returns ``(tau, r)``."""
    e, r, g = filtered_error_k(s, s_dot, s_d, sd_dot, sd_ddot, omega, Q, lam)
    zeta_e = zeta - zeta_d  # Sec. V, paper 3: deflection error
    # Deviation: the 'traditional PD' is (5.6) with only the stage spring s of f(s) known (module Notes)
    tau = s + g / (omega * omega) - kv * r + kf * zeta_e  # Eq. (5.6), paper 3
    return tau, r


def init(config: PushingPDConfig, rng: np.random.Generator) -> PushingPDState:
    """Initial state (``rng`` unused: the PD controller has no random part)."""
    return PushingPDState(r=np.zeros(3))


def split_measurement(who: str, y, r) -> tuple[NDArray[np.float64], ...]:
    """``(s, s', zeta_z, s_d, s_d', s_d'')`` of a pushing controller's measurement ``y`` (7,) and reference ``r`` (9,).

    ``y = [x_s, y_s, z_s, x_s', y_s', z_s', zeta_z]`` [m, m/s, m], ``r = [s_d, s_d', s_d'']`` [m, m/s, m/s^2]
    (the layout of :func:`step` here and of :func:`nanoctl.control.nn_force.step`); ``who`` names the caller in
    the :class:`~nanoctl.errors.InputError` raised for other shapes.
    """
    y = np.asarray(y, float)
    ref = np.asarray(r, float)
    if y.shape != (7,) or ref.shape != (9,):
        raise InputError(f"{who}: y must have shape (7,), r shape (9,); got {y.shape}, {ref.shape}.")
    return y[:3].copy(), y[3:6].copy(), float(y[6]), ref[:3].copy(), ref[3:6].copy(), ref[6:9].copy()


def step(config: PushingPDConfig, state: PushingPDState, y: NDArray[np.float64],
         r: NDArray[np.float64]) -> tuple[PushingPDState, NDArray[np.float64], dict[str, NDArray[np.float64]]]:
    """One control sample of the PD (5.6) without the contact model.

    ``y`` (7,) and ``r`` (9,) are the measurement and reference of :func:`split_measurement`. Returns the new
    state, the input ``tau`` (3,) [m] and the signals ``{"r": filtered error (3,)}``.
    """
    s, s_dot, zeta, s_d, sd_dot, sd_ddot = split_measurement("pushing_pd.step", y, r)
    om, q, lam, kv, kf = config.arrays()
    tau, rr = pd_control_k(s, s_dot, s_d, sd_dot, sd_ddot, zeta, config.zeta_d, om, q, lam, kv, kf)
    return PushingPDState(r=rr), tau, {"r": rr}
