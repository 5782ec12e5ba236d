"""Adhesion forces between micro-spheres and flat surfaces: van der Waals, capillary, electrostatic.

Section III, paper 1 (also used by the pushing model of paper 3). Every force
is a plain function of SI arguments that works on scalars and NumPy arrays
(broadcasting), returns the *magnitude* of an attractive force in newtons, and
carries its equation number. The formulas are written once as plain
arithmetic (``_*_formula``) and compiled from the same source into the numba
kernels ``*_k`` that the closed-loop simulators call (scalar arguments, no
validation; validation is done by the public functions, STYLE.md Sec. 8).

Public API (stable names, imported by other subpackages)
--------------------------------------------------------
- :func:`van_der_waals_sphere_plane` ``(hamaker, radius, distance)``: A R / (6 D^2), Eq. (3.1).
- :func:`van_der_waals_sphere_sphere` ``(hamaker, radius_1, radius_2, distance)``: Eq. (3.1), ball-ball.
- :func:`roughness_factor` ``(distance, roughness)``: (z / (z + b/2))^2, Eq. (3.2).
- :func:`van_der_waals_rough` ``(hamaker, radius, distance, *, roughness)``: Eq. (3.2) applied to (3.1).
- :func:`capillary_sphere_plane` ``(surface_tension, radius, distance, *, film_thickness, meniscus_radius)``: Eq. (3.3).
- :func:`kelvin_radius` ``(humidity, *, temperature, surface_tension, molar_volume)``: meniscus radius from humidity.
- :func:`reduced_diameter` ``(diameter_1, diameter_2)``: d = d1 d2 / (d1 + d2), Sec. III.C.
- :func:`electrostatic_sphere` ``(diameter, field, *, relative_permittivity)``: Eq. (3.4).
- :func:`combined_hamaker` ``(a_11, a_22, a_33)``: A_132 from the pure-material constants.
- :class:`AdhesionEnvironment`: frozen record of literature values (Hamaker constants,
  water, humidity, roughness, field), with :meth:`AdhesionEnvironment.sphere_plane`
  (the total sphere-plane adhesion of one interface).
- Kernels (scalar, compiled): ``van_der_waals_sphere_plane_k``, ``roughness_factor_k``,
  ``capillary_sphere_plane_k``, ``electrostatic_sphere_k``.

Symbols
-------
``A`` Hamaker constant [J]; ``R`` sphere radius [m]; ``D`` (= ``z`` = ``h``)
separation [m]; ``b`` roughness height [m]; ``gamma`` liquid surface energy
[N/m]; ``e`` water film thickness [m]; ``r`` meniscus radius [m]; ``d``
(reduced) diameter [m]; ``E`` electric field [V/m]; ``eps_1`` relative
permittivity [-].

Notes
-----
Deviation (Eq. (3.4), paper 1): the paper calls ``E`` "the voltage between the
probe and the substrate"; ``eps0 pi d^2 (...)^2 E^2`` has units of newtons only
if ``E`` is a field [V/m], so ``E`` is a field here.

Deviation (Eq. (3.3), paper 1): the formula holds for ``2e <= h <= 2e + 2r``.
Below ``2e`` the films touch and the force is held at its contact value
``4 pi gamma R``; above ``2e + 2r`` the bridge has broken and the force is 0
(Rollot et al. [2]_ use the same range). The paper states no range.

References
----------
.. [1] J. N. Israelachvili, *Intermolecular and Surface Forces*, 3rd ed.,
   Academic Press, 2011. Eq. (13.16) (combining relation), Table 13.2
   (Hamaker constants), Sec. 17.5 (Kelvin radius, 0.54 nm / ln(p0/p) for water at 20 C).
.. [2] Y. Rollot, S. Regnier, J.-C. Guinot, "Simulation of micro-manipulations:
   adhesion forces and specific dynamic models", Int. J. Adhesion and Adhesives
   19 (1999) 35-48, doi:10.1016/S0143-7496(98)00055-2.
.. [3] D. B. Asay, S. H. Kim, "Evolution of the adsorbed water layer structure on
   silicon oxide at room temperature", J. Phys. Chem. B 109 (2005) 16760-16763,
   doi:10.1021/jp053042o (about one ice-like monolayer, ~0.2-0.3 nm, below 30-50 % RH).
.. [4] CRC Handbook of Chemistry and Physics, 97th ed.: water surface tension
   0.0728 N/m at 20 C, molar volume 1.805e-5 m^3/mol.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl._jit import kernel
from nanoctl.errors import InputError
from nanoctl.physics._checks import checked_array
from nanoctl.physics._checks import scalar_or_array as _out

__all__ = [
    "AdhesionEnvironment", "van_der_waals_sphere_plane", "van_der_waals_sphere_sphere", "roughness_factor",
    "van_der_waals_rough", "capillary_sphere_plane", "kelvin_radius", "reduced_diameter", "electrostatic_sphere",
    "combined_hamaker", "van_der_waals_sphere_plane_k", "roughness_factor_k", "capillary_sphere_plane_k",
    "electrostatic_sphere_k", "EPS0", "GAS_CONSTANT",
]

EPS0 = 8.8541878128e-12  # [F/m], CODATA 2018
GAS_CONSTANT = 8.314462618  # [J/(mol K)], CODATA 2018


# ---------------------------------------------------------------- formulas (one source)
def _vdw_formula(A, R, D):
    return A * R / (6.0 * D * D)  # Eq. (3.1), paper 1: F = A R / (6 D^2)


def _rough_formula(z, b):
    q = z / (z + 0.5 * b)
    return q * q  # Eq. (3.2), paper 1: (z / (z + b/2))^2


def _cap_formula(gamma, R, h, e, r):
    # Deviation: range 2e <= h <= 2e + 2r enforced by clipping (see module Notes).
    s = np.minimum(np.maximum(h - 2.0 * e, 0.0), 2.0 * r)
    return 4.0 * np.pi * gamma * R * (1.0 - s / (2.0 * r))  # Eq. (3.3), paper 1


def _elec_formula(d, E, eps1):
    c = 3.0 * eps1 / (eps1 + 2.0)
    return EPS0 * np.pi * d * d * c * c * E * E  # Eq. (3.4), paper 1 (E a field, see Deviation)


van_der_waals_sphere_plane_k = kernel(_vdw_formula)
roughness_factor_k = kernel(_rough_formula)
capillary_sphere_plane_k = kernel(_cap_formula)
electrostatic_sphere_k = kernel(_elec_formula)


# ---------------------------------------------------------------- validation helpers
def _arr(name: str, value: ArrayLike, *, positive: bool = False, nonneg: bool = False) -> NDArray[np.float64]:
    # a positive quantity may be +inf here (a sphere at infinite distance feels no force)
    return checked_array(name, value, positive=positive, nonneg=nonneg, allow_inf=positive)


# ---------------------------------------------------------------- public functions
def van_der_waals_sphere_plane(hamaker: ArrayLike, radius: ArrayLike, distance: ArrayLike) -> NDArray[np.float64] | float:
    """Van der Waals attraction between a sphere and a flat plate, ``A R / (6 D^2)``.

    The arguments keep the order of the formula (and of the brief shared with
    paper 3) rather than STYLE.md's keyword-only rule; all may be passed by name.

    Parameters
    ----------
    hamaker : float or ndarray
        Hamaker constant of the sphere-medium-plate system ``A`` [J] (>= 0).
    radius : float or ndarray
        Sphere radius ``R`` [m] (> 0).
    distance : float or ndarray
        Separation ``D`` [m] (> 0).

    Returns
    -------
    float or ndarray
        Magnitude of the attractive force [N]; broadcast shape of the inputs.

    Notes
    -----
    ``F = A R / (6 D^2)``, Eq. (3.1), paper 1 (ball-probe and ball-substrate).
    """
    A = _arr("hamaker", hamaker, nonneg=True)
    R = _arr("radius", radius, positive=True)
    D = _arr("distance", distance, positive=True)
    return _out(_vdw_formula(A, R, D))


def van_der_waals_sphere_sphere(hamaker: ArrayLike, radius_1: ArrayLike, radius_2: ArrayLike,
                                distance: ArrayLike) -> NDArray[np.float64] | float:
    """Van der Waals attraction between two spheres (Derjaguin), ``A R_eff / (6 D^2)``.

    Parameters
    ----------
    hamaker : float or ndarray
        Hamaker constant ``A`` [J].
    radius_1, radius_2 : float or ndarray
        Sphere radii [m] (> 0).
    distance : float or ndarray
        Surface separation ``D`` [m] (> 0).

    Returns
    -------
    float or ndarray
        Force magnitude [N].

    Notes
    -----
    Eq. (3.1), paper 1 (ball-ball) with ``R_eff = R1 R2 / (R1 + R2)``.

    Deviation: the paper writes ``A R_b / (6 D^2)`` for the ball-ball pair too;
    the Derjaguin approximation for two spheres ([1]_, Eq. (13.11)) has the
    reduced radius, which is ``R_b / 2`` for two equal balls. We use the
    reduced radius; pass ``radius_2 = inf`` for the sphere-plane limit.
    """
    R1 = _arr("radius_1", radius_1, positive=True)
    R2 = _arr("radius_2", radius_2, positive=True)
    with np.errstate(invalid="ignore"):
        Reff = np.where(np.isinf(R2), R1, np.where(np.isinf(R1), R2, R1 * R2 / (R1 + R2)))
    return van_der_waals_sphere_plane(hamaker, Reff, distance)


def roughness_factor(distance: ArrayLike, roughness: ArrayLike) -> NDArray[np.float64] | float:
    """Reduction of van der Waals force by surface asperities of height ``b``.

    Parameters
    ----------
    distance : float or ndarray
        Separation ``z`` [m] (> 0).
    roughness : float or ndarray
        Height of the irregularities ``b`` [m] (>= 0).

    Returns
    -------
    float or ndarray
        ``(z / (z + b/2))^2`` in (0, 1]; 1 at ``b = 0``, tends to 0 as ``b`` grows.

    Notes
    -----
    Eq. (3.2), paper 1.
    """
    z = _arr("distance", distance, positive=True)
    b = _arr("roughness", roughness, nonneg=True)
    return _out(_rough_formula(z, b))


def van_der_waals_rough(hamaker: ArrayLike, radius: ArrayLike, distance: ArrayLike, *,
                        roughness: ArrayLike) -> NDArray[np.float64] | float:
    """Sphere-plate van der Waals force with the roughness correction, Eq. (3.2) on Eq. (3.1), paper 1.

    Parameters
    ----------
    hamaker, radius, distance : float or ndarray
        As in :func:`van_der_waals_sphere_plane` [J, m, m].
    roughness : float or ndarray
        Asperity height ``b`` [m].

    Returns
    -------
    float or ndarray
        Force magnitude [N].
    """
    return np.asarray(roughness_factor(distance, roughness)) * van_der_waals_sphere_plane(hamaker, radius, distance)


def capillary_sphere_plane(surface_tension: ArrayLike, radius: ArrayLike, distance: ArrayLike, *,
                           film_thickness: ArrayLike, meniscus_radius: ArrayLike) -> NDArray[np.float64] | float:
    """Capillary (liquid-bridge) force between a wet sphere and a wet plate.

    Parameters
    ----------
    surface_tension : float or ndarray
        Liquid surface energy ``gamma`` [N/m] (>= 0).
    radius : float or ndarray
        Sphere radius ``R_p`` [m] (> 0).
    distance : float or ndarray
        Gap between the solid surfaces ``h`` [m] (>= 0).
    film_thickness : float or ndarray
        Water film thickness ``e`` on each surface [m] (>= 0).
    meniscus_radius : float or ndarray
        Meniscus radius of curvature ``r`` [m] (> 0).

    Returns
    -------
    float or ndarray
        Force magnitude [N], ``4 pi gamma R`` at contact, 0 once the bridge breaks.

    Notes
    -----
    ``F = 4 pi gamma R_p (1 - (h - 2e) / (2 r))``, Eq. (3.3), paper 1 (contact
    angle 0), for ``2e <= h <= 2e + 2r``; clipped outside (Deviation, module Notes).
    """
    g = _arr("surface_tension", surface_tension, nonneg=True)
    R = _arr("radius", radius, positive=True)
    h = _arr("distance", distance, nonneg=True)
    e = _arr("film_thickness", film_thickness, nonneg=True)
    r = _arr("meniscus_radius", meniscus_radius, positive=True)
    return _out(_cap_formula(g, R, h, e, r))


def kelvin_radius(humidity: ArrayLike, *, temperature: float = 293.15, surface_tension: float = 0.0728,
                  molar_volume: float = 1.805e-5) -> NDArray[np.float64] | float:
    """Kelvin radius of a water meniscus in equilibrium with vapour of relative humidity ``RH``.

    Parameters
    ----------
    humidity : float or ndarray
        Relative humidity ``RH`` in (0, 1) [-].
    temperature : float
        [K], default 20 C.
    surface_tension : float
        [N/m], water at 20 C [4]_.
    molar_volume : float
        [m^3/mol], water [4]_.

    Returns
    -------
    float or ndarray
        ``r_K = gamma V / (R_g T ln(1/RH))`` [m]; 0.78 nm at 50 % RH and 20 C ([1]_, Sec. 17.5).

    Notes
    -----
    The paper sets the humidity (50 %, Sec. VI, paper 1) but not how it enters
    (3.3); we take the meniscus radius ``r`` of (3.3) as the Kelvin radius.
    """
    rh = np.asarray(humidity, dtype=float)
    if not np.all((rh > 0) & (rh < 1)):
        raise InputError(f"`humidity` must be in (0, 1), got {humidity!r}.")
    if not temperature > 0:
        raise InputError(f"`temperature` must be > 0 K, got {temperature}.")
    return _out(surface_tension * molar_volume / (GAS_CONSTANT * temperature * np.log(1.0 / rh)))


def reduced_diameter(diameter_1: ArrayLike, diameter_2: ArrayLike) -> NDArray[np.float64] | float:
    """``d = d1 d2 / (d1 + d2)`` of Sec. III.C, paper 1; ``d2 = inf`` (a wall) gives ``d1``.

    Parameters
    ----------
    diameter_1, diameter_2 : float or ndarray
        Diameters [m] (> 0, ``inf`` allowed).

    Returns
    -------
    float or ndarray
        Reduced diameter [m].
    """
    d1 = _arr("diameter_1", diameter_1, positive=True)
    d2 = _arr("diameter_2", diameter_2, positive=True)
    with np.errstate(invalid="ignore"):
        d = np.where(np.isinf(d2), d1, np.where(np.isinf(d1), d2, d1 * d2 / (d1 + d2)))
    return _out(d)


def electrostatic_sphere(diameter: ArrayLike, field: ArrayLike, *, relative_permittivity: ArrayLike) -> NDArray[np.float64] | float:
    """Electrostatic (Coulomb, point-charge) attraction of a charged sphere to a wall.

    Parameters
    ----------
    diameter : float or ndarray
        (Reduced) diameter ``d`` [m] (> 0), see :func:`reduced_diameter`.
    field : float or ndarray
        Electric field ``E`` [V/m].
    relative_permittivity : float or ndarray
        ``eps_1`` of the sphere material [-] (>= 1).

    Returns
    -------
    float or ndarray
        ``eps0 pi d^2 (3 eps_1 / (eps_1 + 2))^2 E^2`` [N], Eq. (3.4), paper 1.

    Notes
    -----
    Deviation: ``E`` is a field [V/m], not a voltage (module Notes).
    """
    d = _arr("diameter", diameter, positive=True)
    E = _arr("field", field)
    eps = _arr("relative_permittivity", relative_permittivity, positive=True)
    if not np.all(eps >= 1):
        raise InputError(f"`relative_permittivity` must be >= 1, got {relative_permittivity!r}.")
    return _out(_elec_formula(d, E, eps))


def combined_hamaker(a_11: ArrayLike, a_22: ArrayLike, a_33: ArrayLike) -> NDArray[np.float64] | float:
    """Hamaker constant of media 1 and 2 across medium 3, ``(sqrt A11 - sqrt A33)(sqrt A22 - sqrt A33)``.

    Parameters
    ----------
    a_11, a_22, a_33 : float or ndarray
        Hamaker constants of the pure materials in vacuum [J] (>= 0).

    Returns
    -------
    float or ndarray
        ``A_132`` [J] ([1]_, Eq. (13.16)); negative means repulsion.
    """
    a1 = _arr("a_11", a_11, nonneg=True)
    a2 = _arr("a_22", a_22, nonneg=True)
    a3 = _arr("a_33", a_33, nonneg=True)
    return _out((np.sqrt(a1) - np.sqrt(a3)) * (np.sqrt(a2) - np.sqrt(a3)))


# Pure-material Hamaker constants in vacuum, [1]_ Table 13.2: water 3.7e-20 J,
# fused quartz 6.5e-20 J, metals (Au, Ag, Cu) 25-40e-20 J (we take 40e-20 J, gold).
_A_WATER = 3.7e-20
_A_SILICA = 6.5e-20
_A_GOLD = 40e-20


@dataclass(frozen=True, slots=True, kw_only=True)
class AdhesionEnvironment:
    """Materials and ambient conditions of the pick-up of paper 1 (and the pushing of paper 3).

    The paper gives roughness (1e-10 m) and humidity (50 %) only (Sec. VI,
    paper 1). Materials (our choice): a gold micro-sphere (paper 1's m_b = 1e-7 kg
    at R_b = 50 um implies a density of 1.9e5 kg/m^3; gold, 1.93e4 kg/m^3, is the
    densest common sphere material) on a silica (glass) substrate, picked with a
    gold-coated probe (the probe of [4] of paper 1), in ambient air with adsorbed
    water. The pick-up condition (5.1), paper 1, holds for this pair
    (A_bp > A_bs); for a silica sphere it would not (with m_b = 1e-7 kg).
    """

    hamaker_bp: float = float((np.sqrt(_A_GOLD) - np.sqrt(_A_WATER)) ** 2)
    # [J] ball-water-probe, gold-water-gold by Eq. (13.16) of [1] from Table 13.2: 1.94e-19 J
    hamaker_bs: float = float((np.sqrt(_A_GOLD) - np.sqrt(_A_WATER)) * (np.sqrt(_A_SILICA) - np.sqrt(_A_WATER)))
    # [J] ball-water-substrate, gold-water-silica by Eq. (13.16) of [1]: 2.76e-20 J
    hamaker_bb: float = float((np.sqrt(_A_GOLD) - np.sqrt(_A_WATER)) ** 2)  # [J] gold-water-gold
    roughness: float = 1e-10  # [m], Sec. VI, paper 1
    humidity: float = 0.5  # [-], Sec. VI, paper 1
    temperature: float = 293.15  # [K], 20 C (our choice: room temperature)
    surface_tension: float = 0.0728  # [N/m], water at 20 C, CRC Handbook [4]
    molar_volume: float = 1.805e-5  # [m^3/mol], water, CRC Handbook [4]
    film_thickness: float = 0.2e-9  # [m], about one adsorbed monolayer at 50 % RH, Asay & Kim [3]
    meniscus_radius: float | None = None  # [m]; None = Kelvin radius of `humidity` (0.78 nm at 50 %)
    relative_permittivity: float = 1e6  # [-], conductor limit for the gold ball ((3 eps/(eps+2))^2 -> 9)
    field: float = 1e5  # [V/m], our choice: 1 V of contact/patch potential across 10 um (paper gives none)

    def __post_init__(self) -> None:
        for name in ("hamaker_bp", "hamaker_bs", "hamaker_bb", "roughness", "surface_tension", "film_thickness"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"AdhesionEnvironment: `{name}` must be finite and >= 0, got {v}.")
        if not 0 < self.humidity < 1:
            raise InputError(f"AdhesionEnvironment: `humidity` must be in (0, 1), got {self.humidity}.")
        if not self.temperature > 0 or not self.molar_volume > 0:
            raise InputError("AdhesionEnvironment: `temperature` and `molar_volume` must be > 0.")
        if self.meniscus_radius is not None and not self.meniscus_radius > 0:
            raise InputError(f"AdhesionEnvironment: `meniscus_radius` must be > 0 or None, got {self.meniscus_radius}.")
        if not self.relative_permittivity >= 1:
            raise InputError(f"AdhesionEnvironment: `relative_permittivity` must be >= 1, got {self.relative_permittivity}.")
        if not np.isfinite(self.field):
            raise InputError(f"AdhesionEnvironment: `field` must be finite, got {self.field}.")

    @property
    def meniscus(self) -> float:
        """Meniscus radius ``r`` of Eq. (3.3) [m]: the given one, else the Kelvin radius of the humidity."""
        if self.meniscus_radius is not None:
            return float(self.meniscus_radius)
        return float(kelvin_radius(self.humidity, temperature=self.temperature,
                                   surface_tension=self.surface_tension, molar_volume=self.molar_volume))

    def sphere_plane(self, radius: ArrayLike, distance: ArrayLike, *, hamaker: float,
                     other_diameter: float = np.inf) -> NDArray[np.float64] | float:
        """Total adhesion of a sphere to a plate: rough van der Waals + capillary + electrostatic [N].

        Parameters
        ----------
        radius : float or ndarray
            Sphere radius [m].
        distance : float or ndarray
            Separation [m] (> 0).
        hamaker : float
            Hamaker constant of this interface [J] (e.g. ``self.hamaker_bp``).
        other_diameter : float
            Diameter of the other body for (3.4) [m]; ``inf`` = a wall.

        Returns
        -------
        float or ndarray
            ``F_vdw (3.1)-(3.2) + F_cap (3.3) + F_elec (3.4)`` [N], paper 1.
        """
        f = np.asarray(van_der_waals_rough(hamaker, radius, distance, roughness=self.roughness))
        f = f + capillary_sphere_plane(self.surface_tension, radius, distance,
                                       film_thickness=self.film_thickness, meniscus_radius=self.meniscus)
        d = reduced_diameter(2.0 * np.asarray(radius, dtype=float), other_diameter)
        f = f + electrostatic_sphere(d, self.field, relative_permittivity=self.relative_permittivity)
        return _out(np.asarray(f))
