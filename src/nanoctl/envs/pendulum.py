"""The paper-5 pendulum swing-up as a Gymnasium environment, ``nanoctl/PendulumSwingUp-v0``.

Everything comes from the ``pendulum`` experiment's configuration (:mod:`nanoctl.experiments.pendulum`,
defaults Sec. V.A, paper 5): Eq. (55), paper 5 integrated by RK4 under zero-order hold at ``dt``
(0.05 s, ``substeps`` 2), the disturbance ``d(k)`` uniform on ``[-noise_bound, noise_bound]``
(0.02 rad/s) added to omega after each sample (drawn for the whole episode at ``reset``), the torque
bound ``|F| <= torque_bound`` (5 N m), ``duration_s / dt`` samples (20 s: 400 steps).

Spaces (float32)
----------------
- action ``a`` in ``[-1, 1]``: the torque ``F = torque_bound * a`` [N m];
- observation ``[cos(theta), sin(theta), omega]`` [-, -, rad/s], ``theta = 0`` upright. The angle
  enters as cosine and sine, so the start ``theta = pi`` (hanging) does not sit on the jump of a
  wrapped angle.

Reward and return
-----------------
``reward(k) = -r(k)``, ``r(k) = Q theta(k)^2 + R F(k)^2`` (Eq. (3), paper 5, ``theta`` wrapped to
``[-pi, pi)``, ``F`` the applied torque, Q = R = 0.1), and at the last step also ``-Q theta_N^2``:
an episode's return is minus the experiment's ``cost_total`` (its undiscounted cost).

Episode end: ``truncated`` after ``duration_s / dt`` samples; ``terminated`` only when the state
becomes non-finite or leaves ``|x| <= 1e6`` (the experiment's divergence bound), with reward
``-divergence_penalty``.

``info``: ``theta`` (wrapped) [rad], ``omega`` [rad/s], ``F`` [N m], ``t`` [s], ``cost`` (``r(k)``),
``upright`` (``|theta| < success_tol_rad``), ``diverged``.

``reset(seed=..., options={"x0": [theta, omega]})``: the experiment starts at ``[pi, 0]``.
``env.unwrapped.disturbance`` is the episode's drawn ``d(k)`` (n, 1) [rad/s].
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from nanoctl.envs import _plant_step as plant
from nanoctl.envs._common import ExperimentEnv, figure_rgb, finite_obs
from nanoctl.errors import ConfigError

__all__ = ["PendulumSwingUpEnv"]

_X_BOUND = 1e6  # the experiment's divergence bound (run_linear_trial / run_arrays default)


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


class PendulumSwingUpEnv(ExperimentEnv, experiment="pendulum", divergence_penalty=1e6, render_fps=20):
    """Swing-up and balance of the paper-5 pendulum (module docstring).

    Keyword arguments: those of :class:`~nanoctl.envs._common.ExperimentEnv`, on the ``pendulum``
    experiment (``quick``: 12 s episodes).
    """

    def _setup(self, cfg: Any) -> None:
        if not cfg.torque_bound > 0:
            raise ConfigError("nanoctl/PendulumSwingUp-v0: `torque_bound` must be > 0 N m (the action is scaled "
                              f"to it), got {cfg.torque_bound}.")
        self.dt, self.substeps = cfg.dt, cfg.substeps
        self.Q, self.R = cfg.state_feedback.Q, cfg.state_feedback.R
        self.torque_bound = cfg.torque_bound
        self.max_steps = int(round(cfg.duration_s / cfg.dt))
        self._p = plant.pendulum_params(cfg.m, cfg.l)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        # |omega'| <= b (F_max + m g l) with b = 3/(4 m l^2): a bound on |omega| over any episode, noise included
        b = 3.0 / (4.0 * cfg.m * cfg.l**2)
        w_max = b * (cfg.torque_bound + cfg.m * 9.8 * cfg.l) * cfg.duration_s + cfg.noise_bound * self.max_steps + 1.0
        self.observation_space = spaces.Box(np.array([-1.0, -1.0, -w_max], dtype=np.float32),
                                            np.array([1.0, 1.0, w_max], dtype=np.float32), dtype=np.float32)
        self._x = np.array([np.pi, 0.0])
        self._k = 0
        self._F = 0.0
        self.disturbance = np.zeros((self.max_steps, 1))

    def _obs(self) -> np.ndarray:
        th, w = self._x
        return finite_obs(np.array([np.cos(th), np.sin(th), w]), self.observation_space)

    def _info(self, cost: float, diverged: bool) -> dict[str, Any]:
        th = _wrap(self._x[0])
        return {"theta": th, "omega": float(self._x[1]), "F": self._F, "t": self._k * self.dt, "cost": cost,
                "upright": bool(abs(th) < self.cfg.success_tol_rad), "diverged": diverged}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at ``options["x0"]`` (default ``[pi, 0]``, hanging at rest); draw the episode's disturbance."""
        super().reset(seed=seed)
        from nanoctl.sim.noise import UniformNoise

        x0 = np.asarray((options or {}).get("x0", (np.pi, 0.0)), dtype=float)
        if x0.shape != (2,) or not np.all(np.isfinite(x0)):
            raise ConfigError(f"PendulumSwingUp reset: options['x0'] must be 2 finite numbers [rad, rad/s], got {x0}.")
        self._x = x0.copy()
        self._k = 0
        self._F = 0.0
        self.disturbance = UniformNoise(bound=self.cfg.noise_bound).sample(self.np_random, self.max_steps, 1, self.dt)
        return self._obs(), self._info(0.0, False)

    def step(self, action):
        """Hold ``F = torque_bound * clip(a)`` for one sample; reward ``-r(k)`` (module docstring)."""
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        F = self.torque_bound * a
        self._F = F
        k = self._k
        r = self.Q * _wrap(self._x[0]) ** 2 + self.R * F**2  # Eq. (3), paper 5, as the experiment's r(k)
        x = plant.pendulum_step(self._x, np.array([F]), self._p, k * self.dt, self.dt, self.substeps)
        x[1] += self.disturbance[k, 0]  # d(k) on omega, Sec. V.A, paper 5
        self._x = x
        self._k = k + 1
        diverged = not (np.all(np.isfinite(x)) and np.all(np.abs(x) <= _X_BOUND))
        truncated = self._k >= self.max_steps and not diverged
        if truncated:
            r += self.Q * _wrap(x[0]) ** 2  # the experiment's cost_total adds Q theta_N^2
        reward = -self.divergence_penalty if diverged else -float(r)
        return self._obs(), reward, diverged, truncated, self._info(float(r), diverged)

    def render(self):
        """The pendulum (rod and bob, upright up) as an RGB array, or None without ``render_mode``."""
        if self.render_mode is None:
            return None
        th, F = float(self._x[0]), self._F
        l = self.cfg.l

        def draw(ax):
            ax.plot([0, l * np.sin(th)], [0, l * np.cos(th)], "-", color="C0", lw=4)
            ax.plot([l * np.sin(th)], [l * np.cos(th)], "o", color="C3", ms=12)
            ax.plot([0], [0], "ko", ms=5)
            ax.set_xlim(-1.2 * l, 1.2 * l)
            ax.set_ylim(-1.2 * l, 1.2 * l)
            ax.set_aspect("equal")
            ax.set_title(f"t = {self._k * self.dt:.2f} s, F = {F:+.2f} N m", fontsize=9)

        return figure_rgb(draw)
