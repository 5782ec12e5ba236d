"""``nanoctl.simulate``: close the loop of any plant with any controller and return a :class:`Trajectory`.

One entry point over the controllers of the package and the adapters of :mod:`nanoctl.control.protocol`:

- the adaptive critic of paper 5 (:class:`~nanoctl.control.adaptive_critic.AdaptiveCriticConfig`, with the
  NN observer as ``observer``) runs in its compiled loop :mod:`nanoctl.sim.affine_loop`;
- every controller with ``closed_loop_step`` (the linear baselines, python-control systems) runs in the
  generic compiled loop :func:`nanoctl.sim.closed_loop.run_closed_loop`;
- a plain callable ``u = f(t, y)`` runs in a Python loop around the compiled plant step.

The measurement is the state, ``y = x``; ``reference`` (n_steps, n_states) is subtracted by the linear
controllers (``e = y - r``) and passed to a callable as its third argument.
"""

from __future__ import annotations


import numpy as np

from nanoctl.errors import ConfigError

__all__ = ["simulate"]


def _disturbance(disturbance, rng, n_steps: int, m: int, dt: float) -> np.ndarray:
    if disturbance is None:
        return np.zeros((n_steps, m))
    if hasattr(disturbance, "sample"):
        return np.asarray(disturbance.sample(rng, n_steps, m, dt), dtype=float).reshape(n_steps, m)
    d = np.asarray(disturbance, dtype=float)
    if d.size != n_steps * m:
        raise ConfigError(f"simulate: `disturbance` must be a noise object or an array of shape ({n_steps}, {m}), "
                          f"got shape {d.shape}.")
    return np.ascontiguousarray(d.reshape(n_steps, m))


