"""Set-up of the ``two_link`` controllers: our model-learning critic's configuration and the LQR baseline's gain.
"""

from __future__ import annotations

import numpy as np

from nanoctl.control import arm_model_learning as aml
from nanoctl.control.linear import lqr_gain
from nanoctl.experiments.two_link.config import Config
from nanoctl.plants.two_link import TwoLinkParams, two_link_gravity, two_link_mass


def model_learning_config(cfg: Config) -> aml.ArmModelLearningConfig:
    """The configuration of our model-learning critic from the experiment's settings."""
    ml, s = cfg.model_learning, cfg.state_feedback
    p = TwoLinkParams().as_array()
    q0 = np.full(2, np.deg2rad(cfg.q0_deg))
    g = ml.input_gain_factor * np.linalg.inv(two_link_mass(q0, p))  # the guess: a factor off the true M(q0)^-1
    return aml.ArmModelLearningConfig(dt=cfg.dt, u_max=cfg.torque_bound, Q=s.Q, R=s.R, settle_time=ml.settle_time_s,
                                      hold_weight=ml.hold_weight, input_gain_guess=tuple(float(v) for v in g.ravel()),
                                      rls_p0=ml.rls_p0, forgetting=ml.forgetting, model_tol=ml.model_tol,
                                      observer_gain=ml.observer_gain, critic_on=ml.critic_on)


def lqr_gain_of(cfg: Config) -> np.ndarray:
    """The LQR gain of the ``lqr`` baseline (used with the gravity feed-forward G(q))."""
    p = TwoLinkParams().as_array()
    s = cfg.state_feedback
    M0 = two_link_mass(np.zeros(2), p)
    h = 1e-6
    dG = np.column_stack([(two_link_gravity(np.eye(2)[i] * h, p) - two_link_gravity(-np.eye(2)[i] * h, p)) / (2 * h)
                          for i in range(2)])
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ dG, np.zeros((2, 2))]])
    B = np.vstack([np.zeros((2, 2)), Minv])
    # The gravity feed-forward G(q) removes the dG term; LQR on the remaining double integrator.
    A[2:, :2] = 0.0
    return lqr_gain(A, B, cfg.dt, np.diag([s.Q, s.Q, 0.0, 0.0]), s.R * np.eye(2))
