"""nanoctl: neural-network control of nonlinear systems for micro/nano robotics.

The five papers of Q. Yang's dissertation as a library. The public API (``docs/api.md``):

- :func:`simulate` closes the loop of a :class:`Plant` with a controller (a package controller, a
  python-control ``StateSpace``, a static gain or a Python callable) and returns a :class:`Trajectory`;
- :func:`make_plant` / :func:`make_controller` build the plants and controllers ``nanoctl list`` names;
- :func:`kernel` compiles a plant's dynamics (or any step function) with numba, :func:`pure` gives the
  same source uncompiled;
- :class:`Controller` is the protocol a controller follows; :class:`LinearFeedback` the linear baseline;
- the errors :class:`NanoctlError`, :class:`ConfigError`, :class:`InputError`, :class:`DivergenceError`.

Subpackages: plants with their physics (``plants``, ``physics``), integrators and ZOH (``numerics``), the
two-layer approximator (``nn``), controllers and observers (``control``, ``observers``), AFM drift
measurement (``drift``), the closed-loop simulator (``sim``), the experiments that reproduce the papers
(``experiments``) and the ``nanoctl`` command (``cli``). Names are imported on first use.
"""

from nanoctl._lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    "simulate": "nanoctl.sim.simulate",
    "Plant": "nanoctl.plants.base",
    "Trajectory": "nanoctl.sim.trajectory",
    "kernel": "nanoctl._jit",
    "pure": "nanoctl._jit",
    "make_plant": "nanoctl._catalog",
    "make_controller": "nanoctl._catalog",
    "Controller": "nanoctl.control.protocol",
    "LinearFeedback": "nanoctl.control.protocol",
    "NanoctlError": "nanoctl.errors",
    "ConfigError": "nanoctl.errors",
    "InputError": "nanoctl.errors",
    "DivergenceError": "nanoctl.errors",
}

_names, __getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = ["__version__", *_names]


def __dir__() -> list[str]:
    return sorted(__all__)


import nanoctl.envs  # noqa: E402, F401  (registers the Gymnasium ids nanoctl/...-v0)
