"""Compiled closed loops of the AFM pushing system with the paper-4 controllers.

One job: run the pushing plant of paper 3 (:func:`nanoctl.plants.pushing.pushing_step_k`: piezo stage,
contact, quasi-static particle, drift) under one of the two controllers compared in Sec. VI, paper 4,
for ``n`` samples of ``dt`` (zero-order hold), recording every signal the experiment plots:

- :func:`run_pushing_rl_loop`: the online adaptive-critic controller of Sec. IV, paper 4 (action NN (13)
  tuned by (33), critic NN (20) tuned by (29), Bellman error (19), cost (3)). It calls the *same*
  kernels as the paper-5 controller, :func:`nanoctl.control.adaptive_critic.ac_features` and
  :func:`~nanoctl.control.adaptive_critic.ac_act_and_learn` (Eqs. (24)/(28) of paper 5 are (29)/(33) of
  paper 4), configured for this plant with ``m = 3`` channels (x, y, z);
- :func:`run_pushing_force_loop`: the force controllers of paper 3, the NN force controller (5.13)/(5.15)
  discretized at ``dt`` (:mod:`nanoctl.control.nn_force` kernels; the "traditional NN controller" of
  Sec. VI, paper 4, :func:`run_pushing_nn_loop`) and the PD of the filtered error; the ``pushing``
  experiment (paper 3) and the ``pushing_rl`` experiment (paper 4) both run it.

Filtered tracking error form (5)-(7), paper 4: with ``e_s = s - s_d`` and ``s_f = e_s' + Lambda e_s``
the adaptive critic's error mapping ``mapping = "filtered"`` with ``lam = 1 / Lambda`` gives
``e_n = e_s + e_s' / Lambda = s_f / Lambda``, the filtered error scaled by ``1 / Lambda`` so that it has
the unit of a position.

Units: the plant works in SI (m, m/s); the adaptive critic sees positions in ``unit`` [m] and velocities
in ``unit / tunit`` (``unit = tunit = 1`` is SI, as printed; see the experiment for the working values;
``lam`` of the controller is then in ``tunit``) and its control is multiplied by ``unit`` before it
enters the stage (the stage input ``tau`` is a static displacement
[m], :mod:`nanoctl.plants.piezo_stage`).

Reference rows (one per sample), in controller units: ``[y_d(k) (3), y_d'(k) (3), y_d(k+1) (3),
y_d(k+2) (3)]`` (the layout of ``ac_features``). The drift compensation of Sec. III, paper 4
(``s_d`` shifted by ``x_c, y_c`` and their rates) is done by the caller in the reference.

Divergence: both loops stop at the first non-finite state or ``|x| > x_bound`` and return the number of
completed samples, so the caller keeps what it had.

The uncompiled references are ``nanoctl._jit.pure(run_pushing_rl_loop)`` and
``run_pushing_nn_loop(..., compiled=False)``: the same source run by Python (tests compare them).
"""

from __future__ import annotations

import numpy as np

from nanoctl._jit import kernel, pure
from nanoctl.control.adaptive_critic import ac_act_and_learn, ac_features
from nanoctl.control.nn_force import nn_force_control_k, nn_force_update_k
from nanoctl.control.pushing_pd import pd_control_k
from nanoctl.numerics.small import norm_mat, norm_vec
from nanoctl.plants.pushing import PushingLoad
from nanoctl.plants.pushing import pushing_step_k

__all__ = ["run_pushing_rl_loop", "run_pushing_force_loop", "run_pushing_nn_loop"]


@kernel
def _finite_within(x, bound):
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]) or abs(x[i]) > bound:
            return False
    return True


@kernel(inline=True)
def _start(x0, P0, d0, p, X, PP):
    """Working copies of the stage state and the particle, the plant's load record with indentation ``d0``; row 0
    recorded."""
    x = x0.copy()
    P = P0.copy()
    q = PushingLoad(p.k, p.contact, p.z_sub, d0)
    X[0] = x
    PP[0] = P
    return x, P, q


