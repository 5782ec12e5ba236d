"""The paper-5 two-link planar arm as a Gymnasium environment, ``nanoctl/TwoLinkArm-v0``.

Everything comes from the ``two_link`` experiment's configuration (:mod:`nanoctl.experiments.two_link`,
defaults Sec. V.B and Table 2, paper 5): Eq. (56), paper 5 by RK4 under zero-order hold at ``dt``
(1 ms), from ``q1 = q2 = q0_deg`` (10 deg) at rest, a torque disturbance uniform on
``[-disturbance_bound, disturbance_bound]`` (0.1 N m) added to each joint's input every sample (drawn for
the episode at ``reset``), the torque bound ``|tau_i| <= torque_bound`` (100 N m), ``duration_s / dt``
samples (3 s: 3000 steps).

Spaces (float32)
----------------
- action ``a`` in ``[-1, 1]^2``: joint torques ``tau = torque_bound * a`` [N m] (before the disturbance);
- observation ``[q1, q2, dq1, dq2]`` [rad, rad, rad/s, rad/s], ``q = 0`` the arm stretched horizontally.

Reward and return
-----------------
``reward(k) = -(Q |q(k)|^2 + R |tau(k) - G(q(k))|^2)`` (Q = 1, R = 2, Table 2, paper 5; ``G`` the gravity
torque of Eq. (56)), and at the last step also ``-Q |q_N|^2``: the return is minus the experiment's
``cost_beyond_gravity`` (its undiscounted cost; holding ``q = 0`` needs ``G(0)``, so the experiment
charges the torque beyond gravity compensation).

Episode end: ``truncated`` after ``duration_s / dt`` samples; ``terminated`` when the state becomes
non-finite or leaves ``|x| <= 1e6``, with reward ``-divergence_penalty``.

``info``: ``q`` [rad], ``dq`` [rad/s], ``tau`` [N m], ``gravity`` (``G(q)``) [N m], ``t`` [s],
``cost``, ``settled`` (``max|q_i| < settle_band_deg``), ``diverged``.
``env.unwrapped.disturbance`` is the episode's drawn torque disturbance (n, 2) [N m].
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from nanoctl.envs import _plant_step as plant
from nanoctl.envs._common import ExperimentEnv, figure_rgb, finite_obs
from nanoctl.errors import ConfigError

__all__ = ["TwoLinkArmEnv"]

_X_BOUND = 1e6


class TwoLinkArmEnv(ExperimentEnv, experiment="two_link", divergence_penalty=1e9, render_fps=50):
    """Regulation of the paper-5 two-link arm back to ``q = 0`` (module docstring).

    Keyword arguments: those of :class:`~nanoctl.envs._common.ExperimentEnv`, on the ``two_link``
    experiment (``quick``: 1.5 s episodes).
    """

    def _setup(self, cfg: Any) -> None:
        self.dt, self.substeps = cfg.dt, cfg.substeps
        self.Q, self.R = cfg.state_feedback.Q, cfg.state_feedback.R
        self.torque_bound = cfg.torque_bound
        self.max_steps = int(round(cfg.duration_s / cfg.dt))
        self._p = plant.two_link_params()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(-_X_BOUND, _X_BOUND, shape=(4,), dtype=np.float32)  # the divergence bound
        q0 = np.deg2rad(cfg.q0_deg)
        self.x0 = np.array([q0, q0, 0.0, 0.0])
        self._x = self.x0.copy()
        self._k = 0
        self._tau = np.zeros(2)
        self.disturbance = np.zeros((self.max_steps, 2))

    def _obs(self) -> np.ndarray:
        return finite_obs(self._x, self.observation_space)

    def _info(self, cost: float, diverged: bool) -> dict[str, Any]:
        q = self._x[:2]
        return {"q": q.copy(), "dq": self._x[2:].copy(), "tau": self._tau.copy(),
                "gravity": plant.two_link_gravity(q, self._p), "t": self._k * self.dt, "cost": cost,
                "settled": bool(np.max(np.abs(np.rad2deg(q))) < self.cfg.settle_band_deg), "diverged": diverged}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at ``options["x0"]`` (default ``[q0, q0, 0, 0]`` of the experiment); draw the disturbance."""
        super().reset(seed=seed)
        from nanoctl.sim.noise import UniformNoise

        x0 = np.asarray((options or {}).get("x0", self.x0), dtype=float)
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            raise ConfigError(f"TwoLinkArm reset: options['x0'] must be 4 finite numbers [rad, rad, rad/s, rad/s], "
                              f"got {x0}.")
        self._x = x0.copy()
        self._k = 0
        self._tau = np.zeros(2)
        self.disturbance = UniformNoise(bound=self.cfg.disturbance_bound).sample(self.np_random, self.max_steps, 2,
                                                                                 self.dt)
        return self._obs(), self._info(0.0, False)

    def step(self, action):
        """Hold ``tau = torque_bound * clip(a)`` (plus the disturbance) for one sample (module docstring)."""
        a = np.clip(np.asarray(action, dtype=float).reshape(2), -1.0, 1.0)
        tau = self.torque_bound * a
        self._tau = tau
        k = self._k
        q = self._x[:2]
        G = plant.two_link_gravity(q, self._p)
        r = self.Q * float(q @ q) + self.R * float((tau - G) @ (tau - G))  # the experiment's cost beyond gravity
        x = plant.two_link_step(self._x, tau + self.disturbance[k], self._p, k * self.dt, self.dt, self.substeps)
        self._x = x
        self._k = k + 1
        diverged = not (np.all(np.isfinite(x)) and np.all(np.abs(x) <= _X_BOUND))
        truncated = self._k >= self.max_steps and not diverged
        if truncated:
            r += self.Q * float(x[:2] @ x[:2])  # terminal Q |q_N|^2 of cost_beyond_gravity
        reward = -self.divergence_penalty if diverged else -float(r)
        return self._obs(), reward, diverged, truncated, self._info(float(r), diverged)

    def render(self):
        """The arm (two links, point masses, the target pose dashed) as an RGB array."""
        if self.render_mode is None:
            return None
        q1, q2 = self._x[:2]
        a1, a2 = 1.0, 1.0  # [m], Table 2, paper 5

        def draw(ax):
            e = np.array([a1 * np.cos(q1), a1 * np.sin(q1)])
            w = e + np.array([a2 * np.cos(q1 + q2), a2 * np.sin(q1 + q2)])
            ax.plot([0, a1 + a2], [0, 0], "--", color="0.6", lw=1)
            ax.plot([0, e[0], w[0]], [0, e[1], w[1]], "-", color="C0", lw=4)
            ax.plot([e[0], w[0]], [e[1], w[1]], "o", color="C3", ms=9)
            ax.plot([0], [0], "ks", ms=7)
            ax.set_xlim(-2.2, 2.2)
            ax.set_ylim(-2.2, 2.2)
            ax.set_aspect("equal")
            ax.set_title(f"t = {self._k * self.dt:.3f} s, q = ({np.rad2deg(q1):+.2f}, {np.rad2deg(q2):+.2f}) deg",
                         fontsize=8)

        return figure_rgb(draw)
