"""The paper-1 micro-sphere pick-up as a Gymnasium environment, ``nanoctl/MicrospherePickup-v0``.

Everything comes from the ``pickup`` experiment's configuration (:mod:`nanoctl.experiments.pickup`,
defaults Sec. VI, paper 1): the plant (4.1)-(4.5) with its adhesion forces and contact law,
integrated by RK4 with ``sim.substeps`` steps per control sample ``sim.sample_time`` (1 us), the
force noise of variance ``sim.noise_variance`` (1e-9 N^2) on (4.1) and (4.2) drawn for the episode at
``reset`` by the experiment's own :func:`~nanoctl.experiments.pickup.draw_noise`, the probe parked
``plant.initial_gap`` (100 um) above the sphere at rest, ``sim.duration / sim.sample_time`` samples
(3.2 ms: 3200 steps). The controller sees the state (no measurement noise: the state-feedback cases).

Spaces (float32)
----------------
- action ``a`` in ``[-1, 1]``: the control ``v = F_ext / m_p = v_max * a`` [m/s^2] (Eq. (5.13), paper 1),
  ``v_max`` = ``robust.v_max`` (1000 m/s^2), the actuator bound the experiment gives its robust and
  adaptive controllers;
- observation ``[D_2 - D_0, D_2_dot, D_1 - D_0, D_1_dot]`` [nm, um/s, nm, um/s]: the probe-ball gap
  error ``e`` of (5.5), its rate, the ball's lift off the substrate and its rate.

Reward and return
-----------------
The experiment's cost (6.1), paper 1, ``J = int (Q e^2 + R u^2) dt`` by the trapezoidal rule over the
sample grid (the control held at the end point) in the configured ``cost.units``, is split by sample:
``reward(k) = -(J_{k+1} - J_k)`` with ``J_k`` the cost of the first ``k`` samples, each evaluated with
the experiment's :func:`~nanoctl.experiments.pickup.cost`. The return is minus the experiment's ``cost``.

Events (``info``): ``contact`` (``D_2 <= D_0 + contact_tolerance``), ``lifted``
(``D_1 >= D_0 + lift_threshold``), ``damage`` (probe-ball contact force above ``damage_force``),
``N_bp`` [N], ``F_ext`` [N], ``v`` [m/s^2], ``D_1``, ``D_2`` [m], ``t`` [s]; at the last step
``events``: the experiment's :func:`~nanoctl.plants.pickup.detect_events` over the episode (contact,
capture, loss and damage times, ``captured``). ``terminated`` when the state becomes non-finite
(reward ``-divergence_penalty``), ``truncated`` after the configured duration.
``env.unwrapped.disturbance`` is the episode's force noise (n * substeps, 2) [N].
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np
from gymnasium import spaces

from nanoctl.envs import _plant_step as plant
from nanoctl.envs._common import ExperimentEnv, figure_rgb, finite_obs
from nanoctl.errors import ConfigError

__all__ = ["MicrospherePickupEnv"]

_NM, _UM = 1e9, 1e6
_OBS_BOUND = 1e12


class MicrospherePickupEnv(ExperimentEnv, experiment="pickup", divergence_penalty=1e12, render_fps=30):
    """Lower a probe onto a micro-sphere and lift it off the substrate (module docstring).

    Keyword arguments: those of :class:`~nanoctl.envs._common.ExperimentEnv`, on the ``pickup``
    experiment (``quick``: 0.4 ms, 5 um initial gap).
    """

    def _setup(self, cfg: Any) -> None:
        self.params, self._p = plant.pickup_params(cfg)
        self.dt = cfg.sim.sample_time
        self.substeps = cfg.sim.substeps
        self.v_max = cfg.robust.v_max
        self.max_steps = int(round(cfg.sim.duration / self.dt))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        # generous finite bounds: 1 m in nm, 1e6 m/s in um/s (a run that gets there has diverged long before)
        self.observation_space = spaces.Box(-_OBS_BOUND, _OBS_BOUND, shape=(4,), dtype=np.float32)
        self.disturbance = np.zeros((self.max_steps * self.substeps, 2))
        self._reset_state(self.params.initial_state())

    def _reset_state(self, x0: np.ndarray) -> None:
        self._x = x0.copy()
        self._k = 0
        self._v = 0.0
        self._N = np.zeros(2)
        D0 = self.params.D0
        self._hist_e = [plant.pickup_gap(self._x, self._p) - D0]
        self._hist_v: list[float] = []
        self._hist_D1 = [float(self._x[2])]
        self._hist_N: list[float] = []
        self._J = 0.0  # cost of the samples so far, control held at the end point

    def _obs(self) -> np.ndarray:
        D0 = self.params.D0
        e = plant.pickup_gap(self._x, self._p) - D0
        ed = plant.pickup_gap_rate(self._x, self._p)
        return finite_obs(np.array([e * _NM, ed * _UM, (self._x[2] - D0) * _NM, self._x[3] * _UM]),
                          self.observation_space)

    def _info(self, cost: float, diverged: bool) -> dict[str, Any]:
        D0, ev = self.params.D0, self.cfg.events
        D2 = plant.pickup_gap(self._x, self._p)
        return {"D_1": float(self._x[2]), "D_2": D2, "t": self._k * self.dt, "v": self._v,
                "F_ext": self.params.m_p * self._v, "N_bp": float(self._N[0]), "cost": cost,
                "contact": bool(D2 <= D0 + ev.contact_tolerance), "lifted": bool(self._x[2] >= D0 + ev.lift_threshold),
                "damage": bool(self._N[0] > ev.damage_force), "diverged": diverged}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at ``options["x0"]`` (default: the experiment's initial state); draw the episode's force noise."""
        super().reset(seed=seed)
        from nanoctl.experiments.pickup import draw_noise

        x0 = np.asarray((options or {}).get("x0", self.params.initial_state()), dtype=float)
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            raise ConfigError(f"MicrospherePickup reset: options['x0'] must be 4 finite numbers "
                              f"[Y_p (m), Y_p_dot (m/s), D_1 (m), D_1_dot (m/s)], got {x0}.")
        self._reset_state(x0)
        self.disturbance = draw_noise(self.cfg, self.np_random, self.max_steps)
        return self._obs(), self._info(0.0, False)

    def _cost(self, e: list[float], v: list[float]) -> float:
        from nanoctl.experiments.pickup import cost

        vv = np.asarray(v)
        t = np.arange(len(e)) * self.dt  # (6.1) depends on the sample spacing only
        c = self.cfg.cost
        return cost(t, np.asarray(e), vv, self.params.m_p * vv, Q=c.Q, R=c.R, units=c.units)

    def step(self, action):
        """Hold ``v = v_max * clip(a)`` for one sample with the drawn force noise per sub-step."""
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        v = self.v_max * a
        self._v = v
        k = self._k
        h = self.dt / self.substeps
        u = np.array([self.params.m_p * v, 0.0, 0.0])  # Eq. (5.13), paper 1: F_ext = m_p v
        x = self._x
        nk = np.zeros(2)
        for j in range(self.substeps):  # as the experiment's closed_loop: noise held per sub-step
            u[1:] = self.disturbance[k * self.substeps + j]
            x, N = plant.pickup_step(x, u, self._p, h)
            nk += N / self.substeps
        self._x, self._N = x, nk
        self._k = k + 1
        diverged = not bool(np.all(np.isfinite(x)))
        e_new = plant.pickup_gap(x, self._p) - self.params.D0
        self._hist_v.append(v)
        self._hist_e.append(e_new)
        self._hist_D1.append(float(x[2]))
        self._hist_N.append(float(nk[0]))
        # J_{k+1} - J_k: the last interval with v held, and the previous interval's end value now v(k)
        dJ = self._cost(self._hist_e[-2:], [v, v])
        if k > 0:
            vp = self._hist_v[-2]
            dJ += self._cost(self._hist_e[-3:-1], [vp, v]) - self._cost(self._hist_e[-3:-1], [vp, vp])
        truncated = self._k >= self.max_steps and not diverged
        reward = -self.divergence_penalty if (diverged or not np.isfinite(dJ)) else -float(dJ)
        info = self._info(float(dJ), diverged)
        if truncated or diverged:
            info["events"] = self.events()
        return self._obs(), reward, diverged, truncated, info

    def events(self) -> dict[str, Any]:
        """The experiment's events over the episode so far (:func:`nanoctl.plants.pickup.detect_events`)."""
        from nanoctl.plants.pickup import detect_events

        n = len(self._hist_e)
        t = np.arange(n) * self.dt
        D0 = self.params.D0
        Nbp = np.append(self._hist_N, self._hist_N[-1:]) if self._hist_N else np.zeros(1)
        ev = self.cfg.events
        return asdict(detect_events(t, np.asarray(self._hist_D1), np.asarray(self._hist_e) + D0, Nbp, D0=D0,
                                    contact_tolerance=ev.contact_tolerance, lift_threshold=ev.lift_threshold,
                                    damage_force=ev.damage_force))

    def render(self):
        """Side view: substrate, sphere and probe tip (um), with the gaps written out."""
        if self.render_mode is None:
            return None
        Rb = self.params.R_b * _UM
        D1 = self._x[2] * _UM
        D2 = plant.pickup_gap(self._x, self._p) * _UM
        yc = D1 + Rb
        ytip = yc + Rb + D2

        def draw(ax):
            from matplotlib.patches import Circle, Polygon

            ax.axhspan(-0.3 * Rb, 0.0, color="0.7")
            ax.add_patch(Circle((0.0, yc), Rb, color="C1"))
            ax.add_patch(Polygon([[0.0, ytip], [-0.6 * Rb, ytip + 1.5 * Rb], [0.6 * Rb, ytip + 1.5 * Rb]],
                                 closed=True, color="C0"))
            top = max(ytip + 1.6 * Rb, 4.5 * Rb)
            ax.set_xlim(-1.5 * Rb - 0.5 * top / 2, 1.5 * Rb + 0.5 * top / 2)
            ax.set_ylim(-0.3 * Rb, top)
            ax.set_xlabel("um", fontsize=7)
            ax.set_title(f"t = {self._k * self.dt * 1e3:.3f} ms, D2-D0 = {(D2 - self.params.D0 * _UM) * 1e3:.3g} nm, "
                         f"D1-D0 = {(D1 - self.params.D0 * _UM) * 1e3:.3g} nm", fontsize=6)

        return figure_rgb(draw)
