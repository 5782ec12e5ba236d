"""The four pick-up controllers of paper 1 behind one compiled step, and their adapter for ``nanoctl.simulate``.

:func:`pickup_step` switches between the PD, the robust saturated controller, the adaptive critic (with or
without the high-gain observer) and our adaptive NN by the controller's id (``CONTROLLER_IDS``); all four read
one record type, :class:`~nanoctl.control.pickup_gains.PickupGains`. The pick-up experiment's loop
(:mod:`nanoctl.experiments.pickup`) calls it, and so does :func:`pickup_closed_loop_step`, the step of the
package-wide signature ``step(c, s, t, y, r, v, sig)`` (:mod:`nanoctl.control.protocol`), through which
:class:`PickupController` closes the loop in :func:`nanoctl.simulate`: ``nanoctl.make_controller("pickup:critic")``.

The controllers compute ``v`` [m/s^2]; the plant's input is ``u = [F_ext, w_p, w_b]`` [N] with
``F_ext = m_p v`` (Eq. (5.13), paper 1) and the force noise inputs left at zero (give them to ``simulate`` as
``disturbance`` with ``dist_mode=1``). The reference is the plant's ``D_0`` (the gap of (5.5), paper 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from nanoctl._jit import kernel
from nanoctl.control import pickup_adaptive, pickup_critic, pickup_pd, pickup_robust
from nanoctl.control.pickup_adaptive import step_k as adaptive_step
from nanoctl.control.pickup_critic import step_k as critic_step
from nanoctl.control.pickup_gains import PickupGains
from nanoctl.control.pickup_pd import step_k as pd_step
from nanoctl.control.pickup_robust import step_k as robust_step
from nanoctl.errors import ConfigError

__all__ = ["CONTROLLER_IDS", "MODULES", "SIGNALS", "pickup_step", "PickupStepParams", "pickup_closed_loop_step",
           "PickupController"]

CONTROLLER_IDS = {"pd": 0, "robust": 1, "critic": 2, "critic_hgo": 2, "adaptive": 3}
#: the module of each controller (its ``init(config, rng)`` and ``step``)
MODULES = {"pd": pickup_pd, "robust": pickup_robust, "critic": pickup_critic, "critic_hgo": pickup_critic,
           "adaptive": pickup_adaptive}
#: the four diagnostic signals of each controller (their meaning differs per controller)
SIGNALS = {"pd": ("r", "e", "aux1", "aux2"), "robust": ("r", "e_u", "v1", "F_hat"),
           "critic": ("r", "F_hat", "R", "norm_w1"), "critic_hgo": ("r", "F_hat", "R", "norm_w1"),
           "adaptive": ("r", "F_hat", "e_u", "norm_w")}
_UNITS = {"r": "m/s", "e": "m", "aux1": "-", "aux2": "-", "e_u": "m/s", "v1": "m/s^2", "F_hat": "m/s^2", "R": "-",
          "norm_w1": "-", "norm_w": "-"}


@kernel(inline=True)  # merged into its loop: no separately optimised copy of all four controllers (cold start)
def pickup_step(kind, c, s, y, D0):
    """``(s_new, v, sig)`` of controller ``kind`` (``CONTROLLER_IDS``) with gains ``c`` at the reference gap D0."""
    if kind == 0:
        return pd_step(c, s, y, D0)
    if kind == 1:
        return robust_step(c, s, y, D0)
    if kind == 2:
        return critic_step(c, s, y, D0)
    return adaptive_step(c, s, y, D0)


class PickupStepParams(NamedTuple):
    """Parameters of :func:`pickup_closed_loop_step`."""

    kind: int  # CONTROLLER_IDS
    gains: PickupGains
    D0: float  # [m] the reference gap, the plant's D_0


@kernel(inline=True)
def pickup_closed_loop_step(c, s, t, y, r, v, sig):
    """One pick-up controller step in the package-wide signature; ``v = [m_p v, 0, 0]`` [N]."""
    s_new, a, sg = pickup_step(c.kind, c.gains, s, y, c.D0)
    for i in range(s.shape[0]):
        s[i] = s_new[i]
    v[0] = c.gains.head.m_p * a  # Eq. (5.13), paper 1: F_ext = m_p v
    for i in range(1, v.shape[0]):
        v[i] = 0.0  # the force noise inputs w_p, w_b: the simulator's disturbance (dist_mode = 1)
    for i in range(4):
        sig[i] = sg[i]
    return np.isfinite(a)


@dataclass(frozen=True, slots=True, kw_only=True)
class PickupController:
    """A pick-up controller of paper 1 for :func:`nanoctl.simulate` (``nanoctl.make_controller("pickup:NAME")``).

    ``name`` one of ``CONTROLLER_IDS``; ``config`` its ``PDConfig`` / ``RobustConfig`` / ``CriticConfig`` /
    ``AdaptiveConfig``. The sample time of ``simulate`` must be the configuration's ``sample_time``.
    """

    name: str
    config: Any

    def closed_loop_step(self, plant, dt, rng):
        """The compiled step, the named gains and the initial state (random input weights drawn from ``rng``)."""
        from nanoctl.control.protocol import CompiledStep

        if self.name not in CONTROLLER_IDS:
            raise ConfigError(f"PickupController: unknown controller {self.name!r}; one of {sorted(CONTROLLER_IDS)}.")
        if plant.name != "pickup" or plant.n_inputs != 3:
            raise ConfigError(f"PickupController: the pick-up controllers drive the pick-up plant "
                              f"(nanoctl.make_plant('pickup')), got plant '{plant.name}'.")
        if not np.isclose(self.config.sample_time, dt, rtol=1e-12, atol=0.0):
            raise ConfigError(f"simulate: the pick-up controller is set for dt = {self.config.sample_time} s, the "
                              f"run for dt = {dt} s; make them equal.")
        module = MODULES[self.name]
        names = SIGNALS[self.name]
        return CompiledStep(step=pickup_closed_loop_step,
                            params=PickupStepParams(kind=CONTROLLER_IDS[self.name], gains=self.config.gains(),
                                                    D0=float(plant.params.D0)),
                            state=np.ascontiguousarray(module.init(self.config, rng).as_array(), dtype=float),
                            signal_names=names, signal_units=tuple(_UNITS[n] for n in names), u_max=None)
