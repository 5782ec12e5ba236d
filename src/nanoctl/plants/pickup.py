"""The pick-up plant of paper 1: a probe lowered onto a micro-sphere resting on a substrate.

Dynamics (4.1)-(4.3) with the constraints (4.4)-(4.5), the filtered tracking
error quantities (5.5)-(5.14), and the events a user cares about (contact,
capture, loss of the sphere, damaging contact force).

Symbols (paper 1)
-----------------
``Y_p`` probe height above the substrate [m]; ``D_1`` ball-substrate gap [m];
``D_2`` probe-ball gap [m]; ``D_0`` atomic contact distance, 0.4 nm; ``R_b``
ball radius; ``m_p``, ``m_b`` probe and ball masses; ``theta`` probe
inclination; ``F_ext`` applied force [N]; ``v = F_ext / m_p`` the control
[m/s^2], Eq. (5.13); ``e = D_2 - D_0`` (5.5); ``r = e_dot + Lambda e`` (5.8).

State ``x = [Y_p, Y_p_dot, D_1, D_1_dot]`` [m, m/s, m, m/s]. Input ``u =
[F_ext, w_p, w_b]`` [N]: the applied force and the "model uncertainties and
environmental noise" added to (4.1) and (4.2) (Sec. VI, paper 1), which are
drawn outside (STYLE.md Sec. 2) and enter here as inputs.

Notes
-----
The paper states no contact law; (4.4) only says ``D_1 >= 0`` once the ball
touches the substrate at ``D_1 = D_0``. Two are implemented (``contact``):

- ``"penalty"`` (default): a linear spring-damper acts when a gap is below
  ``D_0``; ``N = max(0, k (D_0 - D) - c D_dot)``. ``k = 2e5 N/m`` (our choice): the
  order of the Hertz stiffness of a 50 um silica sphere at sub-nm indentation,
  and stiff enough that the ball at rest (load ~4.7e-5 N, mostly capillary)
  sinks 0.23 nm < D_0, so (4.4) ``D_1 >= 0`` holds; ``c`` gives the damping
  ratio ``contact_damping_ratio`` (1, our choice).
- ``"hard"``: rigid, perfectly inelastic contact. After each integration
  sub-step a gap below ``D_0`` is projected back to ``D_0`` and the closing
  velocity removed with momentum conserved (the ball-on-substrate stack stops).

Deviation: adhesion forces are evaluated at ``max(D, D_0)``: (3.1) diverges
as ``D -> 0`` and the paper takes ``D_0`` as the closest approach.

Deviation: the electrostatic force (3.4) is printed without a distance; it
acts here at every gap, on both interfaces (it cancels on the ball when both
interfaces are walls), as printed.

The detachment condition (4.5) ``F_ext > 2 pi R_b W`` is evaluated by
:func:`detachment_force` (``W = 2 gamma`` for a water bridge, contact angle 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.numerics.integrators import rk4_zoh_of
from nanoctl.numerics.small import vec4
from nanoctl.physics.adhesion import (
    AdhesionEnvironment,
    capillary_sphere_plane_k,
    electrostatic_sphere_k,
    roughness_factor_k,
    van_der_waals_sphere_plane_k,
)
from nanoctl.plants.base import Plant

__all__ = [
    "PickupParams", "PickupPlant", "dynamics", "forces", "gap", "gap_rate", "step_plant", "integrate",
    "unknown_function", "detachment_force", "detect_events", "Events", "STATE_NAMES", "STATE_UNITS",
    "P_INDEX", "PickupKernelParams", "make_pickup", "run_events",
]

STATE_NAMES = ("Y_p", "Y_p_dot", "D_1", "D_1_dot")
STATE_UNITS = ("m", "m/s", "m", "m/s")



class PickupKernelParams(NamedTuple):
    """The parameters the kernels read by name (:meth:`PickupParams.as_array`); SI units."""

    m_p: float  # probe mass [kg]
    m_b: float  # ball mass [kg]
    R_b: float  # ball radius [m]
    g: float  # gravity [m/s^2]
    theta: float  # probe inclination [rad]
    D0: float  # contact distance [m]
    A_bp: float  # Hamaker constant ball-probe [J]
    A_bs: float  # Hamaker constant ball-substrate [J]
    roughness: float  # roughness of Eq. (3.2), paper 1 [m]
    gamma: float  # surface tension of water [N/m]
    film: float  # water film thickness [m]
    meniscus: float  # meniscus radius [m]
    F_elec_bp: float  # electrostatic force, Eq. (3.4), paper 1, ball-probe [N]
    F_elec_bs: float  # the same, ball-substrate [N]
    hard: float  # 1.0: hard contact, 0.0: penalty
    k_contact: float  # penalty stiffness [N/m]
    c_bs: float  # penalty damping ball-substrate [N s/m]
    c_bp: float  # penalty damping ball-probe [N s/m]


# Layout of the parameters as a vector (``np.asarray(params.as_array())``), kept for readers of old files.
P_INDEX = {name: i for i, name in enumerate(PickupKernelParams._fields)}


@dataclass(frozen=True, slots=True, kw_only=True)
class PickupParams:
    """Physical parameters of the pick-up (Sec. VI, paper 1, unless stated)."""

    m_p: float = 1.0e-5  # [kg], Sec. VI, paper 1
    m_b: float = 1.0e-7  # [kg], Sec. VI, paper 1
    R_b: float = 50e-6  # [m], Sec. VI, paper 1
    g: float = 9.81  # [m/s^2]
    theta: float = 0.0  # [rad], Sec. VI, paper 1 (theta = 0)
    D0: float = 0.4e-9  # [m], Eq. (4.4), paper 1
    initial_gap: float = 100e-6  # [m], probe parked 100 um above the sphere, Sec. VI, paper 1
    env: AdhesionEnvironment = field(default_factory=AdhesionEnvironment)
    contact: str = "penalty"  # "penalty" or "hard"; the paper gives none (module Notes)
    contact_stiffness: float = 2e5  # [N/m], our choice (module Notes)
    contact_damping_ratio: float = 1.0  # [-], our choice (module Notes)

    def __post_init__(self) -> None:
        for name in ("m_p", "m_b", "R_b", "D0", "initial_gap", "contact_stiffness"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"PickupParams: `{name}` must be finite and > 0, got {v}.")
        if not (self.g >= 0 and np.isfinite(self.g)):
            raise ConfigError(f"PickupParams: `g` must be >= 0 m/s^2, got {self.g}.")
        if not abs(self.theta) < np.pi / 2:
            raise ConfigError(f"PickupParams: `theta` must be in (-pi/2, pi/2) rad, got {self.theta}.")
        if self.contact not in ("penalty", "hard"):
            raise ConfigError(f"PickupParams: `contact` must be 'penalty' or 'hard', got {self.contact!r}.")
        if not self.contact_damping_ratio >= 0:
            raise ConfigError(f"PickupParams: `contact_damping_ratio` must be >= 0, got {self.contact_damping_ratio}.")
        if self.initial_gap <= self.D0:
            raise ConfigError(f"PickupParams: `initial_gap` must exceed D0 = {self.D0} m, got {self.initial_gap}.")

    def as_array(self) -> PickupKernelParams:
        """The parameters ``p`` of the kernels, read by name (``p.D0``); ``np.asarray(p)`` is the vector."""
        env = self.env
        d_ball = 2.0 * self.R_b
        # Eq. (3.4), paper 1: both interfaces are walls for the ball, so d = d_ball (d2 = inf).
        f_el = electrostatic_sphere_k(d_ball, env.field, env.relative_permittivity)
        m_red = self.m_p * self.m_b / (self.m_p + self.m_b)
        k = self.contact_stiffness
        zeta = self.contact_damping_ratio
        return PickupKernelParams(
            float(self.m_p), float(self.m_b), float(self.R_b), float(self.g), float(self.theta), float(self.D0),
            float(env.hamaker_bp), float(env.hamaker_bs), float(env.roughness), float(env.surface_tension),
            float(env.film_thickness), float(env.meniscus), float(f_el), float(f_el),
            1.0 if self.contact == "hard" else 0.0, float(k),
            float(2.0 * zeta * np.sqrt(k * self.m_b)), float(2.0 * zeta * np.sqrt(k * m_red)))

    def initial_state(self) -> NDArray[np.float64]:
        """Ball resting at ``D_1 = D_0``, probe at rest ``initial_gap`` above it (Sec. VI, paper 1)."""
        c = np.cos(self.theta)
        D1 = self.D0
        Yp = D1 + self.R_b + (self.R_b + self.initial_gap) * c  # Eq. (4.3), paper 1
        return np.array([Yp, 0.0, D1, 0.0])


@kernel
def gap(x, p):
    """Probe-ball gap ``D_2`` from Eq. (4.3), paper 1: ``Y_p = D_1 + R_b + (R_b + D_2) cos theta``."""
    return (x[0] - x[2] - p.R_b) / np.cos(p.theta) - p.R_b


@kernel
def gap_rate(x, p):
    """``D_2_dot = (Y_p_dot - D_1_dot) / cos theta``; Eq. (5.2), paper 1 (theta = 0)."""
    return (x[1] - x[3]) / np.cos(p.theta)


@kernel
def _adhesion(D, A, p):
    Dc = max(D, p.D0)  # Deviation: evaluated at max(D, D0) (module Notes)
    f = roughness_factor_k(Dc, p.roughness) * van_der_waals_sphere_plane_k(A, p.R_b, Dc)  # Eqs. (3.1)-(3.2), paper 1
    f += capillary_sphere_plane_k(p.gamma, p.R_b, D, p.film, p.meniscus)  # Eq. (3.3), paper 1
    return f


@kernel
def forces(x, p):
    """Interaction forces ``[F_bp, F_bs, N_bp, N_bs]`` [N] at state ``x``.

    ``F_bp``, ``F_bs``: total adhesion (3.1)-(3.4) at the ball-probe and
    ball-substrate interfaces (attractive, >= 0); ``N_bp``, ``N_bs``: the
    penalty contact reactions (repulsive, >= 0; zero for hard contact).
    """
    D1 = x[2]
    D2 = gap(x, p)
    D2d = gap_rate(x, p)
    F_bp = _adhesion(D2, p.A_bp, p) + p.F_elec_bp  # + F_bp^elec, Eq. (3.4), paper 1
    F_bs = _adhesion(D1, p.A_bs, p) + p.F_elec_bs  # + F_bs^elec
    N_bp = 0.0
    N_bs = 0.0
    if p.hard == 0.0:
        if D2 < p.D0:
            N_bp = max(0.0, p.k_contact * (p.D0 - D2) - p.c_bp * D2d)
        if D1 < p.D0:
            N_bs = max(0.0, p.k_contact * (p.D0 - D1) - p.c_bs * x[3])
    return vec4(F_bp, F_bs, N_bp, N_bs)


@kernel
def dynamics(t, x, u, p):
    """``dx/dt`` of the pick-up, Eqs. (4.1)-(4.3), paper 1.

    Notes
    -----
    m_p Y_p'' = F_ext sin(pi/2 - theta) - F_bp cos theta - m_p g + w_p    (4.1)
    m_b D_1'' = F_bp cos theta - F_bs - m_b g + w_b                       (4.2)
    with ``F_bp = F_bp^VdW + F_bp^cap + F_bp^elec`` (likewise ``F_bs``) and the
    contact reactions ``N`` added against the adhesion (module Notes).
    """
    f = forces(x, p)
    c = np.cos(p.theta)
    F_bp_net = f[0] - f[2]
    dx = np.empty(4)
    dx[0] = x[1]
    dx[1] = (u[0] * np.sin(0.5 * np.pi - p.theta) - F_bp_net * c - p.m_p * p.g + u[1]) / p.m_p  # Eq. (4.1), paper 1
    dx[2] = x[3]
    dx[3] = (F_bp_net * c - f[1] + f[3] - p.m_b * p.g + u[2]) / p.m_b  # Eq. (4.2), paper 1
    return dx


_rk4 = rk4_zoh_of(dynamics)  # RK4 of (4.1)-(4.3) under zero-order hold


@kernel
def _project_hard(x, p):
    """Rigid inelastic contact: project gaps below D0 back, remove closing velocity (momentum kept).

    Returns the new state and the impulses ``[J_bp, J_bs]`` [N s] the contacts applied to the ball.
    """
    y = x.copy()
    D0 = p.D0
    c = np.cos(p.theta)
    J_bp = 0.0
    J_bs = 0.0
    if y[2] < D0:  # Eq. (4.4), paper 1: substrate reaction at D1 = D0
        y[2] = D0
        if y[3] < 0.0:
            J_bs = -p.m_b * y[3]
            y[3] = 0.0
    D2 = (y[0] - y[2] - p.R_b) / c - p.R_b
    if D2 < D0:
        y[0] = y[2] + p.R_b + (p.R_b + D0) * c
        if y[1] - y[3] < 0.0:
            vc = (p.m_p * y[1] + p.m_b * y[3]) / (p.m_p + p.m_b)
            if y[2] <= D0 and vc < 0.0:
                J_bs += -(p.m_p + p.m_b) * vc
                vc = 0.0
            J_bp = p.m_p * (vc - y[1])  # what the probe loses goes through the ball
            y[1] = vc
            y[3] = vc
    out = np.empty(2)
    out[0] = J_bp
    out[1] = J_bs
    return y, out


@kernel
def step_plant(x, u, p, dt, substeps):
    """Advance one sample period ``dt`` (input held) with ``substeps`` RK4 steps.

    Returns the new state and the mean contact forces ``[N_bp, N_bs]`` [N] over the period
    (penalty: from the state at the end of the period; hard: impulses / dt).
    """
    h = dt / substeps
    y = x.copy()
    N = np.zeros(2)
    for i in range(substeps):
        y = _rk4(0.0, y, u, p, h, 1)  # classical RK4 of (4.1)-(4.3), input held (nanoctl.numerics)
        if p.hard != 0.0:
            y, J = _project_hard(y, p)
            N[0] += J[0] / dt
            N[1] += J[1] / dt
    if p.hard == 0.0:
        f = forces(y, p)
        N[0] = f[2]
        N[1] = f[3]
    return y, N


@kernel
def integrate(x0, U, p, dt, substeps):
    """Open-loop run: ``U`` (n, 3) held inputs per period; returns states (n + 1, 4)."""
    n = U.shape[0]
    X = np.empty((n + 1, 4))
    X[0] = x0
    x = x0.copy()
    for k in range(n):
        x, _ = step_plant(x, U[k], p, dt, substeps)
        X[k + 1] = x
    return X


@kernel
def unknown_function(x, p):
    """The unknown ``F(X)`` of (5.14) as the plant realises it (noise-free), [m/s^2].

    ``F = r_dot - Lambda D_2_dot - v = Y_p'' - D_1'' - v``, i.e. (5.11)-(5.12)
    ``F1 - F2`` with the contact reactions included (they are what keeps a ball
    at rest on the substrate, where (5.12) alone would give -F_bs / m_b).
    Penalty contact only (for hard contact it is undefined while constrained).
    """
    u = np.zeros(3)
    dx = dynamics(0.0, x, u, p)
    return (dx[1] - dx[3]) / np.cos(p.theta)


def detachment_force(params: PickupParams) -> float:
    """The force of the detachment constraint (4.5), paper 1: ``2 pi R_b W`` with ``W = 2 gamma`` [N]."""
    return 2.0 * np.pi * params.R_b * 2.0 * params.env.surface_tension


@dataclass(frozen=True, slots=True, kw_only=True)
class Events:
    """Times [s] of the events of one run (None when they did not happen)."""

    contact_time: float | None
    capture_time: float | None
    captured: bool
    loss_time: float | None
    damage_time: float | None
    peak_contact_force: float  # [N]


def detect_events(t: NDArray[np.float64], D1: NDArray[np.float64], D2: NDArray[np.float64],
                  contact_force: NDArray[np.float64], *, D0: float, contact_tolerance: float = 1e-9,
                  lift_threshold: float = 10e-9, damage_force: float = 1e-3) -> Events:
    """Find contact, capture, loss and damage in a recorded run.

    Parameters
    ----------
    t, D1, D2, contact_force : ndarray, shape (n,)
        Time [s], gaps [m] and probe-ball contact force [N].
    D0 : float
        Contact distance [m].
    contact_tolerance : float
        Probe and ball are in contact while ``D_2 <= D_0 + contact_tolerance`` [m].
    lift_threshold : float
        The ball is lifted while ``D_1 >= D_0 + lift_threshold`` [m].
    damage_force : float
        A probe-ball contact force above this may damage the sample [N].

    Returns
    -------
    Events
        Contact: first ``D_2 <= D_0 + tol``. Capture (Sec. V.A, paper 1: ``D_2 = D_0`` while
        ``D_1`` grows): first time in contact with the ball lifted, from which contact holds
        to the end. Loss: the ball in contact and lifted, then released (gap opens beyond tol).
    """
    t = np.asarray(t)
    touching = D2 <= D0 + contact_tolerance
    lifted = D1 >= D0 + lift_threshold
    held = touching & lifted
    contact_time = float(t[np.argmax(touching)]) if touching.any() else None
    capture_time = None
    captured = False
    loss_time = None
    if held.any():
        first_held = int(np.argmax(held))
        # release after having held the ball
        released = np.flatnonzero(~touching[first_held:])
        if released.size:
            loss_time = float(t[first_held + released[0]])
        # capture: the last stretch of uninterrupted contact reaching the end, with the ball lifted
        if touching[-1] and lifted[-1]:
            not_touch = np.flatnonzero(~touching)
            start = int(not_touch[-1]) + 1 if not_touch.size else 0
            k = start + int(np.argmax(held[start:]))
            capture_time = float(t[k])
            captured = True
    over = np.flatnonzero(np.asarray(contact_force) > damage_force)
    damage_time = float(t[over[0]]) if over.size else None
    peak = float(np.max(contact_force)) if len(contact_force) else 0.0
    return Events(contact_time=contact_time, capture_time=capture_time, captured=captured, loss_time=loss_time,
                  damage_time=damage_time, peak_contact_force=peak)


@dataclass(frozen=True, slots=True, kw_only=True)
class PickupPlant:
    """The pick-up plant record: parameters, dynamics, names and units."""

    params: PickupParams = field(default_factory=PickupParams)
    state_names: tuple[str, ...] = STATE_NAMES
    state_units: tuple[str, ...] = STATE_UNITS
    input_names: tuple[str, ...] = ("F_ext", "w_p", "w_b")
    input_units: tuple[str, ...] = ("N", "N", "N")

    @property
    def dynamics(self):
        """The kernel ``dynamics(t, x, u, p)``."""
        return dynamics


def make_pickup(params: PickupParams | None = None) -> Plant:
    """The pick-up plant as a :class:`~nanoctl.plants.base.Plant` (dynamics (4.1)-(4.3), paper 1).

    Inputs ``[F_ext, w_p, w_b]`` [N]; penalty contact is part of :func:`dynamics`, the hard contact
    projection and the event detection are in :func:`step_plant` and :func:`detect_events`.
    """
    return Plant(name="pickup", params=params or PickupParams(), dynamics=dynamics, state_names=STATE_NAMES,
                 state_units=STATE_UNITS, input_names=("F_ext", "w_p", "w_b"), input_units=("N", "N", "N"),
                 state_scale=(1e-6, 1e-6, 1e-9, 1e-6), input_scale=(1e-6, 1e-6, 1e-6), events=run_events)


def run_events(t: NDArray[np.float64], X: NDArray[np.float64], U: NDArray[np.float64],
               params: PickupParams) -> dict[str, float | bool | None]:
    """The events of a recorded run (:func:`detect_events` with its default thresholds), by name.

    ``X`` (n, 4) states at the times ``t``; the probe-ball contact force is the penalty reaction ``N_bp`` of
    :func:`forces` at each state (zero for hard contact, whose impulses only :func:`step_plant` sees).
    """
    p = params.as_array()
    D2 = np.array([gap(x, p) for x in X])
    N_bp = np.array([forces(x, p)[2] for x in X])
    ev = detect_events(t, X[:, 2], D2, N_bp, D0=params.D0)
    return {"contact_time_s": ev.contact_time, "capture_time_s": ev.capture_time, "captured": ev.captured,
            "loss_time_s": ev.loss_time, "damage_time_s": ev.damage_time, "peak_contact_force_N": ev.peak_contact_force}
