"""The plant record: frozen parameters, a dynamics kernel, state and input names with units.

A :class:`Plant` composes nothing else: integrators, saturation, noise and
disturbances are separate pieces (STYLE.md, Sec. 2). ``dynamics`` is a numba
kernel ``dynamics(t, x, u, p) -> dx/dt`` where ``p = params.as_array()``.

A plant may also register an in-place form ``dynamics_into(t, x, u, p, dx)`` of
the same equations (``dx`` must not alias ``x``) with :func:`register_in_place`;
the compiled loops look it up with :func:`in_place_form` to avoid allocating
each RK4 stage. The allocating form stays the package-wide interface.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["Plant", "PlantParams", "register_in_place", "in_place_form"]

_IN_PLACE: dict[Any, Any] = {}


def register_in_place(dynamics: Any, dynamics_into: Any) -> None:
    """Record ``dynamics_into(t, x, u, p, dx)`` as the in-place form of the kernel ``dynamics``."""
    _IN_PLACE[dynamics] = dynamics_into


def in_place_form(dynamics: Any) -> Any:
    """The registered in-place form of ``dynamics``, or None."""
    return _IN_PLACE.get(dynamics)


class PlantParams(Protocol):
    """Frozen parameter object of a plant."""

    def as_array(self) -> Any:
        """The parameters ``p`` the kernels read: a float vector in the order the dynamics expects, or (the
        package's plants) a ``NamedTuple`` of floats read by name (``p.m``; ``np.asarray(p)`` is the vector)."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class Plant:
    """A continuous-time plant ``dx/dt = f(t, x, u, p)``."""

    name: str
    params: Any
    dynamics: Any  # kernel (t, x, u, p) -> dx/dt
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    # typical magnitudes of the states and inputs (the finite-difference steps of `linearize` scale with them)
    state_scale: tuple[float, ...] | None = None
    input_scale: tuple[float, ...] | None = None
    # the plant's events: a function (t, X, U, params) -> {name: value} that nanoctl.simulate applies to each
    # run (pick-up: contact, capture, loss, damage); None when the plant declares none
    events: Any = None

    def __post_init__(self) -> None:
        from nanoctl.errors import ConfigError

        if len(self.state_names) != len(self.state_units) or len(self.input_names) != len(self.input_units):
            raise ConfigError(f"Plant {self.name}: names and units must have equal lengths.")
        for nm, sc, n in (("state_scale", self.state_scale, len(self.state_names)),
                          ("input_scale", self.input_scale, len(self.input_names))):
            if sc is not None and (len(sc) != n or not all(v > 0 for v in sc)):
                raise ConfigError(f"Plant {self.name}: `{nm}` must hold {n} values > 0, got {sc}.")
        if not hasattr(self.params, "as_array"):
            raise ConfigError(f"Plant {self.name}: `params` must have an as_array() method (the kernel parameters), "
                              f"got {type(self.params).__name__}.")

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    def rhs(self, t: float, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Evaluate ``f(t, x, u, p)`` (convenience for Python callers, e.g. ``solve_ivp``)."""
        return self.dynamics(float(t), np.asarray(x, float), np.asarray(u, float), self.params.as_array())

    def linearize(self, x: NDArray[np.float64], u: NDArray[np.float64], *, t: float = 0.0):
        """The continuous linearisation ``d(dx)/dt = A dx + B du`` at ``(x, u)`` as a ``control.StateSpace``.

        ``A = df/dx``, ``B = df/du`` by central differences of :meth:`rhs` with the step
        ``h_i = eps^(1/3) max(|z_i|, scale_i)`` (error O(h^2); ``scale`` = ``state_scale`` / ``input_scale``,
        1 by default); ``C = I`` (the state is measured), ``D = 0``. Discretise with
        ``control.sample_system(sys, dt, "zoh")``.
        """
        import control

        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float).reshape(-1)
        n, m = self.n_states, self.n_inputs
        if x.shape != (n,) or u.shape != (m,):
            from nanoctl.errors import ConfigError

            raise ConfigError(f"Plant {self.name}: linearize needs x of shape ({n},) and u of shape ({m},), got "
                              f"{x.shape} and {u.shape}.")
        A = _jacobian(lambda z: self.rhs(t, z, u), x, self.state_scale)
        B = _jacobian(lambda w: self.rhs(t, x, w), u, self.input_scale)
        return control.ss(A, B, np.eye(n), np.zeros((n, m)), inputs=list(self.input_names),
                          outputs=list(self.state_names), states=list(self.state_names), name=f"{self.name}_lin")

    def to_nlsys(self):
        """The plant as a python-control ``NonlinearIOSystem`` (continuous; outputs = states)."""
        import control

        p = self.params.as_array()
        dyn = self.dynamics

        def updfcn(t, x, u, params):
            return dyn(float(t), np.asarray(x, float), np.atleast_1d(np.asarray(u, float)), p)

        return control.nlsys(updfcn, None, inputs=list(self.input_names), outputs=list(self.state_names),
                             states=list(self.state_names), name=self.name)


def _jacobian(f, z: NDArray[np.float64], scale) -> NDArray[np.float64]:
    """Central-difference Jacobian of ``f`` at ``z`` (columns: d f / d z_j)."""
    f0 = np.asarray(f(z), dtype=float)
    J = np.empty((f0.shape[0], z.shape[0]))
    sc = np.ones(z.shape[0]) if scale is None else np.asarray(scale, dtype=float)
    for j in range(z.shape[0]):
        h = np.finfo(float).eps ** (1.0 / 3.0) * max(abs(z[j]), sc[j])
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (np.asarray(f(zp), float) - np.asarray(f(zm), float)) / (zp[j] - zm[j])
    return J