@kernel(inline=True)
def _plant_sample(x, P, uin, q, dt, substeps, modes, sc, k, X, PP, OUT):
    """One sample of the pushing plant from sample k: the new indentation in the returned ``q``, row k + 1 recorded."""
    x, P, out, dnew = pushing_step_k(x, P, uin, q, dt, substeps, modes, sc[k + 1].copy())
    X[k + 1] = x
    PP[k + 1] = P
    OUT[k + 1] = out
    return x, P, PushingLoad(q.k, q.contact, q.z_sub, dnew)


@kernel
def run_pushing_rl_loop(x0, P0, d0, p, modes, dt, substeps, refs, unit, tunit, dist, sc, x_bound,
                        mp, hp, u_max, Va, Vc, Wa, Wc, phi_a_prev, phi_c_prev, e_prev, u_prev, mem,
                        X, PP, OUT, U, Jrec, Rrec, Ec, En, Norms):
    """Run the pushing plant under the online adaptive critic for ``refs.shape[0]`` samples.

    Parameters (float64 arrays unless said): ``x0`` (6,) stage state [m, m/s]; ``P0`` (2,) particle
    centre, sample frame [m]; ``d0`` initial indentation [m]; ``p`` the plant's load record
    (:meth:`PushingParams.as_array`); ``modes`` substrate modes; ``dt`` [s]; ``substeps`` RK4 steps per
    sample; ``refs`` (n, 12) reference in controller units (module docstring); ``unit`` [m] and ``tunit``
    [s] the controller's length and time units (velocities in ``unit / tunit``); ``dist`` (n, 3) input
    disturbance ``d`` [m] (Eq. (4.9), paper 3: ``... + d = tau``); ``sc``
    (n + 1, 2) true drift ``s_c`` at the sample instants [m]; ``x_bound`` [m or m/s]; ``mp``, ``hp``,
    ``u_max`` from :class:`AdaptiveCriticConfig` (``u_max`` in controller units); ``Va``, ``Vc`` fixed
    input weights; ``Wa`` (n_a, 3), ``Wc`` (n_c,) output weights, tuned in place; ``phi_a_prev``,
    ``phi_c_prev``, ``e_prev``, ``u_prev``, ``mem`` the controller's memory of step k-1 (zeros to start;
    updated in place, so a run can be continued by a second call).

    Outputs written: ``X`` (n+1, 6), ``PP`` (n+1, 2), ``OUT`` (n+1, 8) (``OUT_NAMES`` of the plant),
    ``U`` (n, 3) applied stage input [m], ``Jrec``, ``Rrec``, ``Ec`` (n,) critic output J(k), cost r(k)
    and Bellman error e_c(k) (controller units), ``En`` (n, 3) e_n(k) [m], ``Norms`` (n, 2) = [|W_a|, |W_c|].
    Returns the number of completed samples.
    """
    n = refs.shape[0]
    m = 3
    u = np.zeros(m)
    y = np.empty(m)
    v = np.empty(m)
    uin = np.empty(m)
    x, P, q = _start(x0, P0, d0, p, X, PP)
    for k in range(n):
        for i in range(m):
            y[i] = x[i] / unit
            v[i] = x[m + i] * tunit / unit
        s, xc, e_n, e_y = ac_features(mp, y, v, refs[k])  # Eq. (5)-(6), paper 4 (filtered mapping)
        J, r, ec = ac_act_and_learn(hp, u_max, Va, Vc, Wa, Wc, phi_a_prev, phi_c_prev, e_prev, u_prev, mem,
                                    s, xc, e_n, e_y, u)  # Eq. (13), (19), (20), (29), (33), paper 4
        for i in range(m):
            U[k, i] = u[i] * unit
            uin[i] = u[i] * unit - dist[k, i]  # Eq. (4), paper 4 / (4.9), paper 3: the stage sees tau - d
            En[k, i] = e_n[i] * unit
        x, P, q = _plant_sample(x, P, uin, q, dt, substeps, modes, sc, k, X, PP, OUT)
        Jrec[k] = J
        Rrec[k] = r
        Ec[k] = ec
        Norms[k, 0] = norm_mat(Wa)
        Norms[k, 1] = norm_vec(Wc)
        if not _finite_within(x, x_bound) or not (np.isfinite(J) and np.isfinite(Norms[k, 0])
                                                   and np.isfinite(Norms[k, 1])):
            return k + 1
    return n


