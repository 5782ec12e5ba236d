"""Tip-particle-substrate contact mechanics of AFM nanoparticle pushing (Sec. III-IV, paper 3).

One job: the forces of a particle pushed by an AFM tip across a substrate, in
SI units, each with its equation number:

- :func:`hamaker_in_liquid`: ``H = sqrt((H_tip - H_liquid)(H_particle - H_liquid))``, Sec. III.A, paper 3.
- :func:`van_der_waals_particle_substrate`: Eq. (3.1) with the roughness factor of Eq. (3.2), paper 3
  (the roughness factor and the capillary force (3.3) come from :mod:`nanoctl.physics.adhesion`).
- :func:`particle_substrate_adhesion`: ``A_ps = A_vdw + A_cap (+ A_es)``, Sec. III, paper 3.
- :func:`sliding_friction`: ``f_ps = mu_ps F_ps``, Eq. (3.4), paper 3.
- :func:`effective_modulus`, :func:`jkr_contact`: JKR contact radius and indentation, Eq. (4.1), paper 3.
- :func:`static_phase_forces`: the stick phase before sliding, Eq. (4.2), paper 3.
- :func:`sliding_forces`: the quasi-static sliding equilibrium, Eq. (4.3)-(4.4), paper 3.
- :func:`cantilever_force_z`, :func:`deflection_from_force`, :func:`force_from_deflection`: Eq. (4.5)-(4.6).
- :func:`pushing_angle`: the pushing angle with roughness, Eq. (4.8), paper 3.
- :class:`ContactParams`: the materials and geometry (literature values where the paper gives none).
- Kernels (scalar, compiled, no validation): ``pushing_angle_k``, ``sliding_forces_k``,
  ``jkr_contact_k``, ``cantilever_force_z_k``, ``contact_forces_k``.

Symbols
-------
``R_p`` particle radius [m]; ``R_t`` tip radius [m]; ``H`` Hamaker constant [J];
``h`` particle-substrate distance [m]; ``b`` peak-to-peak roughness [m];
``A_ps`` particle-substrate adhesion [N]; ``F_ps``, ``f_ps`` particle-substrate
normal and friction force [N]; ``F_tp``, ``f_tp`` tip-particle normal and
friction force [N]; ``mu_ps`` friction coefficient [-]; ``w`` work of adhesion
[J/m^2]; ``K`` effective elastic modulus [Pa]; ``a`` contact radius [m];
``d`` indentation [m]; ``beta`` pushing angle [rad]; ``alpha`` cantilever tilt
[rad]; ``phi = beta - alpha`` [rad]; ``zeta_z`` vertical deflection [m];
``k_z`` cantilever stiffness [N/m]; ``h_set`` tip parking height [m].

Notes
-----
Deviation (Eq. (4.1), paper 3): the printed indentation is
``d = a^2/R_p - (2/3) sqrt(3 pi w a / K)``; the JKR solution with
``K = (4/3) E*`` and the same ``a^3`` is ``d = a^2/R_p - (2/3) sqrt(6 pi w a / K)``
(Johnson, Kendall & Roberts [1]_; Maugis [2]_, Eq. (5.94)). :func:`jkr_contact`
follows the print by default and gives the JKR form with ``printed=False``;
the difference is a few tenths of a nanometre for the particles here.

Deviation (Eq. (4.2), paper 3): ``F_x^c // F_y^c`` ("F_x^c or F_y^c") is read
as the in-plane cantilever force along the pushing direction; for pushing
along a general direction we take its magnitude ``hypot(F_x^c, F_y^c)``.

Interpretation (Eq. (4.8), paper 3): ``h_set`` is the parking height of the
tip apex above the centre of an undeformed particle resting on the mean
surface (``z_s = z_sub = 0``), so that ``R_p sin(beta)`` is the height of the
contact point above the particle centre; the paper does not define the datum.

References
----------
.. [1] K. L. Johnson, K. Kendall, A. D. Roberts, "Surface energy and the contact
   of elastic solids", Proc. R. Soc. Lond. A 324 (1971) 301-313, doi:10.1098/rspa.1971.0141.
.. [2] D. Maugis, *Contact, Adhesion and Rupture of Elastic Solids*, Springer, 2000.
.. [3] J. N. Israelachvili, *Intermolecular and Surface Forces*, 3rd ed., 2011,
   Table 13.2 (Hamaker constants: water 3.7e-20 J, gold ~40e-20 J, Si3N4 16.7e-20 J),
   Sec. 13.7 (cut-off distance D0 = 0.165 nm).
.. [4] M. Sitti, H. Hashimoto, "Controlled pushing of nanoparticles: modeling and
   experiments", IEEE/ASME Trans. Mechatronics 5(2) (2000) 199-211, doi:10.1109/3516.847093.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl._jit import kernel
from nanoctl.errors import InputError
from nanoctl.physics._checks import checked_array as _arr
from nanoctl.physics._checks import scalar_or_array as _out
from nanoctl.physics.adhesion import (
    capillary_sphere_plane_k,
    electrostatic_sphere_k,
    roughness_factor_k,
)

__all__ = [
    "ContactParams", "hamaker_in_liquid", "van_der_waals_particle_substrate", "particle_substrate_adhesion",
    "sliding_friction", "effective_modulus", "jkr_contact", "static_phase_forces", "sliding_forces",
    "cantilever_force_z", "deflection_from_force", "force_from_deflection", "pushing_angle", "jamming_angle",
    "pushing_angle_k", "sliding_forces_k", "jkr_contact_k", "cantilever_force_z_k", "contact_forces_k",
]


# ---------------------------------------------------------------- kernels (scalar, one source)
@kernel
def pushing_angle_k(h_set, z_s, z_sub, d, R_p, zeta_z, alpha):
    """``beta = asin((h_set - z_s - z_sub + d + zeta_z cos(alpha)) / R_p)``; NaN outside [-1, 1]."""
    arg = (h_set - z_s - z_sub + d + zeta_z * math.cos(alpha)) / R_p  # Eq. (4.8), paper 3
    if arg > 1.0 or arg < -1.0:
        return math.nan
    return math.asin(arg)


@kernel
def sliding_forces_k(A_ps, beta, d, R_p, mu_ps):
    """``(F_ps, F_tp, f_ps, f_tp)`` of Eq. (4.4), paper 3; ``inf`` when no sliding equilibrium exists."""
    c = math.cos(beta)
    s = math.sin(beta)
    q = 1.0 - d / R_p
    den = c - (q + s) * mu_ps
    if den <= 0.0 or c <= 0.0:
        return math.inf, math.inf, math.inf, math.inf  # jammed: the particle cannot slide
    F_ps = A_ps * c / den  # Eq. (4.4), paper 3
    f_ps = mu_ps * F_ps  # Eq. (3.4), paper 3
    F_tp = (q * s + 1.0) / c * mu_ps * F_ps  # Eq. (4.4), paper 3
    f_tp = f_ps * q  # Eq. (4.3), paper 3: f_tp R_p = f_ps (R_p - d)
    return F_ps, F_tp, f_ps, f_tp


@kernel
def jkr_contact_k(F, R_p, w, K, printed):
    """JKR contact radius and indentation ``(a, d)``, Eq. (4.1), paper 3 (``printed`` selects the form)."""
    c = 3.0 * math.pi * R_p * w
    disc = 6.0 * math.pi * R_p * w * F + c * c
    if disc < 0.0:
        return math.nan, math.nan  # beyond pull-off: no contact
    a3 = R_p * (F + c + math.sqrt(disc)) / K  # Eq. (4.1), paper 3
    if a3 <= 0.0:
        return 0.0, 0.0
    a = a3 ** (1.0 / 3.0)
    k = 3.0 if printed else 6.0  # Deviation: printed 3 pi w a / K, JKR 6 pi w a / K (module Notes)
    d = a * a / R_p - (2.0 / 3.0) * math.sqrt(k * math.pi * w * a / K)  # Eq. (4.1), paper 3
    return a, d


@kernel
def cantilever_force_z_k(f_tp, F_tp, phi):
    """``F_z^c = f_tp cos(phi) + F_tp sin(phi)``, Eq. (4.6), paper 3."""
    return f_tp * math.cos(phi) + F_tp * math.sin(phi)  # Eq. (4.6), paper 3


@kernel
def contact_forces_k(z_s, z_sub, d, h_set, R_p, A_ps, mu_ps, alpha, k_z):
    """All forces of the sliding contact at stage height ``z_s`` over surface height ``z_sub``.

    Returns ``(beta, F_ps, F_tp, f_ps, f_tp, F_z, zeta_z)``; ``beta`` is NaN when the
    tip is above the particle top or below its bottom (no contact), the forces are
    ``inf`` when the contact is jammed (no sliding equilibrium, Eq. (4.4) singular).
    """
    beta = pushing_angle_k(h_set, z_s, z_sub, d, R_p, 0.0, alpha)  # Eq. (4.8), paper 3 (approximate form)
    if math.isnan(beta):
        return beta, A_ps, 0.0, 0.0, 0.0, 0.0, 0.0
    F_ps, F_tp, f_ps, f_tp = sliding_forces_k(A_ps, beta, d, R_p, mu_ps)
    F_z = cantilever_force_z_k(f_tp, F_tp, beta - alpha)  # Eq. (4.6), paper 3: phi = beta - alpha
    return beta, F_ps, F_tp, f_ps, f_tp, F_z, F_z / k_z  # Eq. (4.5), paper 3: zeta_z ~ F_z / k_z


# ---------------------------------------------------------------- validation helpers
# ---------------------------------------------------------------- public functions
def hamaker_in_liquid(h_tip: ArrayLike, h_particle: ArrayLike, h_liquid: ArrayLike) -> NDArray[np.float64] | float:
    """Combined Hamaker constant across the liquid layer, ``sqrt((H_tip - H_liquid)(H_particle - H_liquid))``.

    Parameters
    ----------
    h_tip, h_particle, h_liquid : float or ndarray
        Hamaker constants of the tip, particle and liquid materials [J] (>= 0).

    Returns
    -------
    float or ndarray
        ``H`` [J].

    Raises
    ------
    ValueError
        When ``(H_tip - H_liquid)(H_particle - H_liquid) < 0`` (the formula has no real value).

    Notes
    -----
    ``H = sqrt((H_tip - H_liquid)(H_particle - H_liquid))``, Sec. III.A, paper 3 (its [4]).
    This differs from the combining relation of Israelachvili [3]_, Eq. (13.16)
    (:func:`nanoctl.physics.adhesion.combined_hamaker`); we implement the paper's.
    """
    a = _arr("h_tip", h_tip, nonneg=True)
    b = _arr("h_particle", h_particle, nonneg=True)
    c = _arr("h_liquid", h_liquid, nonneg=True)
    prod = (a - c) * (b - c)
    if np.any(prod < 0):
        raise InputError(f"hamaker_in_liquid: (H_tip - H_liquid)(H_particle - H_liquid) must be >= 0, got {prod!r}.")
    return _out(np.sqrt(prod))  # Sec. III.A, paper 3


def van_der_waals_particle_substrate(hamaker: ArrayLike, radius: ArrayLike, distance: ArrayLike, *,
                                     roughness: ArrayLike = 0.0) -> NDArray[np.float64] | float:
    """Van der Waals attraction of a sphere to a flat substrate, with the roughness reduction.

    Parameters
    ----------
    hamaker : float or ndarray
        ``H`` [J] (>= 0).
    radius : float or ndarray
        Particle radius ``R_p`` [m] (> 0).
    distance : float or ndarray
        Particle-substrate distance ``h`` [m] (> 0).
    roughness : float or ndarray
        Peak-to-peak height of the surface irregularity ``b`` [m] (>= 0); 0 = smooth, Eq. (3.1).

    Returns
    -------
    float or ndarray
        ``A_vdw`` [N], the magnitude of the pull towards the substrate.

    Notes
    -----
    ``A_vdw = 2 H R^3 / (3 h^2 (h + 2R)^2) * (h / (h + b/2))^2``, Eq. (3.1)-(3.2), paper 3.
    For ``h << R`` it tends to ``H R / (6 h^2)``, Eq. (3.1) of paper 1.
    """
    H = _arr("hamaker", hamaker, nonneg=True)
    R = _arr("radius", radius, positive=True)
    h = _arr("distance", distance, positive=True)
    b = _arr("roughness", roughness, nonneg=True)
    smooth = 2.0 * H * R**3 / (3.0 * h**2 * (h + 2.0 * R) ** 2)  # Eq. (3.1), paper 3
    return _out(smooth * np.vectorize(roughness_factor_k)(h, b))  # Eq. (3.2), paper 3


def particle_substrate_adhesion(params: "ContactParams", *, roughness: float) -> float:
    """Total particle-substrate adhesion ``A_ps = A_vdw + A_cap + A_es`` [N], Sec. III, paper 3.

    Parameters
    ----------
    params : ContactParams
        Materials and geometry.
    roughness : float
        Peak-to-peak roughness ``b`` of Eq. (3.2) [m] (>= 0).

    Returns
    -------
    float
        ``A_ps`` [N]; the electrostatic term only when ``params.electrostatic`` is on.

    Notes
    -----
    Van der Waals (3.1)-(3.2) at the contact distance ``h``; capillary (3.3)
    ``4 pi gamma R_p (1 - (h - 2e)/(2r))`` (clipped to its range, see
    :mod:`nanoctl.physics.adhesion`); electrostatic neglected as the paper
    argues (< 1 % of capillary, Sec. III.C) unless switched on.
    """
    p = params
    if not roughness >= 0:
        raise InputError(f"particle_substrate_adhesion: `roughness` must be >= 0 m, got {roughness}.")
    H = hamaker_in_liquid(p.hamaker_tip, p.hamaker_particle, p.hamaker_liquid)
    a_vdw = van_der_waals_particle_substrate(H, p.radius_particle, p.distance, roughness=roughness)
    a_cap = capillary_sphere_plane_k(p.surface_tension, p.radius_particle, p.distance, p.film_thickness,
                                     p.meniscus_radius)  # Eq. (3.3), paper 3
    a_es = electrostatic_sphere_k(2.0 * p.radius_particle, p.field, p.relative_permittivity) if p.electrostatic else 0.0
    return float(a_vdw + a_cap + a_es)


def sliding_friction(mu_ps: ArrayLike, normal_force: ArrayLike) -> NDArray[np.float64] | float:
    """Particle-substrate sliding friction ``f_ps = mu_ps F_ps`` [N], Eq. (3.4), paper 3.

    Parameters
    ----------
    mu_ps : float or ndarray
        Sliding friction coefficient [-] (>= 0).
    normal_force : float or ndarray
        Normal force ``F_ps`` [N] (>= 0).

    Returns
    -------
    float or ndarray
        ``f_ps`` [N].
    """
    mu = _arr("mu_ps", mu_ps, nonneg=True)
    F = _arr("normal_force", normal_force, nonneg=True)
    return _out(mu * F)  # Eq. (3.4), paper 3


def effective_modulus(e_1: float, nu_1: float, e_2: float, nu_2: float) -> float:
    """JKR effective modulus ``K = (4/3) / ((1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2)`` [Pa].

    Parameters
    ----------
    e_1, e_2 : float
        Young's moduli [Pa] (> 0).
    nu_1, nu_2 : float
        Poisson ratios [-] in [0, 0.5].

    Returns
    -------
    float
        ``K`` [Pa] of Eq. (4.1), paper 3 (Johnson et al. [1]_).
    """
    for name, v in (("e_1", e_1), ("e_2", e_2)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"effective_modulus: `{name}` must be > 0 Pa, got {v}.")
    for name, v in (("nu_1", nu_1), ("nu_2", nu_2)):
        if not 0 <= v <= 0.5:
            raise InputError(f"effective_modulus: `{name}` must be in [0, 0.5], got {v}.")
    return (4.0 / 3.0) / ((1 - nu_1**2) / e_1 + (1 - nu_2**2) / e_2)


def jkr_contact(load: float, radius: float, work_of_adhesion: float, modulus: float, *,
                printed: bool = True) -> tuple[float, float]:
    """JKR contact radius and indentation of the particle on the substrate, Eq. (4.1), paper 3.

    Parameters
    ----------
    load : float
        Normal load ``F_ps`` [N]; down to the pull-off load ``-3/2 pi R w``.
    radius : float
        Particle radius ``R_p`` [m] (> 0).
    work_of_adhesion : float
        ``w`` [J/m^2] (>= 0).
    modulus : float
        Effective modulus ``K`` [Pa] (> 0), see :func:`effective_modulus`.
    printed : bool
        True: the indentation as printed in paper 3; False: the JKR form (module Notes).

    Returns
    -------
    a, d : float
        Contact radius [m] and indentation [m].

    Raises
    ------
    ValueError
        Bad arguments, or a load below pull-off (no contact).

    Notes
    -----
    ``a^3 = R_p (F + 3 pi R_p w + sqrt(6 pi R_p w F + (3 pi R_p w)^2)) / K``,
    ``d = a^2 / R_p - (2/3) sqrt(3 pi w a / K)``, Eq. (4.1), paper 3.
    Deviation: ``printed=False`` uses ``6 pi`` in ``d`` (module Notes).
    """
    _arr("load", load)
    _arr("radius", radius, positive=True)
    _arr("work_of_adhesion", work_of_adhesion, nonneg=True)
    _arr("modulus", modulus, positive=True)
    a, d = jkr_contact_k(float(load), float(radius), float(work_of_adhesion), float(modulus), bool(printed))
    if math.isnan(a):
        raise InputError(f"jkr_contact: load {load} N is below the pull-off load "
                         f"{-1.5 * math.pi * radius * work_of_adhesion} N (no contact).")
    return a, d


def static_phase_forces(x_s: float, y_s: float, *, k_x: float, k_y: float, k_z: float, alpha: float,
                        adhesion: float) -> dict[str, float]:
    """Forces while the particle sticks and follows the stage (before sliding), Eq. (4.2), paper 3.

    Parameters
    ----------
    x_s, y_s : float
        Stage displacement since contact [m] (equal to the cantilever's ``x, y``).
    k_x, k_y, k_z : float
        Cantilever stiffness along x, y, z [N/m] (> 0).
    alpha : float
        Cantilever tilt [rad].
    adhesion : float
        ``A_ps`` [N].

    Returns
    -------
    dict
        ``F_x, F_y, F_z`` (cantilever forces), ``F_lat`` (in-plane magnitude),
        ``F_ps`` (normal) and ``f_ps`` (friction needed to hold the particle) [N].

    Notes
    -----
    ``F_x = k_x x_s cos(alpha)``, ``F_y = k_y y_s cos(alpha)``,
    ``F_z = k_z sqrt(x_s^2 + y_s^2) sin(alpha)``,
    ``F_ps = A_ps + F_lat sin(alpha) + F_z cos(alpha)``,
    ``f_ps = F_lat cos(alpha) - F_z sin(alpha)``, Eq. (4.2), paper 3.
    The particle starts sliding when ``f_ps`` exceeds the static friction ``mu_s F_ps``.
    Deviation: ``F_x^c // F_y^c`` read as ``F_lat = hypot(F_x, F_y)`` (module Notes).
    """
    for name, v in (("k_x", k_x), ("k_y", k_y), ("k_z", k_z)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"static_phase_forces: `{name}` must be > 0 N/m, got {v}.")
    F_x = k_x * x_s * math.cos(alpha)  # Eq. (4.2), paper 3
    F_y = k_y * y_s * math.cos(alpha)  # Eq. (4.2), paper 3
    F_z = k_z * math.hypot(x_s, y_s) * math.sin(alpha)  # Eq. (4.2), paper 3
    F_lat = math.hypot(F_x, F_y)  # Deviation: F_x^c // F_y^c -> in-plane magnitude
    F_ps = adhesion + F_lat * math.sin(alpha) + F_z * math.cos(alpha)  # Eq. (4.2), paper 3
    f_ps = F_lat * math.cos(alpha) - F_z * math.sin(alpha)  # Eq. (4.2), paper 3
    return {"F_x": F_x, "F_y": F_y, "F_z": F_z, "F_lat": F_lat, "F_ps": F_ps, "f_ps": f_ps}


def sliding_forces(adhesion: float, beta: float, *, indentation: float, radius: float,
                   mu_ps: float) -> dict[str, float]:
    """Quasi-static forces while the particle slides at slow constant speed, Eq. (4.3)-(4.4), paper 3.

    Parameters
    ----------
    adhesion : float
        ``A_ps`` [N] (>= 0).
    beta : float
        Pushing angle [rad] in (-pi/2, pi/2).
    indentation : float
        ``d`` [m], ``0 <= d < R_p``.
    radius : float
        ``R_p`` [m] (> 0).
    mu_ps : float
        Particle-substrate friction coefficient [-] (>= 0).

    Returns
    -------
    dict
        ``F_ps, F_tp, f_ps, f_tp`` [N]; all ``inf`` when jammed (``beta`` at or above
        :func:`jamming_angle`: no sliding equilibrium).

    Notes
    -----
    ``F_ps = A_ps cos(beta) / (cos(beta) - (1 - d/R_p + sin(beta)) mu_ps)``,
    ``F_tp = ((1 - d/R_p) sin(beta) + 1) / cos(beta) mu_ps F_ps``, Eq. (4.4), paper 3;
    ``f_ps = mu_ps F_ps`` and ``f_tp = f_ps (R_p - d)/R_p``, Eq. (4.3), paper 3.
    """
    _arr("adhesion", adhesion, nonneg=True)
    _arr("radius", radius, positive=True)
    _arr("mu_ps", mu_ps, nonneg=True)
    if not abs(beta) < math.pi / 2:
        raise InputError(f"sliding_forces: `beta` must be in (-pi/2, pi/2) rad, got {beta}.")
    if not 0 <= indentation < radius:
        raise InputError(f"sliding_forces: `indentation` must be in [0, R_p) m, got {indentation}.")
    F_ps, F_tp, f_ps, f_tp = sliding_forces_k(float(adhesion), float(beta), float(indentation), float(radius),
                                              float(mu_ps))
    return {"F_ps": F_ps, "F_tp": F_tp, "f_ps": f_ps, "f_tp": f_tp}


def jamming_angle(mu_ps: float, *, indentation: float = 0.0, radius: float = 1.0) -> float:
    """Pushing angle at which Eq. (4.4) becomes singular, ``cos(beta) = mu_ps (1 - d/R_p + sin(beta))`` [rad].

    Parameters
    ----------
    mu_ps : float
        Friction coefficient [-] (> 0).
    indentation, radius : float
        ``d`` and ``R_p`` [m] (only their ratio matters).

    Returns
    -------
    float
        ``beta_j`` [rad]: sliding needs ``beta < beta_j``.
    """
    if not mu_ps > 0:
        raise InputError(f"jamming_angle: `mu_ps` must be > 0, got {mu_ps}.")
    q = 1.0 - indentation / radius
    # cos(b) - mu sin(b) = mu q  ->  sqrt(1 + mu^2) cos(b + atan(mu)) = mu q
    return math.acos(mu_ps * q / math.sqrt(1.0 + mu_ps**2)) - math.atan(mu_ps)


def cantilever_force_z(f_tp: ArrayLike, F_tp: ArrayLike, *, beta: ArrayLike, alpha: float) -> NDArray[np.float64] | float:
    """Vertical cantilever force ``F_z^c = f_tp cos(phi) + F_tp sin(phi)``, ``phi = beta - alpha``, Eq. (4.6).

    Parameters
    ----------
    f_tp, F_tp : float or ndarray
        Tip-particle friction and normal force [N].
    beta : float or ndarray
        Pushing angle [rad].
    alpha : float
        Cantilever tilt [rad].

    Returns
    -------
    float or ndarray
        ``F_z^c`` [N].
    """
    phi = np.asarray(beta, dtype=float) - alpha
    return _out(np.asarray(f_tp, float) * np.cos(phi) + np.asarray(F_tp, float) * np.sin(phi))  # Eq. (4.6), paper 3


def deflection_from_force(F_z: ArrayLike, *, k_z: float, F_y: ArrayLike = 0.0,
                          k_yz: float = math.inf) -> NDArray[np.float64] | float:
    """Measured vertical deflection ``zeta_z = F_z^c / k_z + F_y^c / k_yz``, Eq. (4.5), paper 3.

    Parameters
    ----------
    F_z : float or ndarray
        ``F_z^c`` [N].
    k_z : float
        Vertical cantilever stiffness [N/m] (> 0).
    F_y : float or ndarray
        ``F_y^c`` [N] (cross-talk term).
    k_yz : float
        Cross stiffness [N/m]; ``inf`` gives the paper's approximation ``F_z^c / k_z``.

    Returns
    -------
    float or ndarray
        ``zeta_z`` [m].
    """
    if not k_z > 0 or not k_yz > 0:
        raise InputError(f"deflection_from_force: `k_z` and `k_yz` must be > 0 N/m, got {k_z}, {k_yz}.")
    cross = 0.0 if math.isinf(k_yz) else np.asarray(F_y, float) / k_yz
    return _out(np.asarray(F_z, float) / k_z + cross)  # Eq. (4.5), paper 3


def force_from_deflection(zeta_z: ArrayLike, *, k_z: float) -> NDArray[np.float64] | float:
    """``F_z^c = k_z zeta_z`` [N], the inverse of Eq. (4.5) (approximate form), paper 3.

    Parameters
    ----------
    zeta_z : float or ndarray
        Deflection [m].
    k_z : float
        Stiffness [N/m] (> 0).

    Returns
    -------
    float or ndarray
        ``F_z^c`` [N].
    """
    if not k_z > 0:
        raise InputError(f"force_from_deflection: `k_z` must be > 0 N/m, got {k_z}.")
    return _out(k_z * np.asarray(zeta_z, float))  # Eq. (4.5), paper 3


def pushing_angle(h_set: float, z_s: ArrayLike, z_sub: ArrayLike, *, indentation: float, radius: float,
                  zeta_z: float = 0.0, alpha: float = 0.0, exact: bool = False) -> NDArray[np.float64] | float:
    """Pushing angle with roughness, Eq. (4.8), paper 3.

    Parameters
    ----------
    h_set : float
        Tip parking height [m] (see the module Notes for its datum).
    z_s, z_sub : float or ndarray
        Stage height and substrate height under the particle [m].
    indentation : float
        ``d`` [m].
    radius : float
        ``R_p`` [m] (> 0).
    zeta_z, alpha : float
        Deflection [m] and tilt [rad]; used only with ``exact=True``.
    exact : bool
        Keep the ``zeta_z cos(alpha)`` term (the first line of (4.8)); default the approximation.

    Returns
    -------
    float or ndarray
        ``beta`` [rad].

    Raises
    ------
    ValueError
        When the argument of ``asin`` leaves [-1, 1]: the tip is above the top or
        below the bottom of the particle (no contact).

    Notes
    -----
    ``beta = asin((h_set - z_s - z_sub + d + zeta_z cos(alpha)) / R_p)
    ~ asin((h_set - z_s - z_sub + d) / R_p)``, Eq. (4.8), paper 3.
    """
    if not radius > 0:
        raise InputError(f"pushing_angle: `radius` must be > 0 m, got {radius}.")
    extra = zeta_z * math.cos(alpha) if exact else 0.0
    arg = (h_set - np.asarray(z_s, float) - np.asarray(z_sub, float) + indentation + extra) / radius  # Eq. (4.8)
    if np.any(np.abs(arg) > 1):
        raise InputError(f"pushing_angle: (h_set - z_s - z_sub + d)/R_p must be in [-1, 1], got {arg!r} "
                         "(the tip is above or below the particle: no contact).")
    return _out(np.arcsin(arg))


# Pure-material Hamaker constants in vacuum, Israelachvili [3] Table 13.2.
_H_WATER = 3.7e-20
_H_GOLD = 40e-20
_H_SI3N4 = 16.7e-20


@dataclass(frozen=True, slots=True, kw_only=True)
class ContactParams:
    """Materials and geometry of the tip-particle-substrate contact of paper 3.

    The paper gives ``R_p = 30 nm`` (Sec. VII), ``R_t = 30 nm`` (Sec. III) and
    the desired deflection 12.77 nm (Sec. VII, from its [1]); the rest are
    literature values for a gold particle pushed by a silicon-nitride tip on a
    silicon substrate in ambient air (the experiments of paper 2, Fig. 12:
    "30nm Gold Particles").
    """

    radius_particle: float = 30e-9  # [m], Sec. VII, paper 3
    radius_tip: float = 30e-9  # [m], Sec. III, paper 3
    hamaker_tip: float = _H_SI3N4  # [J], Si3N4, Israelachvili Table 13.2
    hamaker_particle: float = _H_GOLD  # [J], gold, Israelachvili Table 13.2 (as adhesion.py)
    hamaker_liquid: float = _H_WATER  # [J], water, Israelachvili Table 13.2
    distance: float = 0.4e-9  # [m], particle-substrate distance at contact: our choice, the
    #                           ~0.4 nm cut-off used in AFM manipulation models (Sitti & Hashimoto [4])
    surface_tension: float = 0.0728  # [N/m], water at 20 C (CRC; as adhesion.py)
    film_thickness: float = 0.2e-9  # [m], one adsorbed monolayer at 50 % RH (as adhesion.py)
    meniscus_radius: float = 0.78e-9  # [m], Kelvin radius of water at 50 % RH, 20 C (as adhesion.py)
    electrostatic: bool = False  # Sec. III.C, paper 3: neglected (< 1 % of capillary); switchable
    field: float = 1e5  # [V/m], only with `electrostatic` (as adhesion.py)
    relative_permittivity: float = 6.9  # [-], gold-coated particle treated as a good dielectric: our choice
    mu_ps: float = 0.3  # [-], particle-substrate sliding friction: our choice (typical Au/Si, [4])
    mu_tp: float = 0.3  # [-], tip-particle friction (sets the friction cone of the 2-D pushing model)
    work_of_adhesion: float = 2 * 0.0728  # [J/m^2], water-mediated contact, w = 2 gamma: our choice
    modulus: float = 7.65e10  # [Pa], K of Eq. (4.1) for Au (78 GPa, 0.44) on Si (130 GPa, 0.28)
    jkr_printed: bool = True  # Eq. (4.1) as printed (see Deviation in the module Notes)
    alpha: float = math.radians(10.0)  # [rad], cantilever tilt: our choice (paper gives none)
    k_z: float = 1.0  # [N/m], cantilever vertical stiffness: our choice (contact-mode cantilever)

    def __post_init__(self) -> None:
        for name in ("radius_particle", "radius_tip", "distance", "meniscus_radius", "modulus", "k_z"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"ContactParams: `{name}` must be > 0, got {v}.")
        for name in ("hamaker_tip", "hamaker_particle", "hamaker_liquid", "surface_tension", "film_thickness",
                     "mu_ps", "mu_tp", "work_of_adhesion"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"ContactParams: `{name}` must be >= 0, got {v}.")
        if not 0 <= self.alpha < math.pi / 2:
            raise InputError(f"ContactParams: `alpha` must be in [0, pi/2) rad, got {self.alpha}.")
        if (self.hamaker_tip - self.hamaker_liquid) * (self.hamaker_particle - self.hamaker_liquid) < 0:
            raise InputError("ContactParams: (H_tip - H_liquid)(H_particle - H_liquid) must be >= 0.")

    @property
    def hamaker(self) -> float:
        """``H`` of Sec. III.A, paper 3 [J]."""
        return float(hamaker_in_liquid(self.hamaker_tip, self.hamaker_particle, self.hamaker_liquid))
