"""Plants: frozen parameter objects plus dynamics kernels ``dynamics(t, x, u, p)``.

Public names are re-exported lazily (importing this package does not import every module):
- ``base``: Plant
- ``pendulum``: PendulumParams, pendulum_dynamics, make_pendulum
- ``two_link``: TwoLinkParams, two_link_dynamics, make_two_link
- ``pickup``: PickupParams, PickupPlant, make_pickup
- ``piezo_stage``: PiezoStageParams, stage_dynamics
- ``substrate``: Substrate
- ``pushing``: PushingParams, make_pushing_params, make_pushing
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
