"""AFM nanoparticle pushing (paper-3 plant, paper-4 task) as a Gymnasium environment, ``nanoctl/AFMPushing-v0``.

Everything comes from the ``pushing_rl`` experiment's configuration (:mod:`nanoctl.experiments.pushing_rl`,
defaults Sec. VI, paper 4 on the plant of paper 3): the three-axis piezo stage (4.9) with the
tip-particle-substrate contact (4.1)-(4.8), the quasi-static particle on the surface
``z_sub = sin(0.1 x + 0.1 y)`` nm and the drift ``s_c(t)`` (Eq. (6.1), paper 3), advanced by
:func:`nanoctl.plants.pushing.pushing_step_k` at ``sim.dt`` (10 us); the input disturbance uniform on
``[-sim.disturbance_bound, sim.disturbance_bound]`` (0.1 nm, on ``tau``) and the drift measurement of the
compensator, both drawn at ``reset``; the reference of the experiment (:func:`~nanoctl.experiments.pushing_rl.reference`):
``sim.pre_s`` (0.1 s) held at A with no particle in reach, then the push from A to B at ``sim.speed``
(1000 nm/s) over ``sim.push_length`` (1000 nm), shifted by the drift compensator (Sec. III, paper 4)
unless ``drift_compensation=False``. The paper-3 task (the ``pushing`` experiment) runs on the same plant
with its own reference and controllers; the paper-4 set-up is the one with a per-step cost, so it is the
environment.

Spaces (float32)
----------------
- action ``a`` in ``[-1, 1]^3``: the stage drive ``tau = s_d(k) + drive_range * a`` [m], i.e. the
  drive relative to the desired stage position (``a = 0`` feeds the reference forward; the stage's
  static gain is 1); ``drive_range`` 50 nm by default (our choice: the contact loads displace the stage
  by ~10 nm at ``k_stage = 1`` N/m);
- observation ``[e_x, e_y, e_z, de_x, de_y, de_z, zeta - zeta_d, gap, contact, t]`` in
  [nm, nm, nm, um/s, um/s, um/s, nm, nm, -, s]: the stage tracking error ``s - s_d`` and its rate,
  the cantilever deflection error, the tip-particle gap (0 while pushing), the contact flag and the
  time from the push start (negative while held at A).

Reward and return
-----------------
``reward(k) = -T (F |e_n(k)|^2 + R |tau(k)|^2)`` with ``e_n = e_s + e_s' / Lambda`` (Eq. (5)-(7),
paper 4) and ``tau`` both in nm, ``F = R = 0.1``, ``Lambda = 100`` 1/s (Table 1, paper 4), over the push
samples only (0 while held at A): the return is minus the experiment's ``cost`` [nm^2 s].

Events (``info``): ``contact``, ``gap`` [m], ``F_tp`` [N], ``damage`` (``F_tp`` above the plant's
``damage_force``), ``particle`` (sample frame) [m], ``tau`` [m], ``t`` [s]; at the last step ``events``:
the plant's :func:`~nanoctl.plants.pushing.detect_events` over the push (contact lost, particle at B,
damage). ``terminated`` when the stage state leaves ``|x| <= sim.x_bound`` or becomes non-finite
(reward ``-divergence_penalty``); ``truncated`` at the end of the push.
``env.unwrapped.disturbance`` (n, 3) [m] and ``env.unwrapped.drift`` (n + 1, 2) [m] are the episode's draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from nanoctl.envs import _plant_step as plant
from nanoctl.envs._common import ExperimentEnv, figure_rgb, finite_obs
from nanoctl.errors import ConfigError

__all__ = ["AFMPushingEnv"]

_NM, _UM = 1e9, 1e6
_FAR = np.array([1.0, 1.0])  # [m], the particle out of reach while the tip is held at A (as the experiment)


class AFMPushingEnv(ExperimentEnv, experiment="pushing_rl", divergence_penalty=1e9, render_fps=30):
    """Push a nanoparticle from A to B with the AFM tip over a rough, drifting substrate (module docstring).

    Keyword arguments: those of :class:`~nanoctl.envs._common.ExperimentEnv`, on the ``pushing_rl``
    experiment (``quick``: a 200 nm push after 0.05 s at A), and

    drift_compensation : bool
        Shift the reference by the drift compensator (the experiment's compensated cases).
    drive_range : float
        ``|tau - s_d|`` bound [m] that the action ``[-1, 1]`` is scaled to.
    """

    def __init__(self, *, drift_compensation: bool = True, drive_range: float = 50e-9, **kwargs: Any) -> None:
        if not (np.isfinite(drive_range) and drive_range > 0):
            raise ConfigError(f"nanoctl/AFMPushing-v0: `drive_range` must be > 0 m, got {drive_range}.")
        self.drift_compensation = bool(drift_compensation)
        self.drive_range = float(drive_range)
        super().__init__(**kwargs)

    def _setup(self, cfg: Any) -> None:
        from nanoctl.experiments.pushing_rl import build_plant

        self.params, self.substrate = build_plant(cfg)
        self._p = plant.pushing_params_vector(self.params)
        sc = cfg.sim
        self.dt = sc.dt
        self.n_pre = int(round(sc.pre_s / sc.dt))
        self.n_push = int(round(sc.push_length / sc.speed / sc.dt))
        self.max_steps = self.n_pre + self.n_push
        self.t = np.arange(-self.n_pre, self.n_push + 1) * sc.dt  # sample instants, the push starts at 0
        self.c0 = self.params.contact_distance(self.params.nominal_beta())
        self.P0 = self.c0 * self.params.direction  # touching the tip at A in the reference image (sample frame)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        b = self.cfg.sim.x_bound  # the divergence bound [m, m/s], in the observation units
        hi = 10.0 * np.array([b * _NM] * 3 + [b * _UM] * 3 + [b * _NM, 1e10, 0.1, 1e6])  # gap: the far particle
        lo = -hi
        lo[8] = 0.0  # the contact flag is 0 or 1
        self.observation_space = spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
        self.disturbance = np.zeros((self.max_steps, 3))
        self.drift = np.zeros((self.max_steps + 1, 2))
        self.ref: dict[str, np.ndarray] = {}
        self._new_episode(np.random.default_rng(0), None)

    def _new_episode(self, rng: np.random.Generator, x0: np.ndarray | None) -> None:
        from nanoctl.experiments.pushing_rl import (
            drift_compensator,
            drift_truth,
            reference,
        )
        from nanoctl.sim.noise import UniformNoise

        cfg, t = self.cfg, self.t
        self.drift = drift_truth(cfg, t)
        comp = drift_compensator(cfg, rng)
        shift = comp.offset(t) if self.drift_compensation else None
        rate = comp.rate(t) if self.drift_compensation else None
        self.ref = reference(cfg, self.params, self.substrate, t, shift, rate)
        self.disturbance = UniformNoise(bound=cfg.sim.disturbance_bound).sample(rng, self.max_steps, 3, self.dt)
        if x0 is None:
            x0 = np.zeros(6)
            x0[:3] = self.ref["pos"][0]
        self._x = np.asarray(x0, dtype=float).copy()
        self._k = 0
        self._q = self._p._replace(d=float(self.params.indentation0))
        self._P = (self.P0 if self.n_pre == 0 else _FAR).copy()
        self._out = np.zeros(8)
        self._tau = np.zeros(3)
        self._hist = {"t": [], "gap": [], "F_tp": [], "P": []}

    def _obs(self) -> np.ndarray:
        k = min(self._k, self.max_steps)
        e = self._x[:3] - self.ref["pos"][k]
        de = self._x[3:] - self.ref["vel"][k]
        o = np.concatenate([e * _NM, de * _UM, [(self._out[0] - self.cfg.plant.nominal_deflection) * _NM,
                                                self._out[3] * _NM, self._out[4], self.t[k]]])
        return finite_obs(o, self.observation_space)

    def _info(self, cost: float, diverged: bool) -> dict[str, Any]:
        return {"t": float(self.t[min(self._k, self.max_steps)]), "tau": self._tau.copy(), "cost": cost,
                "contact": bool(self._out[4] > 0.5), "gap": float(self._out[3]), "F_tp": float(self._out[1]),
                "damage": bool(self._out[1] > self.params.damage_force), "particle": self._P.copy(),
                "pushing": self._k >= self.n_pre, "diverged": diverged}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at rest at A (or ``options["x0"]``, 6 numbers [m, m/s]); draw disturbance and drift measurement."""
        super().reset(seed=seed)
        x0 = (options or {}).get("x0")
        if x0 is not None:
            x0 = np.asarray(x0, dtype=float)
            if x0.shape != (6,) or not np.all(np.isfinite(x0)):
                raise ConfigError(f"AFMPushing reset: options['x0'] must be 6 finite numbers [m, m, m, m/s, m/s, m/s], "
                                  f"got {x0}.")
        self._new_episode(self.np_random, x0)
        return self._obs(), self._info(0.0, False)

    def step(self, action):
        """Hold ``tau = s_d(k) + drive_range * clip(a)`` (minus the disturbance) for one sample."""
        from nanoctl.sim.cost import immediate_cost

        a = np.clip(np.asarray(action, dtype=float).reshape(3), -1.0, 1.0)
        k = self._k
        if k == self.n_pre:  # the push starts: the particle touches the tip at A (as the experiment's 2nd phase)
            self._P = self.P0.copy()
            self._q = self._q._replace(d=float(self.params.indentation0))
        tau = self.ref["pos"][k] + self.drive_range * a
        self._tau = tau
        o = self.cfg.online
        e_n = (self._x[:3] - self.ref["pos"][k]) + (self._x[3:] - self.ref["vel"][k]) / o.Lambda  # Eq. (5)-(7), paper 4
        r = 0.0
        if k >= self.n_pre:  # the experiment's cost counts the push samples, T (F |e_n|^2 + R |tau|^2) in nm
            r = self.dt * float(immediate_cost(e_n[None, :] * _NM, tau[None, :] * _NM, o.F, o.R)[0])  # Eq. (3), paper 4
        h = self._hist
        if k >= self.n_pre and not h["t"]:  # the push start itself, with the outputs measured before it
            h["t"].append(0.0)
            h["gap"].append(float(self._out[3]))
            h["F_tp"].append(float(self._out[1]))
            h["P"].append(self._P.copy())
        sc_next = self.drift[k + 1] if k >= self.n_pre else np.zeros(2)
        u = tau - self.disturbance[k]  # Eq. (4.9), paper 3: the stage sees tau - d
        x, P, out, d = plant.pushing_step(self._x, self._P, u, self._q, self.dt, self.cfg.sim.substeps,
                                          self.substrate.modes, sc_next.copy())
        self._q = self._q._replace(d=float(d))
        self._x, self._P, self._out = x, P, out
        self._k = k + 1
        if k >= self.n_pre:
            h["t"].append(float(self.t[self._k]))
            h["gap"].append(float(out[3]))
            h["F_tp"].append(float(out[1]))
            h["P"].append(P.copy())
        diverged = not bool(np.all(np.isfinite(x)) and np.all(np.abs(x) <= self.cfg.sim.x_bound))
        truncated = self._k >= self.max_steps and not diverged
        reward = -self.divergence_penalty if diverged else -r
        info = self._info(r, diverged)
        if (truncated or diverged) and self._hist["t"]:
            info["events"] = self.events()
        return self._obs(), reward, diverged, truncated, info

    def events(self) -> dict[str, Any]:
        """The plant's events over the push so far (:func:`nanoctl.plants.pushing.detect_events`)."""
        from nanoctl.plants.pushing import detect_events

        h = self._hist
        return detect_events(np.asarray(h["t"]), np.asarray(h["gap"]), np.asarray(h["F_tp"]), np.asarray(h["P"]),
                             self.ref["goal"], params=self.params)

    def render(self):
        """Top view in nm: planned path A to B, the tip and the particle (drift included)."""
        if self.render_mode is None:
            return None
        k = min(self._k, self.max_steps)
        tip = self._x[:2] * _NM
        part = (self._P + self.drift[k]) * _NM if self._k > self.n_pre else None
        goal = self.ref["goal"] * _NM
        Rp = self.params.contact.radius_particle * _NM

        def draw(ax):
            from matplotlib.patches import Circle

            ax.plot([0, goal[0]], [0, goal[1]], "--", color="0.6", lw=1)
            ax.plot([goal[0]], [goal[1]], "x", color="k")
            if part is not None:
                ax.add_patch(Circle(tuple(part), Rp, color="C1", alpha=0.8))
            ax.add_patch(Circle(tuple(tip), 0.3 * Rp, color="C0"))
            lo = min(0.0, goal[0], goal[1]) - 3 * Rp
            hi = max(goal[0], goal[1]) + 3 * Rp
            ax.set_xlim(lo, hi)
            ax.set_ylim(lo, hi)
            ax.set_aspect("equal")
            ax.set_xlabel("x [nm]", fontsize=7)
            ax.set_title(f"t = {self.t[k]:.4f} s, F_tp = {self._out[1] * 1e9:.3g} nN", fontsize=8)

        return figure_rgb(draw)
