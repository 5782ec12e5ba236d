"""The yardstick of the ``pendulum`` experiment: the known-model iLQR optimum of exactly the cost charged, from
zero and energy-pumping swing-up starts, and each controller's cost ratio to it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nanoctl.control.optimum import ilqr
from nanoctl.experiments.pendulum.config import NAME, Config
from nanoctl.experiments.pendulum.setup import lqr_gain_of, torque_limit, wrap_to_pi
from nanoctl.plants.pendulum import PendulumParams, pendulum_dynamics
from nanoctl.sim.cost import discounted_cost

#: Energy-pumping starts of the optimum: (kick steps, pumping gain k_E [1/(J s)], energy target / m g l).
SWING_STARTS = [(3, 0.2, 1.1), (6, 0.2, 1.0), (1, 0.5, 1.0), (1, 2.0, 1.0), (12, 0.5, 1.0)]


def _swing_guesses(cfg: Config, n: int, bound: float) -> list[np.ndarray]:
    """Control sequences (n, 1) of energy-pumping swing-ups, the starts of the optimum that swing back.

    A kick of ``u = +bound`` for a few steps, then ``F = k_E (E_top - E) omega`` with the energy
    ``E = 1/2 I omega^2 + m g l cos theta`` (I = 4 m l^2 / 3, Eq. (55), paper 5; dE/dt = F omega, so this
    pumps energy towards E_top = m g l, the upright at rest; Astrom & Furuta 2000), and LQR once
    |theta| < 0.6 rad; saturated at the bound. Noise-free, known model: starting points only.
    """
    from nanoctl.control.optimum import rollout

    p = PendulumParams(m=cfg.m, l=cfg.l)
    pa = p.as_array()
    K = lqr_gain_of(cfg)[0]
    inertia, mgl = 1.0 / p.input_gain, p.m * p.g * p.l
    b = bound if bound > 0 else 5.0
    out = []
    for kick, ke, e_top in SWING_STARTS:
        x = np.array([np.pi, 0.0])
        U = np.zeros((n, 1))
        for k in range(n):
            th = float(wrap_to_pi(np.array([x[0]]))[0])
            if k < kick:
                u = b
            elif abs(th) < 0.6 and abs(x[1]) < 3.0:
                u = -(K[0] * th + K[1] * x[1])
            else:
                u = ke * (e_top * mgl - (0.5 * inertia * x[1] ** 2 + mgl * np.cos(th))) * x[1]
            U[k, 0] = min(max(u, -b), b)
            x = rollout(pendulum_dynamics, pa, x, cfg.dt, cfg.substeps, U[k:k + 1])[1]
        out.append(U)
    return out


def optimum(cfg: Config, *, extra_guesses: list[np.ndarray] = ()) -> Any:
    """The known-model optimum of exactly the cost charged: wrapped angle, same map, bound, horizon, noise-free.

    ``sum_{k<N} Q wrap(theta_k)^2 + R F_k^2 + Q wrap(theta_N)^2`` from theta = pi by iLQR
    (:func:`nanoctl.control.optimum.ilqr` with ``wrap=True``) from zero, the energy-pumping swing-ups of
    :func:`_swing_guesses` and any ``extra_guesses`` (closed-loop control sequences); the best is kept.
    Checked against CasADi/IPOPT on the same discretisation (``tests/control/test_optimum_nlp.py``).
    """
    p = PendulumParams(m=cfg.m, l=cfg.l)
    n = int(round(cfg.duration_s / cfg.dt))
    guesses = [np.zeros((n, 1))] + _swing_guesses(cfg, n, cfg.torque_bound)
    guesses += [np.asarray(g, float).reshape(n, 1) for g in extra_guesses if np.asarray(g).shape[0] == n]
    return ilqr(pendulum_dynamics, p.as_array(), np.array([np.pi, 0.0]), dt=cfg.dt, substeps=cfg.substeps, n_steps=n,
                Q=cfg.state_feedback.Q, R=cfg.state_feedback.R, u_max=torque_limit(cfg.torque_bound),
                initial_guesses=guesses, max_iter=cfg.optimum_max_iter, wrap=True)


def compare_with_optimum(cfg: Config, rows: dict[str, dict[str, Any]], *, progress) -> Any:
    """The optimum (:func:`optimum`) as the row ``optimum`` of ``rows``, and each row's cost ratio to it; returns it."""
    # The known-model optimum of exactly the cost charged (wrapped angle, noise-free), from several starts.
    n = int(round(cfg.duration_s / cfg.dt))
    Q, R, gamma = cfg.state_feedback.Q, cfg.state_feedback.R, cfg.state_feedback.gamma
    progress.log(f"[{NAME}] iLQR optimum over {n} steps ...")
    # (the closed loops' controls as extra starts only found worse local optima, 121-137, at a high iLQR cost)
    opt = optimum(cfg)
    r_opt = Q * wrap_to_pi(opt.X[:-1, 0]) ** 2 + R * opt.U[:, 0] ** 2
    rows["optimum"] = {"trials": 1, "successes": None, "diverged": 0, "cost": discounted_cost(r_opt, gamma),
                       "cost_worst": None, "cost_total": opt.cost, "cost_total_std": None,
                       "settle_time_s_mean": None, "iterations": opt.iterations, "converged": opt.converged,
                       "starts": opt.starts, "best_start": opt.best_start, "start_costs": list(opt.start_costs)}
    for name, row in rows.items():
        # an unconverged optimum feeds no ratio (and so no verdict)
        row["cost_ratio_to_optimum"] = ((row["cost_total"] / opt.cost) if row["cost_total"] is not None
                                        and opt.converged else None)
    return opt