def simulate(plant, controller, *, x0, n_steps: int, dt: float, rng: np.random.Generator | None = None,
             disturbance=None, observer=None, substeps: int = 1, reference=None, dist_mode: int = 0,
             x_bound: float = 1e6, compiled: bool = True):
    """Run ``n_steps`` samples of ``plant`` under ``controller`` (zero-order hold, RK4 substeps).

    Parameters
    ----------
    plant : nanoctl.Plant
        ``dx/dt = plant.dynamics(t, x, u, p)``; e.g. ``nanoctl.make_plant("pendulum")``.
    controller : controller, python-control system, gain matrix or callable
        A package controller (``nanoctl.make_controller``), an
        :class:`~nanoctl.control.adaptive_critic.AdaptiveCriticConfig`, a ``control.StateSpace`` /
        ``TransferFunction`` (discrete at ``dt``, or continuous: ZOH), a static gain matrix (acting on
        ``e = y - r``), or a Python callable ``u = f(t, y)``.
    x0 : array, shape (n_states,)
        Initial state.
    n_steps : int
        Number of samples.
    dt : float
        Sample time [s].
    rng : numpy.random.Generator, optional
        Draws the controller's fixed random weights and the disturbance when it is a noise object.
    disturbance : noise object with ``sample`` or array (n_steps, n_inputs), optional
        Added to the last ``n_inputs`` states after each sample (``dist_mode = 0``, Eq. (1), paper 5) or to
        the input (``dist_mode = 1``).
    observer : nanoctl.observers.nn_observer.NNObserverConfig, optional
        Output feedback for the adaptive critic.
    substeps : int
        RK4 steps per sample.
    reference : array (n_steps, n_states), optional
        Set point per sample (the adaptive critic takes its own layout, (n_steps, 4m)).
    x_bound : float
        A state beyond this magnitude stops the run (``status = "diverged"``).
    compiled : bool
        False runs the same source uncompiled (the reference the tests compare against).

    Returns
    -------
    Trajectory
        ``t`` (n,), signals ``x`` (n, n_states) and ``u`` (n, n_inputs), the controller's own signals,
        ``status``, ``message`` and ``events``: what the plant declares (``Plant.events``), e.g. the
        contact, capture, loss and damage times of the pick-up.
    """
    from nanoctl.control.adaptive_critic import AdaptiveCriticConfig
    from nanoctl.control.protocol import CallableController, as_controller
    from nanoctl.plants.base import in_place_form
    from nanoctl.sim.closed_loop import run_closed_loop
    from nanoctl.sim.trajectory import Trajectory

    if not (isinstance(n_steps, (int, np.integer)) and n_steps >= 1):
        raise ConfigError(f"simulate: `n_steps` must be an integer >= 1, got {n_steps!r}.")
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"simulate: `dt` must be > 0 s, got {dt}.")
    if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ConfigError(f"simulate: `substeps` must be an integer >= 1, got {substeps!r}.")
    if dist_mode not in (0, 1):
        raise ConfigError(f"simulate: `dist_mode` must be 0 (states) or 1 (input), got {dist_mode!r}.")
    for attr in ("dynamics", "params", "n_states", "n_inputs"):
        if not hasattr(plant, attr):
            raise ConfigError(f"simulate: `plant` must be a nanoctl.Plant (e.g. nanoctl.make_plant('pendulum')), "
                              f"got {type(plant).__name__} without `{attr}`.")
    rng = np.random.default_rng() if rng is None else rng
    nx, m = plant.n_states, plant.n_inputs
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (nx,):
        raise ConfigError(f"simulate: `x0` must have shape ({nx},) for plant '{plant.name}', got {x0.shape}.")

    if type(controller).__name__ == "OutputFeedback" and hasattr(controller, "observer"):
        if observer is not None:
            raise ConfigError("simulate: the controller brings its own observer; do not pass `observer` too.")
        controller, observer = controller.controller, controller.observer  # nanoctl.make_controller's bundle
    if isinstance(controller, AdaptiveCriticConfig):
        from nanoctl.sim.affine_loop import simulate as simulate_affine

        if not np.isclose(controller.dt, dt, rtol=1e-12, atol=0.0):
            raise ConfigError(f"simulate: the adaptive critic is set for dt = {controller.dt} s, the run for "
                              f"dt = {dt} s; make them equal.")
        return simulate_affine(plant, controller, x0=x0, n_steps=int(n_steps), rng=rng, disturbance=disturbance,
                               dist_mode=dist_mode, observer=observer, substeps=int(substeps), refs=reference,
                               x_bound=x_bound, compiled=compiled)
    if observer is not None:
        raise ConfigError("simulate: `observer` is supported with the adaptive critic only; other controllers "
                          "measure the state.")

    ctrl = as_controller(controller)
    n = int(n_steps)
    dist = _disturbance(disturbance, rng, n, m, dt)
    refs = np.zeros((n, nx)) if reference is None else np.asarray(reference, dtype=float)
    if refs.shape != (n, nx):
        raise ConfigError(f"simulate: `reference` must have shape ({n}, {nx}), got {refs.shape}.")
    refs = np.ascontiguousarray(refs)
    p = plant.params.as_array()
    X = np.zeros((n + 1, nx))
    U = np.zeros((n, m))
    if isinstance(ctrl, CallableController):
        names, units, sig = (), (), np.zeros((n, 0))
        done = _run_callable(plant, ctrl, p, x0, dt, int(substeps), refs if reference is not None else None, dist,
                             dist_mode, x_bound, X, U)
    else:
        cs = ctrl.closed_loop_step(plant, float(dt), rng)
        names, units = tuple(cs.signal_names), tuple(cs.signal_units)
        sig = np.zeros((n, len(names)))
        u_max = np.full(m, np.inf) if cs.u_max is None else np.asarray(cs.u_max, dtype=float)
        done = int(run_closed_loop(plant.dynamics, in_place_form(plant.dynamics), p, cs.step, cs.params,
                                   np.array(cs.state, dtype=float), cs.u_ff, x0, float(dt), int(substeps), refs, dist,
                                   int(dist_mode), u_max, float(x_bound), X, U, sig, compiled=compiled))
    t = np.arange(done) * dt
    signals = {"x": X[:done], "u": U[:done]}
    sunits = {"x": "/".join(plant.state_units), "u": "/".join(plant.input_units)}
    for j, (nm, un) in enumerate(zip(names, units)):
        signals[nm] = sig[:done, j]
        sunits[nm] = un
    events = {} if getattr(plant, "events", None) is None else dict(plant.events(t, X[:done], U[:done], plant.params))
    if done < n:
        return Trajectory(t=t, signals=signals, units=sunits, status="diverged", events=events,
                          message=f"state left |x| <= {x_bound:g} or became non-finite at step {done}")
    return Trajectory(t=t, signals=signals, units=sunits, events=events)


def _run_callable(plant, ctrl, p, x0, dt, substeps, refs, dist, dist_mode, x_bound, X, U) -> int:
    """Python loop of a callable controller around the compiled plant step (same ZOH, RK4, disturbance)."""
    from nanoctl.numerics.integrators import rk4_zoh

    n, m = U.shape
    nx = x0.shape[0]
    u_max = np.full(m, np.inf) if ctrl.u_max is None else np.broadcast_to(np.asarray(ctrl.u_max, float), (m,))
    x = x0.copy()
    X[0] = x
    for k in range(n):
        t = k * dt
        y = x.copy()
        try:
            u = ctrl.fn(t, y) if refs is None else ctrl.fn(t, y, refs[k].copy())
        except TypeError as exc:
            if k == 0:
                raise ConfigError(f"simulate: the controller callable must accept (t, y){'' if refs is None else ', r'}"
                                  f" and return u; calling it failed: {exc}") from exc
            raise
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (m,):
            raise ConfigError(f"simulate: the controller callable returned u of shape {u.shape}; plant "
                              f"'{plant.name}' takes {m} inputs.")
        U[k] = np.minimum(np.maximum(u, -u_max), u_max)
        ua = U[k] + dist[k] if dist_mode == 1 else U[k].copy()
        x = rk4_zoh(plant.dynamics, t, x, ua, p, dt, substeps)
        if dist_mode == 0:
            x[nx - m:] += dist[k]
        X[k + 1] = x
        if not (np.all(np.isfinite(x)) and np.all(np.abs(x) <= x_bound)):
            return k + 1
    return n
