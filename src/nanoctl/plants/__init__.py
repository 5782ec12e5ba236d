"""Plants: frozen parameter objects plus dynamics kernels ``dynamics(t, x, u, p)``, each with a ``Plant`` record.

The names below are re-exported lazily, so importing this package does not import every plant module;
``nanoctl.make_plant(name)`` builds a plant record by the name ``nanoctl list`` shows.
"""

from nanoctl._lazy import lazy_exports

_EXPORTS = {
    "Plant": "nanoctl.plants.base",
    "PendulumParams": "nanoctl.plants.pendulum",
    "pendulum_dynamics": "nanoctl.plants.pendulum",
    "make_pendulum": "nanoctl.plants.pendulum",
    "TwoLinkParams": "nanoctl.plants.two_link",
    "two_link_dynamics": "nanoctl.plants.two_link",
    "make_two_link": "nanoctl.plants.two_link",
    "PickupParams": "nanoctl.plants.pickup",
    "PickupPlant": "nanoctl.plants.pickup",
    "PiezoStageParams": "nanoctl.plants.piezo_stage",
    "stage_dynamics": "nanoctl.plants.piezo_stage",
    "Substrate": "nanoctl.plants.substrate",
    "make_pickup": "nanoctl.plants.pickup",
    "make_pushing": "nanoctl.plants.pushing",
    "PushingParams": "nanoctl.plants.pushing",
    "make_pushing_params": "nanoctl.plants.pushing",
}

__all__, __getattr__ = lazy_exports(__name__, _EXPORTS)
