"""Compiled closed loop: a second-order mechanical plant with the paper-5 controllers.

One kernel runs plant (RK4 under zero-order hold), optional NN observer,
adaptive-critic controller and learning for ``n_steps`` samples, recording
every signal the paper plots. The uncompiled reference is
``nanoctl._jit.pure(run_affine_loop)``: the same source, run by Python.

Plant state ``x = [positions (m), velocities (m)]``; the disturbance enters
either as an increment of the velocities after each sample (``dist_mode = 0``,
the ``d(k)`` of Eq. (1), paper 5, on the last state) or as an input torque
added to the control (``dist_mode = 1``).

Divergence: the loop stops at the first non-finite state or ``|x| > x_bound``
and returns the number of completed steps, so the caller keeps what it had.
"""

from __future__ import annotations

import numpy as np

from nanoctl._jit import kernel
from nanoctl.control.adaptive_critic import ac_act_and_learn, ac_features_into
from nanoctl.observers.nn_observer import obs_learn, obs_outputs, obs_predict_correct
from nanoctl.numerics.integrators import rk4_step_into
from nanoctl.numerics.small import norm_mat, norm_vec

__all__ = ["run_affine_loop", "simulate", "run_arrays"]


@kernel
def run_affine_loop(dyn, dyn_into, p, x0, dt, substeps, refs, dist, dist_mode, x_bound,
                    mp, hp, u_max, Va, Vc, Wa, Wc, use_obs, hpo, Vo, Wo, xhat0,
                    X, U, Jrec, Rrec, Ec, En, Xhat, Norms):
    """Run the closed loop; outputs are written into X (N+1, 2m), U (N, m), Jrec, Rrec, Ec (N,),
    En (N, m), Xhat (N, 2m), Norms (N, 3) = [|W_a|, |W_c|, |W_o|]. ``Wa``, ``Wc``, ``Wo`` are
    updated in place (their final values). ``dyn_into``: the in-place form of ``dyn`` or None
    (:func:`nanoctl.plants.base.in_place_form`). Returns the number of completed steps."""
    n_steps = refs.shape[0]
    m = u_max.shape[0]
    na = Wa.shape[0]
    nc = Wc.shape[0]
    phi_a_prev = np.zeros(na)
    phi_c_prev = np.zeros(nc)
    e_prev = np.zeros(m)
    u_prev = np.zeros(m)
    mem = np.zeros(2)
    u = np.zeros(m)
    x = x0.copy()
    X[0] = x
    xhat = xhat0.copy()
    zprev = np.zeros(3 * m)
    for i in range(2 * m):
        zprev[i] = xhat0[i]
    wrap = mp.wrap
    y = np.empty(m)
    yh = np.empty(m)
    vh = np.empty(m)
    ua = np.empty(m)
    s = np.empty(4 * m)
    xc = np.empty(2 * m)
    e_n = np.empty(m)
    e_y = np.empty(m)
    phi_c = np.empty(nc)  # work buffers: the loop allocates nothing per step
    xt = np.empty(2 * m)  # RK4 stage buffers
    dk = np.empty(2 * m)
    acc = np.empty(2 * m)
    h_sub = dt / substeps
    ref = np.empty(4 * m)
    for k in range(n_steps):
        for i in range(m):
            yi = x[i]
            if wrap:
                yi = (yi + np.pi) % (2.0 * np.pi) - np.pi
            y[i] = yi
        if use_obs:
            obs_predict_correct(hpo, Vo, Wo, xhat, zprev, y)
            yo, vo = obs_outputs(hpo, xhat)
            for i in range(m):
                # residual observer: the measured position is used as it is
                yh[i] = yo[i] if hpo.kind == 0 else y[i]
                vh[i] = vo[i]
            for i in range(2 * m):
                Xhat[k, i] = xhat[i] if hpo.kind == 0 else (yh[i] if i < m else vh[i - m])
        else:
            for i in range(m):
                yh[i] = y[i]
                vh[i] = x[m + i]
        for i in range(4 * m):
            ref[i] = refs[k, i]
        ac_features_into(mp, yh, vh, ref, s, xc, e_n, e_y)
        J, r, ec = ac_act_and_learn(hp, u_max, Va, Vc, Wa, Wc, phi_a_prev, phi_c_prev, e_prev, u_prev, mem,
                                    s, xc, e_n, e_y, u, phi_c)
        if use_obs:
            obs_learn(hpo, Vo, Wo, xhat, zprev, y, u)
        for i in range(m):
            ua[i] = u[i] + (dist[k, i] if dist_mode == 1 else 0.0)
        # rk4_zoh_into(dyn, k * dt, x, ua, p, dt, substeps, xt, dk, acc, dyn_into), written out: the same
        # substeps without the reference counting of its arguments that the inlined call costs per sample
        for j in range(substeps):
            rk4_step_into(dyn, k * dt + j * h_sub, x, ua, p, h_sub, xt, dk, acc, dyn_into)
        if dist_mode == 0:
            for i in range(m):
                x[m + i] += dist[k, i]
        for i in range(m):
            U[k, i] = u[i]
            En[k, i] = e_n[i]
        Jrec[k] = J
        Rrec[k] = r
        Ec[k] = ec
        Norms[k, 0] = norm_mat(Wa)
        Norms[k, 1] = norm_vec(Wc)
        Norms[k, 2] = norm_mat(Wo)
        ok = True
        for i in range(x.shape[0]):
            X[k + 1, i] = x[i]
            if not np.isfinite(x[i]) or abs(x[i]) > x_bound:
                ok = False
        if not (np.isfinite(J) and np.isfinite(Norms[k, 0]) and np.isfinite(Norms[k, 1])):
            ok = False
        if not ok:
            return k + 1
    return n_steps


