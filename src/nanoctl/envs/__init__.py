"""Gymnasium environments of the papers' plants, registered when ``nanoctl`` is imported.

``gymnasium.make(id)`` with:

- ``nanoctl/PendulumSwingUp-v0``: the paper-5 pendulum swing-up (:class:`~nanoctl.envs.pendulum.PendulumSwingUpEnv`);
- ``nanoctl/TwoLinkArm-v0``: the paper-5 two-link arm (:class:`~nanoctl.envs.two_link.TwoLinkArmEnv`);
- ``nanoctl/MicrospherePickup-v0``: the paper-1 pick-up (:class:`~nanoctl.envs.pickup.MicrospherePickupEnv`);
- ``nanoctl/AFMPushing-v0``: AFM nanoparticle pushing, paper-3 plant, paper-4 task
  (:class:`~nanoctl.envs.pushing.AFMPushingEnv`).

Each environment takes the experiment's configuration (``config={dotted key: value}``, ``quick=True``
for the experiment's shortened set-up) and uses that experiment's plant, noise, bound and cost: the
return of an episode is minus the experiment's undiscounted cost. Actions are normalised to
``[-1, 1]``; observations are float32 in the units each class documents; ``render_mode="rgb_array"``.
The classes are imported only when an environment is made (the entry points are strings).
"""

from __future__ import annotations

__all__ = ["ENV_IDS", "register_envs"]

#: id -> entry point
ENV_IDS = {
    "nanoctl/PendulumSwingUp-v0": "nanoctl.envs.pendulum:PendulumSwingUpEnv",
    "nanoctl/TwoLinkArm-v0": "nanoctl.envs.two_link:TwoLinkArmEnv",
    "nanoctl/MicrospherePickup-v0": "nanoctl.envs.pickup:MicrospherePickupEnv",
    "nanoctl/AFMPushing-v0": "nanoctl.envs.pushing:AFMPushingEnv",
}


def register_envs() -> None:
    """Register every id of :data:`ENV_IDS` with Gymnasium (idempotent; nothing when it is not installed)."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # gymnasium is a dependency; a trimmed install simply has no environments
        return
    for env_id, entry in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry, disable_env_checker=False)


register_envs()
