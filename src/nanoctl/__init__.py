"""nanoctl: neural-network control of nonlinear systems for micro/nano robotics.

The five papers of Q. Yang's dissertation (``../shared/seed/dissertation.txt``)
as a library: plants with their physics (``plants``, ``physics``), the
two-layer approximator (``nn``), controllers and observers with explicit state
(``control``, ``observers``), AFM drift measurement (``drift``), the
closed-loop simulator and costs (``sim``), and experiments that reproduce the
papers' results (``experiments``), driven by the ``nanoctl`` command (``cli``).
"""

__version__ = "0.1.0"

__all__ = ["__version__"]

import nanoctl.envs  # noqa: E402, F401  (registers the Gymnasium ids nanoctl/...-v0)
