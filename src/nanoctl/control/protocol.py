"""The controller protocol of :func:`nanoctl.simulate` and the adapters for outside controllers.

A controller closes the loop through one method::

    controller.closed_loop_step(plant, dt, rng) -> CompiledStep

which returns its compiled step kernel of the package-wide signature ``step(c, s, t, y, r, v, sig) -> ok``
(see :mod:`nanoctl.control.linear`), its parameters ``c`` (a NamedTuple read by name in compiled code),
its initial state ``s``, the names and units of the signals it records, its actuator bound and an optional
feed-forward kernel ``u_ff(x, p)``. The simulator composes them with the plant (STYLE.md, Sec. 3).

Adapters turn what a control engineer already has into a controller:

- :class:`LinearFeedback`: ``u = sat(u_ff(x) - K e)``, the baselines of the experiments;
- :class:`StateSpaceController`: a python-control ``StateSpace`` (or ``TransferFunction``), discrete at the
  sample time, or continuous and discretised by zero-order hold, a static gain included; it acts on
  ``e = y - r`` (so an LQR gain is the static gain ``-K``);
- :class:`CallableController`: a plain Python function ``u = f(t, y)`` (``f(t, y, r)`` when a reference is
  given). It runs uncompiled, in a Python loop (see ``docs/api.md`` for how much slower).

:func:`as_controller` picks the adapter and raises :class:`~nanoctl.errors.ConfigError` for anything else.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from nanoctl.control.linear import LinearFeedbackParams, LTIParams, linear_feedback_step, lti_step
from nanoctl.errors import ConfigError

__all__ = ["Controller", "CompiledStep", "LinearFeedback", "StateSpaceController", "CallableController",
           "as_controller"]


class CompiledStep(NamedTuple):
    """What a controller gives the compiled simulator."""

    step: Any  # kernel step(c, s, t, y, r, v, sig) -> bool
    params: Any  # c, a NamedTuple of floats and arrays
    state: NDArray[np.float64]  # s, initial state (the simulator works on a copy)
    signal_names: tuple[str, ...] = ()
    signal_units: tuple[str, ...] = ()
    u_max: NDArray[np.float64] | None = None  # symmetric actuator bound per input (None: none)
    u_ff: Any = None  # kernel (x, p) -> u added before the bound, or None


@runtime_checkable
class Controller(Protocol):
    """Anything :func:`nanoctl.simulate` can close the loop with."""

    def closed_loop_step(self, plant: Any, dt: float, rng: np.random.Generator) -> CompiledStep:
        """The compiled step, parameters and initial state for ``plant`` at sample time ``dt`` [s]."""
        ...


def _bound(u_max, m: int) -> NDArray[np.float64]:
    if u_max is None:
        return np.full(m, np.inf)
    b = np.broadcast_to(np.asarray(u_max, dtype=float), (m,)).copy()
    if np.any(~(b > 0)):
        raise ConfigError(f"u_max must be > 0 per input (inf for no bound), got {u_max}.")
    return b


@dataclass(frozen=True, slots=True, kw_only=True)
class LinearFeedback:
    """``u = sat(u_ff(x) - K (x - r))``, the first m position errors wrapped to [-pi, pi) when ``wrap``."""

    K: Any  # (m, n) gain
    u_max: Any = None  # [input units], scalar or per input; None = no bound
    wrap: bool = False
    u_ff: Any = None  # kernel (x, p) -> u (e.g. gravity compensation), or None

    def closed_loop_step(self, plant, dt, rng) -> CompiledStep:
        """Compiled :func:`nanoctl.control.linear.linear_feedback_step`."""
        K = np.atleast_2d(np.asarray(self.K, dtype=float))
        if K.shape != (plant.n_inputs, plant.n_states):
            raise ConfigError(f"LinearFeedback: K must have shape ({plant.n_inputs}, {plant.n_states}) for plant "
                              f"'{plant.name}', got {K.shape}.")
        return CompiledStep(step=linear_feedback_step, params=LinearFeedbackParams(K=np.ascontiguousarray(K),
                            wrap=bool(self.wrap)), state=np.zeros(0), u_max=_bound(self.u_max, K.shape[0]),
                            u_ff=self.u_ff)


@dataclass(frozen=True, slots=True)
class StateSpaceController:
    """A python-control ``StateSpace`` (or anything ``control.ss`` accepts) acting on ``e = y - r``."""

    sys: Any
    u_max: Any = None

    def discrete(self, dt: float):
        """The system as a discrete ``StateSpace`` at ``dt`` (ZOH when it is continuous)."""
        import control

        try:
            if isinstance(self.sys, np.ndarray):
                sys = control.ss([], [], [], np.atleast_2d(np.asarray(self.sys, dtype=float)))  # a static gain
            else:
                sys = control.ss(self.sys)
        except Exception as exc:  # python-control raises several types for unconvertible input
            raise ConfigError(f"StateSpaceController: cannot convert {type(self.sys).__name__} to a StateSpace "
                              f"({exc}).") from exc
        if sys.dt is None or sys.dt == 0:
            if sys.nstates == 0:  # a static gain is the same at every sample time
                return control.ss([], [], [], sys.D, dt)
            return control.sample_system(sys, dt, method="zoh")  # zero-order hold, as the plant sees u
        if sys.dt is True or np.isclose(float(sys.dt), dt, rtol=1e-12, atol=0.0):
            return sys
        raise ConfigError(f"StateSpaceController: the system is discrete at dt = {sys.dt} s, the simulation "
                          f"runs at dt = {dt} s; give it at the simulation's sample time or continuous.")

    def closed_loop_step(self, plant, dt, rng) -> CompiledStep:
        """Compiled :func:`nanoctl.control.linear.lti_step` of the discrete system."""
        d = self.discrete(dt)
        A, B, C, D = (np.ascontiguousarray(np.asarray(M, dtype=float)) for M in (d.A, d.B, d.C, d.D))
        nc = A.shape[0]
        A, B, C = A.reshape(nc, nc), B.reshape(nc, D.shape[1]), C.reshape(D.shape[0], nc)
        if D.shape != (plant.n_inputs, plant.n_states):
            raise ConfigError(f"StateSpaceController: the controller has {D.shape[1]} inputs and {D.shape[0]} "
                              f"outputs; plant '{plant.name}' gives {plant.n_states} measurements (its state) "
                              f"and takes {plant.n_inputs} inputs.")
        return CompiledStep(step=lti_step, params=LTIParams(A=A, B=B, C=C, D=D), state=np.zeros(nc),
                            u_max=_bound(self.u_max, D.shape[0]))


@dataclass(frozen=True, slots=True)
class CallableController:
    """A plain Python function ``u = f(t, y)`` (``f(t, y, r)`` with a reference); runs uncompiled."""

    fn: Callable[..., Any]
    u_max: Any = None
    python_only: bool = field(default=True, init=False)


def as_controller(obj: Any) -> Any:
    """The controller for ``obj``: itself if it follows :class:`Controller`, else the matching adapter."""
    if isinstance(obj, (Controller, CallableController)):
        return obj
    try:
        import control
    except ImportError:  # pragma: no cover - python-control is a dependency
        control = None
    if control is not None and isinstance(obj, (control.StateSpace, control.TransferFunction)):
        return StateSpaceController(obj)
    if isinstance(obj, np.ndarray) and obj.ndim == 2:
        return StateSpaceController(obj)  # a static gain matrix
    if callable(obj) and not isinstance(obj, type):
        return CallableController(obj)
    raise ConfigError(
        f"simulate: a controller must be a nanoctl controller (with closed_loop_step, e.g. from "
        f"nanoctl.make_controller), a python-control StateSpace/TransferFunction, a static gain matrix or a "
        f"callable u = f(t, y); got {type(obj).__name__}.")