@kernel
def run_pushing_force_loop(use_nn, x0, P0, d0, p, modes, dt, substeps, ref, dist, sc, x_bound, zeta0,
                           W, V, F, zeta_d, omega, Q, lam, kv, kf, in_scale,
                           X, PP, OUT, U, En, FHAT, Norms):
    """Run the pushing plant under the force controllers of paper 3: the NN force controller (``use_nn``)
    or the PD of the filtered error (:func:`nanoctl.control.pushing_pd.pd_control_k`).

    ``ref`` (n, 9): ``[s_d, s_d', s_d'']`` per sample [m, m/s, m/s^2] (drift embedded by the caller);
    ``W`` (n_h, 3) output weights (tuned in place: the final values on return), ``V`` fixed input
    weights, ``F`` learning rate, the gains as
    :meth:`NNForceConfig.arrays`; the other inputs as :func:`run_pushing_rl_loop`. The control (5.13) is
    held over a sample and (5.15) is stepped by forward Euler (:mod:`nanoctl.control.nn_force`).
    Outputs: ``X``, ``PP``, ``OUT``, ``U`` (n, 3) [m], ``En`` (n, 3) ``e + e' / Lambda`` [m] (the same
    error as the online controller's e_n), ``FHAT`` (n, 3) the NN output f_hat (zero for the PD),
    ``Norms`` (n, 2) = [|W|, 0]. Returns the completed samples.
    """
    n = ref.shape[0]
    x, P, q = _start(x0, P0, d0, p, X, PP)
    zeta = zeta0
    uin = np.empty(3)
    for k in range(n):
        s = x[:3].copy()
        sdot = x[3:].copy()
        if use_nn:
            tau, r, phi, fh = nn_force_control_k(W, V, s, sdot, ref[k, 0:3].copy(), ref[k, 3:6].copy(),
                                                 ref[k, 6:9].copy(), zeta, zeta_d, omega, Q, lam, kv, kf,
                                                 in_scale)  # Eq. (5.13), paper 3
            W[:, :] = nn_force_update_k(W, phi, r, F, dt)  # Eq. (5.15), paper 3, forward Euler
            for i in range(3):
                FHAT[k, i] = fh[i]
        else:
            tau, r = pd_control_k(s, sdot, ref[k, 0:3].copy(), ref[k, 3:6].copy(), ref[k, 6:9].copy(), zeta,
                                  zeta_d, omega, Q, lam, kv, kf)  # Eq. (5.6), paper 3 (stage model only)
        for i in range(3):
            U[k, i] = tau[i]
            uin[i] = tau[i] - dist[k, i]  # Eq. (5.2), paper 3: ... + d = tau
            En[k, i] = r[i] / lam[i]  # r = e' + Lambda e, Eq. (5.1), paper 3; r / Lambda = e_n
        x, P, q = _plant_sample(x, P, uin, q, dt, substeps, modes, sc, k, X, PP, OUT)
        zeta = OUT[k + 1, 0]
        Norms[k, 0] = norm_mat(W)
        if not _finite_within(x, x_bound) or not np.isfinite(Norms[k, 0]):
            return k + 1
    return n


def run_pushing_nn_loop(x0, P0, d0, p, modes, dt, substeps, ref, dist, sc, x_bound, zeta0,
                        W, V, F, zeta_d, omega, Q, lam, kv, kf, in_scale,
                        X, PP, OUT, U, En, Norms, *, compiled=True):
    """:func:`run_pushing_force_loop` with the NN force controller (the "traditional NN" of Sec. VI, paper 4).

    A plain function, so that the compiled force loop is the very specialisation the pushing experiment
    uses (a compiled wrapper would link and re-optimise the whole loop once more on a cold cache);
    ``compiled=False`` runs the same loop source uncompiled.
    """
    loop = run_pushing_force_loop if compiled else pure(run_pushing_force_loop)
    return loop(True, x0, P0, float(d0), p, modes, float(dt), int(substeps), ref, dist, sc, float(x_bound),
                float(zeta0), W, V, float(F), float(zeta_d), omega, Q, lam, kv, kf, in_scale, X, PP, OUT, U, En,
                np.zeros((ref.shape[0], 3)), Norms)
