"""Set-up of the ``pendulum`` controllers: the torque bound, the wrapped angle, the LQR baseline's gain and our
model-learning critic's configuration.
"""

from __future__ import annotations

import math

import numpy as np

from nanoctl.control import model_learning_critic as mlc
from nanoctl.control.linear import lqr_gain
from nanoctl.experiments.pendulum.config import Config
from nanoctl.plants.pendulum import PendulumParams


def torque_limit(b: float) -> np.ndarray:
    return np.array([b if b > 0 else np.inf])


def wrap_to_pi(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def lqr_gain_of(cfg: Config) -> np.ndarray:
    """The LQR gain of the ``lqr`` baseline: ``control.dlqr`` on the ZOH linearisation of Eq. (55), paper 5, at upright."""
    p = PendulumParams(m=cfg.m, l=cfg.l)
    A = np.array([[0.0, 1.0], [p.input_gain * p.m * p.g * p.l, 0.0]])  # Eq. (55) linearised at theta = 0
    B = np.array([[0.0], [p.input_gain]])
    return lqr_gain(A, B, cfg.dt, np.diag([cfg.state_feedback.Q, 0.0]), np.array([[cfg.state_feedback.R]]))


def model_learning_config(cfg: Config, torque_bound: float) -> mlc.ModelLearningCriticConfig:
    """The controller's configuration: what it knows is T, the bound (or the search range) and Q, R."""
    s = cfg.model_learning
    u_max = torque_bound if torque_bound > 0 else s.search_range
    # The candidates keep the spacing they have at the configured bound when the range is wider (the torque
    # sweep, no bound): 7 candidates over +-20 N m (6.7 N m apart) left the critic oscillating between
    # neighbouring greedy actions, never settling (4 sweeps every sample); 25 (1.7 N m apart) settle.
    ref = cfg.torque_bound if cfg.torque_bound > 0 else s.search_range
    n_u_sweep, n_u_act = (max(n, 1 + math.ceil((n - 1) * u_max / ref - 1e-9)) for n in (s.n_u_sweep, s.n_u_act))
    return mlc.ModelLearningCriticConfig(
        dt=cfg.dt, u_max=u_max, Q=cfg.state_feedback.Q,
        R=cfg.state_feedback.R, gamma=s.gamma, n_theta=s.n_theta, n_omega=s.n_omega, omega_max=s.omega_max,
        n_u_sweep=n_u_sweep, n_u_act=n_u_act, max_sweeps=s.max_sweeps, eval_sweeps=s.eval_sweeps,
        sweep_tol=s.sweep_tol, model_tol=s.model_tol, input_gain_guess=s.input_gain_guess, rls_p0=s.rls_p0,
        observer_gain=s.observer_gain, critic_on=s.critic_on)
