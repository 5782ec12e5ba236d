"""The AFM nanoparticle-pushing plant: piezo stage, tip-particle contact, particle on a rough drifting substrate.

One job: advance the pushing system by one sample, Sec. IV and VI, paper 3:

- the stage, Eq. (4.9) / (5.2): ``Omega^-2 s'' + Omega^-1 Q^-1 s' + s + L(s) + d = tau`` with the contact
  loads ``L = [cos(gamma) f_ps, sin(gamma) f_ps, F_ps - A_ps] / k_stage`` while the tip touches the particle
  (:func:`pushing_dynamics`);
- the sliding contact: pushing angle (4.8), forces (4.4), cantilever deflection (4.5)-(4.6), indentation (4.1)
  (:func:`nanoctl.physics.contact.contact_forces_k`);
- the particle on the substrate, moved quasi-statically by the tip (below);
- drift: the particle's real position in stage coordinates is ``s_r = s_p + s_c`` (Eq. (6.1), paper 3) with
  ``s_c(t)`` given per sample by the caller (any drift model or time series).

:func:`pushing_step_k` is the compiled one-sample update a closed loop calls;
:func:`make_pushing_params` builds the parameters and :func:`detect_events`
reads the events from a run (contact lost, particle at B, force above the
damage threshold).

Symbols: ``s = [x_s, y_s, z_s]`` stage [m]; ``T = (x_s, y_s)`` tip position over the sample frame [m];
``P`` particle centre (sample frame) [m]; ``s_c`` drift [m]; ``c = R_p cos(beta)`` horizontal tip-centre
distance at contact [m]; ``gap = |P + s_c - T| - c`` [m]; ``gamma`` pushing direction [rad].

Notes
-----
Convention: as in the paper ("change the horizontal position (x_s, y_s) of the stage from A to B"),
the stage position is identified with the tip's position over the sample; the sign of the
stage-to-sample map is absorbed.

Our model (the paper gives none): the particle moves only when pushed. Each sample, if the tip,
moved from ``T`` to ``T'``, penetrates the contact circle of radius ``c`` around the particle, the
particle is put back on that circle: along the old contact normal when the tip motion lies inside
the tip-particle friction cone (``|sin| <= mu_tp |cos|``: the particle sticks to the tip), along the
new line of centres otherwise (it slides off sideways). The tip-particle adhesion (water neck, vdW)
keeps the contact loads on for gaps up to ``gap_tolerance`` (sub-nm separations from the changing
contact geometry over a rough surface do not switch the loads off); beyond that the contact is lost
and the loads vanish. The particle itself moves only when pushed. This quasi-static rule gives the "particle moving away" of
Fig. 9, paper 3 when the tip meets the particle off-centre.

Deviation (Eq. (4.7)/(4.9), paper 3): forces are divided by ``k_stage`` (see
:mod:`nanoctl.plants.piezo_stage`). Jammed contacts (Eq. (4.4) singular) cap the forces at
``force_cap`` so that runs stay finite; the damage event reports them.

Deviation (Eq. (4.8), paper 3): the parking height ``h_set`` is not given; :func:`make_pushing_params`
chooses it so that the nominal deflection (12.77 nm, Sec. VII) is obtained on the mean surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.errors import ConfigError
from nanoctl.numerics.integrators import rk4_zoh_of
from nanoctl.physics.contact import (
    ContactParams,
    contact_forces_k,
    jamming_angle,
    jkr_contact_k,
    particle_substrate_adhesion,
)
from nanoctl.plants.base import Plant
from nanoctl.plants.piezo_stage import PiezoStageParams
from nanoctl.plants.substrate import surface_height_k

__all__ = [
    "PushingParams", "PushingKernelParams", "PushingLoad", "make_pushing_params", "pushing_dynamics",
    "pushing_step_k", "push_particle_k", "detect_events", "OUT_NAMES", "STATE_NAMES", "STATE_UNITS",
    "make_pushing",
]


class PushingKernelParams(NamedTuple):
    """The fixed parameters of the pushing plant as its compiled kernels read them (by name)."""

    omega: NDArray[np.float64]  # (3,) [rad/s] stage natural frequencies, Eq. (4.9), paper 3
    quality: NDArray[np.float64]  # (3,) [-] stage quality factors
    k_stage: float  # [N/m] force-to-displacement of the loads (Deviation: see the module Notes)
    cos_gamma: float  # [-] pushing direction, Eq. (4.9), paper 3
    sin_gamma: float
    h_set: float  # [m] tip parking height, Eq. (4.8), paper 3
    R_p: float  # [m] particle radius
    A_ps: float  # [N] particle-substrate adhesion
    mu_ps: float  # [-] particle-substrate friction
    alpha: float  # [rad] cantilever angle
    k_z: float  # [N/m] cantilever normal stiffness
    force_cap: float  # [N] cap on jammed forces
    work_of_adhesion: float  # [J/m^2], JKR (4.1), paper 3
    modulus: float  # [Pa] reduced modulus, JKR (4.1)
    jkr_printed: bool  # (4.1) as printed (True) or the JKR law (False)
    mu_tp: float  # [-] tip-particle friction (the push rule)
    gap_tolerance: float  # [m] gap above which contact counts as lost


class PushingLoad(NamedTuple):
    """What :func:`pushing_dynamics` reads: the fixed parameters and the contact held over one sample."""

    k: PushingKernelParams
    contact: float  # 1 while the tip touches the particle (the loads act), else 0
    z_sub: float  # [m] substrate height under the particle
    d: float  # [m] JKR indentation (4.1), paper 3: the plant's state from sample to sample

STATE_NAMES = ("x_s", "y_s", "z_s", "vx_s", "vy_s", "vz_s")
STATE_UNITS = ("m", "m", "m", "m/s", "m/s", "m/s")
# outputs of pushing_step_k, in order
OUT_NAMES = ("zeta_z", "F_tp", "beta", "gap", "contact", "z_sub", "d", "F_ps")


@dataclass(frozen=True, slots=True, kw_only=True)
class PushingParams:
    """Parameters of the pushing plant (build with :func:`make_pushing_params`)."""

    stage: PiezoStageParams = field(default_factory=PiezoStageParams)
    contact: ContactParams = field(default_factory=ContactParams)
    gamma: float = math.radians(30.0)  # [rad], pushing direction from the x axis, Sec. VII, paper 3 (Deviation)
    h_set: float = 5.0e-9  # [m], tip parking height (Eq. (4.8)); see make_pushing_params
    adhesion: float = 2.8e-8  # [N], A_ps; see make_pushing_params
    indentation0: float = 0.3e-9  # [m], d at the nominal load
    force_cap: float = 1e-6  # [N], cap on jammed forces (model limit)
    damage_force: float = 1e-7  # [N], tip-particle force above which the sample may be damaged: our choice
    gap_tolerance: float = 1e-9  # [m], tip-particle gap above which contact counts as lost: our choice

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gamma)):
            raise ConfigError(f"PushingParams: `gamma` must be finite, got {self.gamma}.")
        for name in ("adhesion", "force_cap", "damage_force", "gap_tolerance"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"PushingParams: `{name}` must be > 0, got {v}.")
        if not 0 <= self.indentation0 < self.contact.radius_particle:
            raise ConfigError(f"PushingParams: `indentation0` must be in [0, R_p), got {self.indentation0}.")

    @property
    def direction(self) -> NDArray[np.float64]:
        """Unit pushing direction ``(cos(gamma), sin(gamma))``."""
        return np.array([math.cos(self.gamma), math.sin(self.gamma)])

    def contact_distance(self, beta: float) -> float:
        """Horizontal tip-to-centre distance at contact, ``R_p cos(beta)`` [m]."""
        return self.contact.radius_particle * math.cos(beta)

    def nominal_beta(self) -> float:
        """Pushing angle on the mean surface at ``z_s = 0`` [rad], Eq. (4.8), paper 3."""
        return math.asin((self.h_set + self.indentation0) / self.contact.radius_particle)

    def kernel_params(self) -> PushingKernelParams:
        """The fixed parameters as the compiled kernels read them."""
        c = self.contact
        return PushingKernelParams(
            omega=np.ascontiguousarray(self.stage.omega, dtype=float), quality=np.ascontiguousarray(
                self.stage.quality, dtype=float), k_stage=float(self.stage.k_stage), cos_gamma=math.cos(self.gamma),
            sin_gamma=math.sin(self.gamma), h_set=float(self.h_set), R_p=float(c.radius_particle),
            A_ps=float(self.adhesion), mu_ps=float(c.mu_ps), alpha=float(c.alpha), k_z=float(c.k_z),
            force_cap=float(self.force_cap), work_of_adhesion=float(c.work_of_adhesion), modulus=float(c.modulus),
            jkr_printed=bool(c.jkr_printed), mu_tp=float(c.mu_tp), gap_tolerance=float(self.gap_tolerance))

    def as_array(self) -> PushingLoad:
        """What :func:`pushing_dynamics` and :func:`pushing_step_k` read: the fixed parameters with the contact
        on at the mean surface and the nominal indentation (the plant's set-up, as ``nanoctl.simulate`` uses it).
        """
        return PushingLoad(k=self.kernel_params(), contact=1.0, z_sub=0.0, d=float(self.indentation0))


def _deflection_at(beta: float, contact: ContactParams, adhesion: float) -> tuple[float, float]:
    """``(zeta_z, d)`` at pushing angle ``beta`` with the JKR indentation solved by fixed point."""
    R = contact.radius_particle
    d = 0.0
    zeta = 0.0
    for _ in range(30):
        h = R * math.sin(beta) - d  # h_set for this beta at z_s = z_sub = 0
        out = contact_forces_k(0.0, 0.0, d, h, R, adhesion, contact.mu_ps, contact.alpha, contact.k_z)
        zeta = out[6]
        _, d_new = jkr_contact_k(out[1], R, contact.work_of_adhesion, contact.modulus, contact.jkr_printed)
        if abs(d_new - d) < 1e-15:
            d = d_new
            break
        d = d_new
    return zeta, d


def make_pushing_params(*, stage: PiezoStageParams | None = None, contact: ContactParams | None = None,
                        gamma: float = math.radians(30.0), roughness: float = 0.0,
                        nominal_deflection: float = 12.77e-9, damage_force: float = 1e-7,
                        gap_tolerance: float = 1e-9) -> PushingParams:
    """Pushing-plant parameters with ``A_ps`` from Sec. III and ``h_set`` from the nominal deflection.

    Parameters
    ----------
    stage, contact : optional
        Stage and contact parameters (defaults: :class:`PiezoStageParams`, :class:`ContactParams`).
    gamma : float  [rad]
        Pushing direction (30 deg, Sec. VII, paper 3).
    roughness : float  [m]
        Peak-to-peak roughness ``b`` of Eq. (3.2) (0 for a flat substrate).
    nominal_deflection : float  [m]
        Deflection obtained on the mean surface at ``z_s = 0`` (12.77 nm, Sec. VII, paper 3).
    damage_force, gap_tolerance : float
        Event thresholds [N], [m].

    Returns
    -------
    PushingParams

    Raises
    ------
    ValueError
        When no pushing angle below the jamming angle gives ``nominal_deflection``.
    """
    from scipy.optimize import brentq

    stage = stage or PiezoStageParams()
    contact = contact or ContactParams()
    A = particle_substrate_adhesion(contact, roughness=roughness)
    bj = jamming_angle(contact.mu_ps) - 1e-3
    lo, hi = -math.pi / 2 + 0.05, bj
    g = lambda b: _deflection_at(b, contact, A)[0] - nominal_deflection  # noqa: E731
    if not (g(lo) < 0 < g(hi)):
        raise ConfigError(f"make_pushing_params: no pushing angle in ({lo:.3f}, {hi:.3f}) rad gives a deflection "
                         f"of {nominal_deflection} m (A_ps = {A} N, k_z = {contact.k_z} N/m).")
    beta0 = brentq(g, lo, hi, xtol=1e-14)
    _, d0 = _deflection_at(beta0, contact, A)
    # Deviation: h_set is not given; chosen so that zeta_z = nominal_deflection on the mean surface
    h_set = contact.radius_particle * math.sin(beta0) - d0  # Eq. (4.8) at z_s = z_sub = 0
    return PushingParams(stage=stage, contact=contact, gamma=gamma, h_set=h_set, adhesion=A, indentation0=d0,
                         damage_force=damage_force, gap_tolerance=gap_tolerance)


@kernel
def pushing_dynamics(t, x, u, p):
    """``d/dt [s, s']`` of the loaded stage, Eq. (4.9) / (5.2), paper 3.

    ``u = tau - d`` (3,) [m]; ``p`` a :class:`PushingLoad`: the loads act while ``p.contact = 1`` at the
    surface height ``p.z_sub`` and indentation ``p.d`` held over the step.
    """
    k = p.k
    L0 = 0.0
    L2 = 0.0
    if p.contact > 0.5:
        beta, F_ps, F_tp, f_ps, f_tp, F_z, zeta = contact_forces_k(
            x[2], p.z_sub, p.d, k.h_set, k.R_p, k.A_ps, k.mu_ps, k.alpha, k.k_z)
        if not math.isnan(beta):
            cap = k.force_cap
            # Deviation: (4.9) adds forces [N] to metres; divided by k_stage (1 N/m = as printed, SI)
            L0 = min(f_ps, cap) / k.k_stage
            L2 = (min(F_ps, cap) - k.A_ps) / k.k_stage
    dx = np.empty(6)
    for i in range(3):
        w = k.omega[i]
        q = k.quality[i]
        load = L2
        if i == 0:
            load = k.cos_gamma * L0  # Eq. (4.9), paper 3: cos(gamma) f_ps
        elif i == 1:
            load = k.sin_gamma * L0  # Eq. (4.9), paper 3: sin(gamma) f_ps
        dx[i] = x[3 + i]
        dx[3 + i] = w * w * (u[i] - x[i] - load) - (w / q) * x[3 + i]  # Eq. (4.9), paper 3
    return dx


_rk4_pushing = rk4_zoh_of(pushing_dynamics)  # RK4 of (4.9) under zero-order hold


@kernel
def push_particle_k(T_old, T_new, P, c, mu_tp):
    """Quasi-static push of the particle centre ``P`` (stage frame) by a tip moving ``T_old -> T_new``.

    Returns ``(P_new (2,), gap)`` with ``gap = |P_new - T_new| - c`` (0 while pushing). The particle moves
    only when the tip penetrates the contact circle; see the module Notes for the rule.
    """
    rx = P[0] - T_new[0]
    ry = P[1] - T_new[1]
    dist = math.sqrt(rx * rx + ry * ry)
    out = P.copy()
    if dist >= c:
        return out, dist - c
    # penetration: put the particle back on the contact circle
    ox = P[0] - T_old[0]
    oy = P[1] - T_old[1]
    on = math.sqrt(ox * ox + oy * oy)
    dx = T_new[0] - T_old[0]
    dy = T_new[1] - T_old[1]
    nx, ny = rx / max(dist, 1e-300), ry / max(dist, 1e-300)
    if on > 0.0:
        ux, uy = ox / on, oy / on
        along = dx * ux + dy * uy
        across = abs(dx * uy - dy * ux)
        if along > 0.0 and across <= mu_tp * along:  # inside the friction cone: sticks to the tip
            nx, ny = ux, uy
    out[0] = T_new[0] + c * nx
    out[1] = T_new[1] + c * ny
    return out, 0.0


@kernel
def pushing_step_k(x, P, u, p, dt, substeps, modes, sc):
    """One sample of the pushing plant.

    Parameters (all arrays float64): ``x`` (6,) stage state; ``P`` (2,) particle centre in the sample
    frame [m]; ``u`` (3,) input ``tau - d`` held over the sample [m]; ``p`` a :class:`PushingLoad`
    (:meth:`PushingParams.as_array`) whose ``d`` is the indentation now (its contact and surface height are
    set here for the sample); ``dt`` [s];
    ``substeps`` RK4 steps per sample; ``modes`` substrate modes; ``sc`` (2,) drift ``s_c`` at the end
    of the sample [m] (Eq. (6.1), paper 3).

    Returns ``(x_new, P_new, out, d_new)`` with ``out`` the values named by ``OUT_NAMES`` at the new
    state (the measurement the controller sees next) and ``d_new`` the updated indentation.
    """
    k = p.k
    R = k.R_p
    z_sub = surface_height_k(modes, P[0], P[1])
    # contact now?  (tip inside or on the contact circle at the current height)
    beta0, F_ps0, F_tp0, f_ps0, f_tp0, F_z0, zeta0 = contact_forces_k(
        x[2], z_sub, p.d, k.h_set, R, k.A_ps, k.mu_ps, k.alpha, k.k_z)
    Ps = np.empty(2)
    Ps[0] = P[0] + sc[0]
    Ps[1] = P[1] + sc[1]
    touching = 0.0
    if not math.isnan(beta0):
        rx = Ps[0] - x[0]
        ry = Ps[1] - x[1]
        if math.sqrt(rx * rx + ry * ry) <= R * math.cos(beta0) + k.gap_tolerance:
            touching = 1.0
    q = PushingLoad(k, touching, z_sub, p.d)  # the contact held over this sample
    x_new = _rk4_pushing(0.0, x, u, q, dt, substeps)  # zero-order hold over the sample (nanoctl.numerics)
    # particle kinematics at the new tip position
    beta1, F_ps1, F_tp1, f_ps1, f_tp1, F_z1, zeta1 = contact_forces_k(
        x_new[2], z_sub, p.d, k.h_set, R, k.A_ps, k.mu_ps, k.alpha, k.k_z)
    gap = math.inf
    Pn = P.copy()
    if not math.isnan(beta1):
        Ps_new, gap = push_particle_k(x[:2].copy(), x_new[:2].copy(), Ps, R * math.cos(beta1), k.mu_tp)
        Pn[0] = Ps_new[0] - sc[0]
        Pn[1] = Ps_new[1] - sc[1]
    out = np.zeros(8)
    contact = (not math.isnan(beta1)) and gap <= k.gap_tolerance  # engaged within the adhesion range
    d_new = p.d
    z_sub_new = surface_height_k(modes, Pn[0], Pn[1])
    out[2] = beta1
    out[3] = gap
    out[5] = z_sub_new
    if contact:
        b, F_ps, F_tp, f_ps, f_tp, F_z, zeta = contact_forces_k(
            x_new[2], z_sub_new, p.d, k.h_set, R, k.A_ps, k.mu_ps, k.alpha, k.k_z)
        cap = k.force_cap
        F_ps = min(F_ps, cap)
        F_tp = min(F_tp, cap)
        zeta = min(zeta, cap / k.k_z)
        out[0] = zeta
        out[1] = F_tp
        out[2] = b
        out[4] = 1.0
        out[7] = F_ps
        a_new, dd = jkr_contact_k(F_ps, R, k.work_of_adhesion, k.modulus, k.jkr_printed)  # Eq. (4.1), paper 3
        if not math.isnan(dd):
            d_new = dd
    out[6] = d_new
    return x_new, Pn, out, d_new


def detect_events(t: NDArray[np.float64], gap: NDArray[np.float64], F_tp: NDArray[np.float64],
                  particle: NDArray[np.float64], goal: NDArray[np.float64], *, params: PushingParams,
                  goal_tolerance: float = 2e-9) -> dict[str, float | bool | None]:
    """Events of a run: contact lost, particle at B, force above the damage threshold.

    Parameters
    ----------
    t : ndarray (n,)  [s]
    gap : ndarray (n,)  [m]
        Tip-particle gap (0 while pushing; engaged up to ``params.gap_tolerance``).
    F_tp : ndarray (n,)  [N]
        Tip-particle normal force.
    particle : ndarray (n, 2)  [m]
        Particle centre in the sample frame.
    goal : ndarray (2,)  [m]
        Where the particle centre should end (point B plus the contact offset).
    params : PushingParams
        For the thresholds.
    goal_tolerance : float  [m]
        Distance to the goal that counts as "reached B".

    Returns
    -------
    dict
        ``contact_made_time_s`` (first sample pushing, gap 0), ``contact_lost`` (gap above ``gap_tolerance``
        after that, or never made),
        ``contact_fraction`` (fraction of samples engaged),
        ``contact_lost_time_s``, ``contact_fraction``, ``reached_B``, ``reached_B_time_s``,
        ``damage``, ``damage_time_s``, ``max_tip_force_N``.
    """
    touching = gap <= 1e-12  # pushing (the tip on the contact circle)
    engaged = gap <= params.gap_tolerance  # loads on (within the adhesion range)
    first = int(np.argmax(touching)) if touching.any() else None
    lost_t = None
    if first is not None:
        lost = np.flatnonzero(gap[first:] > params.gap_tolerance)
        lost_t = float(t[first + lost[0]]) if lost.size else None
    dist = np.linalg.norm(particle - goal[None, :], axis=1)
    reached = np.flatnonzero(dist <= goal_tolerance)
    dmg = np.flatnonzero(F_tp > params.damage_force)
    return {
        "contact_made_time_s": None if first is None else float(t[first]),
        "contact_lost": bool(first is None or lost_t is not None),
        "contact_lost_time_s": lost_t,
        "contact_fraction": float(engaged.mean()),
        "reached_B": bool(reached.size > 0),
        "reached_B_time_s": float(t[reached[0]]) if reached.size else None,
        "damage": bool(dmg.size > 0),
        "damage_time_s": float(t[dmg[0]]) if dmg.size else None,
        "max_tip_force_N": float(np.max(F_tp)) if F_tp.size else 0.0,
    }


def make_pushing(params: PushingParams | None = None) -> Plant:
    """The loaded piezo stage of the pushing plant as a :class:`~nanoctl.plants.base.Plant`, Eq. (4.9), paper 3.

    ``dynamics`` is :func:`pushing_dynamics` with the contact flag, surface height and indentation of
    :meth:`PushingParams.as_array` (contact on at the nominal set-up); the particle, the substrate and the drift
    are advanced by :func:`pushing_step_k`.
    """
    return Plant(name="afm_pushing", params=params or make_pushing_params(), dynamics=pushing_dynamics,
                 state_names=STATE_NAMES, state_units=STATE_UNITS, input_names=("tau_x", "tau_y", "tau_z"),
                 input_units=("m", "m", "m"), state_scale=(1e-9, 1e-9, 1e-9, 1e-6, 1e-6, 1e-6),
                 input_scale=(1e-9, 1e-9, 1e-9))