def simulate(plant, controller, *, x0, n_steps: int, rng, disturbance=None, dist_mode: int = 0,
             observer=None, substeps: int = 1, refs=None, x_bound: float = 1e6, compiled: bool = True):
    """Run the paper-5 adaptive critic on any second-order :class:`~nanoctl.plants.base.Plant`; return a Trajectory.

    Parameters
    ----------
    plant : Plant
        ``x = [positions (m), velocities (m)]``, ``u`` of length m; ``plant.dynamics`` a kernel.
    controller : nanoctl.control.adaptive_critic.AdaptiveCriticConfig
        With ``controller.m`` equal to the plant's number of inputs and ``controller.dt`` the sample time.
    x0 : array, shape (2m,)
        Initial state.
    n_steps : int
        Number of samples.
    rng : numpy.random.Generator
        Draws the fixed NN input weights (and the disturbance when ``disturbance`` is a noise object).
    disturbance : noise object with ``sample`` or array (n_steps, m), optional
        Added to the velocities after each sample (``dist_mode = 0``) or to the input (``dist_mode = 1``).
    observer : nanoctl.observers.nn_observer.NNObserverConfig, optional
        Output feedback: the controller sees the observer's estimate, the plant only its positions.
    refs : array (n_steps, 4m), optional
        ``[y_d(k), y_d'(k), y_d(k+1), y_d(k+2)]`` per sample; zero (regulation) by default.

    Returns
    -------
    Trajectory
        Signals ``x`` (states), ``u`` (applied input), ``J_hat``, ``cost_r``, ``bellman_error``, ``e_n``,
        ``x_hat``, ``norm_Wa``, ``norm_Wc``, ``norm_Wo``; ``status = "diverged"`` with the step when the run
        left ``x_bound`` or produced NaN.
    """
    from nanoctl.errors import ConfigError
    from nanoctl.sim.trajectory import Trajectory, seed_of

    m = controller.m
    if plant.n_inputs != m or plant.n_states != 2 * m:
        raise ConfigError(f"simulate: plant '{plant.name}' has {plant.n_states} states and {plant.n_inputs} inputs; "
                          f"the controller needs 2m = {2 * m} states and m = {m} inputs.")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2 * m,):
        raise ConfigError(f"simulate: x0 must have shape ({2 * m},), got {x0.shape}.")
    if disturbance is None:
        dist = np.zeros((n_steps, m))
    elif hasattr(disturbance, "sample"):
        dist = disturbance.sample(rng, n_steps, m, controller.dt)
    else:
        dist = np.asarray(disturbance, dtype=float).reshape(n_steps, m)
    a = run_arrays(plant.dynamics, plant.params.as_array(), controller, observer, x0=x0, n_steps=n_steps, rng=rng,
                   dist=dist, dist_mode=dist_mode, substeps=substeps, refs=refs, x_bound=x_bound, compiled=compiled)
    n = a["n_done"]
    X, U, J, R, Ec, En, Xh, No = a["X"], a["U"], a["J"], a["r"], a["ec"], a["En"], a["Xhat"], a["norms"]
    t = np.arange(n) * controller.dt
    sig = {"x": X[:n], "u": U[:n], "J_hat": J[:n], "cost_r": R[:n], "bellman_error": Ec[:n], "e_n": En[:n],
           "x_hat": Xh[:n], "norm_Wa": No[:n, 0], "norm_Wc": No[:n, 1], "norm_Wo": No[:n, 2]}
    xu = tuple(plant.state_units)  # one unit per column
    units = {"x": xu, "u": tuple(plant.input_units), "J_hat": "1", "cost_r": "1", "bellman_error": "1",
             "e_n": xu[:m], "x_hat": xu, "norm_Wa": "1", "norm_Wc": "1", "norm_Wo": "1"}
    seed = seed_of(rng)  # the user's seed of np.random.default_rng(seed), recorded in the trajectory
    if n < n_steps:
        return Trajectory(t=t, signals=sig, units=units, status="diverged", seed=seed,
                          message=f"state left |x| <= {x_bound:g} or became non-finite at step {n}")
    return Trajectory(t=t, signals=sig, units=units, seed=seed)


