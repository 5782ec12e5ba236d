"""``make_plant`` and ``make_controller``: the plants and controllers of ``nanoctl list`` by name.

Names are those ``nanoctl list`` prints: a plant by its own name (``"pendulum"``, ``"two_link"``,
``"pickup"``, ``"afm_pushing"``) or as ``experiment:plant``; a controller as ``experiment:controller``
(``"pendulum:lqr"``). Plant keywords are the fields of the plant's parameter class; controller keywords
are keys of the experiment's configuration (``dt``, ``torque_bound``, ``state_feedback`` ...), validated
as ``nanoctl reproduce --set`` would.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from nanoctl.errors import ConfigError

__all__ = ["make_plant", "make_controller", "OutputFeedback", "PLANT_NAMES", "CONTROLLER_NAMES"]

PLANT_NAMES = ("pendulum", "two_link", "pickup", "afm_pushing")
_PLANT_OF_EXPERIMENT = {"pendulum": "pendulum", "two_link": "two_link", "pickup": "pickup", "pushing": "afm_pushing",
                        "pushing_rl": "afm_pushing"}
CONTROLLER_NAMES = (
    "pendulum:state_feedback_tracking", "pendulum:output_feedback_tracking", "pendulum:state_feedback_as_printed",
    "pendulum:output_feedback_as_printed", "pendulum:lqr", "pendulum:zero_control",
    "two_link:state_feedback_tracking", "two_link:output_feedback_tracking", "two_link:state_feedback_as_printed",
    "two_link:output_feedback_as_printed", "two_link:pd_gravity", "two_link:lqr",
    "pickup:pd", "pickup:robust", "pickup:critic", "pickup:critic_hgo", "pickup:adaptive",
)
#: the experiments' working designs (model-learning critics) that run in their own compiled loop
_OWN_LOOP = {"pendulum:state_feedback", "pendulum:output_feedback", "two_link:state_feedback",
             "two_link:output_feedback"}


@dataclass(frozen=True, slots=True)
class OutputFeedback:
    """An adaptive critic with its NN observer; ``nanoctl.simulate`` passes ``observer`` on."""

    controller: Any
    observer: Any


def _params(cls, name: str, params: dict[str, Any], factory=None):
    fields = {f.name for f in dataclasses.fields(cls)} if factory is None else None
    if fields is not None:
        bad = sorted(set(params) - fields)
        if bad:
            raise ConfigError(f"make_plant('{name}'): unknown parameter(s) {bad}; allowed: {sorted(fields)}.")
    try:
        return (factory or cls)(**params)
    except TypeError as exc:
        raise ConfigError(f"make_plant('{name}'): {exc}.") from None
    except ValueError as exc:
        raise ConfigError(f"make_plant('{name}'): {exc}") from None


def make_plant(name: str, **params: Any):
    """The plant ``name`` (as ``nanoctl list`` shows it) as a :class:`nanoctl.Plant`.

    >>> make_plant("pendulum", m=0.5).params.m
    0.5
    """
    base = name.split(":", 1)
    if len(base) == 2:
        exp, plant = base
        if _PLANT_OF_EXPERIMENT.get(exp) != plant:
            raise ConfigError(f"make_plant: no plant '{name}'; one of {sorted(PLANT_NAMES)} or "
                              f"{sorted(f'{e}:{p}' for e, p in _PLANT_OF_EXPERIMENT.items())}.")
        name = plant
    if name == "pendulum":
        from nanoctl.plants.pendulum import PendulumParams, make_pendulum

        return make_pendulum(_params(PendulumParams, name, params))
    if name == "two_link":
        from nanoctl.plants.two_link import TwoLinkParams, make_two_link

        return make_two_link(_params(TwoLinkParams, name, params))
    if name == "pickup":
        from nanoctl.plants.pickup import PickupParams, make_pickup

        return make_pickup(_params(PickupParams, name, params))
    if name == "afm_pushing":
        from nanoctl.plants.pushing import make_pushing, make_pushing_params

        return make_pushing(_params(None, name, params, factory=make_pushing_params))
    raise ConfigError(f"make_plant: unknown plant '{name}'; one of {list(PLANT_NAMES)}.")


def make_controller(name: str, **settings: Any):
    """The controller ``experiment:name`` of ``nanoctl list``, configured as in that experiment.

    ``settings`` override the experiment's configuration keys (e.g. ``dt=0.02``, ``torque_bound=3.0``).
    The result closes the loop through :func:`nanoctl.simulate` on the experiment's plant.
    """
    from nanoctl.config import validate

    if ":" not in name:
        raise ConfigError(f"make_controller: name must be 'experiment:controller' as `nanoctl list` prints it, "
                          f"got '{name}'; one of {list(CONTROLLER_NAMES)}.")
    exp, ctrl = name.split(":", 1)
    if name in _OWN_LOOP:
        raise ConfigError(f"make_controller: '{name}' is the experiment's working design, the model-learning "
                          f"critic, which runs in its own compiled loop (`nanoctl reproduce {exp}`), not through "
                          f"nanoctl.simulate; paper 5's adaptive critic closes the loop as '{name}_tracking' "
                          f"(the previous working variant) or '{exp}:{ctrl}_as_printed'.")
    if name not in CONTROLLER_NAMES:
        if exp in ("pushing", "pushing_rl", "drift") or ctrl.startswith("optimum"):
            raise ConfigError(f"make_controller: '{name}' runs only inside its experiment (`nanoctl reproduce "
                              f"{exp}` / `nanoctl simulate`), not through nanoctl.simulate; closable by name: "
                              f"{list(CONTROLLER_NAMES)}.")
        raise ConfigError(f"make_controller: unknown controller '{name}'; one of {list(CONTROLLER_NAMES)}.")
    if exp == "pickup":
        from nanoctl.control.pickup_step import PickupController
        from nanoctl.experiments import pickup

        return PickupController(name=ctrl, config=pickup.controller_config(validate(pickup.Config, settings), ctrl))
    from nanoctl.control.protocol import LinearFeedback
    from nanoctl.experiments import _paper5

    if exp == "pendulum":
        from nanoctl.experiments import pendulum as mod
    else:
        from nanoctl.experiments import two_link as mod
    cfg = validate(mod.Config, settings)
    m = 1 if exp == "pendulum" else 2
    if exp == "pendulum":
        u_max = np.array([cfg.torque_bound if cfg.torque_bound > 0 else np.inf])
    else:
        u_max = np.full(2, cfg.torque_bound)
    wrap = exp == "pendulum"
    if ctrl == "lqr":
        ff = None
        if exp == "two_link":
            from nanoctl.plants.two_link import two_link_gravity_of_state as ff
        return LinearFeedback(K=mod.lqr_gain_of(cfg), u_max=u_max, wrap=wrap, u_ff=ff)
    if ctrl == "zero_control":
        return LinearFeedback(K=np.zeros((1, 2)), u_max=u_max, wrap=True)
    if ctrl == "pd_gravity":
        from nanoctl.control.linear import pd_gain
        from nanoctl.plants.two_link import two_link_gravity_of_state

        return LinearFeedback(K=pd_gain(cfg.pd_kp, cfg.pd_kd, 2), u_max=u_max, u_ff=two_link_gravity_of_state)
    printed = ctrl.endswith("as_printed")
    crit = cfg.state_feedback_as_printed if printed else cfg.state_feedback
    ac = _paper5.critic_config(crit, m=m, dt=cfg.dt, u_max=u_max, wrap=wrap)
    if ctrl.startswith("output_feedback"):
        obs = cfg.observer_as_printed if printed else cfg.observer
        return OutputFeedback(ac, _paper5.observer_config(obs, m=m, dt=cfg.dt, wrap=wrap))
    return ac