def run_arrays(dyn, p, controller, observer, *, x0, n_steps: int, rng, dist, dist_mode: int = 0, substeps: int = 1,
               refs=None, x_bound: float = 1e6, compiled: bool = True) -> dict:
    """Draw the NN weights from ``rng``, run :func:`run_affine_loop` and return its raw arrays.

    Keys: ``t`` (n + 1), ``X`` (n + 1, 2m), ``U``, ``J``, ``r``, ``ec``, ``En``, ``Xhat``, ``norms`` (n rows),
    ``n_done``, ``diverged``, final ``Wa``, ``Wc``, ``Wo``. ``compiled=False`` runs the same source uncompiled.
    """
    from nanoctl._jit import pure
    from nanoctl.control import adaptive_critic as ac
    from nanoctl.observers import nn_observer as nob
    from nanoctl.plants.base import in_place_form

    m = controller.m
    refs = np.zeros((n_steps, 4 * m)) if refs is None else np.asarray(refs, dtype=float)
    st = ac.init(controller, rng)
    ocfg = observer if observer is not None else nob.NNObserverConfig(m=m, dt=controller.dt, n_o=1, alpha_o=0.0)
    y0 = np.asarray(x0, float)[:m].copy()
    if controller.wrap_angle:
        y0 = (y0 + np.pi) % (2 * np.pi) - np.pi
    ost = nob.init(ocfg, rng, y0)
    X = np.zeros((n_steps + 1, 2 * m)); U = np.zeros((n_steps, m)); J = np.zeros(n_steps); R = np.zeros(n_steps)
    Ec = np.zeros(n_steps); En = np.zeros((n_steps, m)); Xh = np.zeros((n_steps, 2 * m)); No = np.zeros((n_steps, 3))
    Wa, Wc, Wo = st.Wa.copy(), st.Wc.copy(), ost.Wo.copy()
    loop = run_affine_loop
    dyn_into = in_place_form(dyn)
    if not compiled:
        loop, dyn = pure(run_affine_loop), pure(dyn)
        dyn_into = None if dyn_into is None else pure(dyn_into)
    n = loop(dyn, dyn_into, p, np.asarray(x0, float), controller.dt, substeps, refs, dist, dist_mode, x_bound,
             controller.map_params(), controller.hyper(), controller.u_bound(), st.Va, st.Vc, Wa, Wc,
             observer is not None, ocfg.hyper(), ost.Vo, Wo, ost.xhat, X, U, J, R, Ec, En, Xh, No)
    return {"t": np.arange(n + 1) * controller.dt, "X": X[:n + 1], "U": U[:n], "J": J[:n], "r": R[:n], "ec": Ec[:n],
            "En": En[:n], "Xhat": Xh[:n], "norms": No[:n], "n_done": n, "diverged": n < n_steps,
            "Wa": Wa, "Wc": Wc, "Wo": Wo}
