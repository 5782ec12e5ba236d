"""Shared pieces of the environments: configuration from an experiment, rendering, argument checks."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from nanoctl.errors import ConfigError

__all__ = ["RENDER_MODES", "ExperimentEnv", "check_render_mode", "experiment_config", "figure_rgb", "finite_obs"]

RENDER_MODES = ["rgb_array"]


def experiment_config(name: str, config: Mapping[str, Any] | None, quick: bool):
    """The validated ``Config`` of experiment ``name``: defaults, then ``QUICK`` if ``quick``, then ``config``.

    ``config`` maps dotted keys to values (``{"sim.duration": 4e-4}``), the same as ``nanoctl reproduce
    --set KEY=VALUE``; unknown keys or bad values raise :class:`~nanoctl.errors.ConfigError`.
    """
    from nanoctl.experiments.registry import load, resolve_config

    if config is not None and not isinstance(config, Mapping):
        raise ConfigError(f"environment of '{name}': `config` must be a mapping of dotted keys to values, "
                          f"got {type(config).__name__}.")
    items = [f"{k}={json.dumps(v)}" for k, v in (config or {}).items()]
    return resolve_config(load(name), quick=quick, overrides=items)


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` must be None or one of :data:`RENDER_MODES`."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ConfigError(f"render_mode must be None or one of {RENDER_MODES}, got {render_mode!r}.")
    return render_mode


class ExperimentEnv(gym.Env):
    """Base of the nanoctl environments: one experiment's configuration, plant, noise, bound and cost.

    Parameters (every environment takes them as keywords)
    ----------
    config : mapping, optional
        Dotted overrides of the experiment's configuration, as ``nanoctl reproduce --set KEY=VALUE``
        (e.g. ``{"duration_s": 12.0}``); unknown keys or bad values raise :class:`~nanoctl.errors.ConfigError`.
    quick : bool
        Start from the experiment's ``QUICK`` configuration (each class says what it shortens).
    render_mode : {None, "rgb_array"}
    divergence_penalty : float, optional
        Reward of the step at which the state diverged (default: the class's ``DIVERGENCE_PENALTY``).

    A subclass declares its experiment, default penalty and frame rate as class keywords,
    ``class MyEnv(ExperimentEnv, experiment="pendulum", divergence_penalty=1e6, render_fps=20)``, and builds
    its spaces and state in ``_setup(cfg)``, with ``cfg`` the validated configuration (also ``self.cfg``).
    """

    EXPERIMENT = ""
    DIVERGENCE_PENALTY = 1e6
    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 30}

    def __init_subclass__(cls, *, experiment: str | None = None, divergence_penalty: float | None = None,
                          render_fps: int | None = None, **kw: Any) -> None:
        super().__init_subclass__(**kw)  # a keyword left out is inherited (a user's subclass of an environment)
        cls.EXPERIMENT = experiment or cls.EXPERIMENT
        cls.DIVERGENCE_PENALTY = cls.DIVERGENCE_PENALTY if divergence_penalty is None else divergence_penalty
        cls.metadata = {"render_modes": RENDER_MODES, "render_fps": render_fps or cls.metadata["render_fps"]}

    def __init__(self, *, config: Mapping[str, Any] | None = None, quick: bool = False,
                 render_mode: str | None = None, divergence_penalty: float | None = None) -> None:
        self.cfg = experiment_config(self.EXPERIMENT, config, quick)
        self.render_mode = check_render_mode(render_mode)
        self.divergence_penalty = float(self.DIVERGENCE_PENALTY if divergence_penalty is None else divergence_penalty)
        self._setup(self.cfg)

    def _setup(self, cfg: Any) -> None:
        raise NotImplementedError


def figure_rgb(draw, *, size_px: int = 256) -> np.ndarray:
    """Draw with ``draw(ax)`` on a square matplotlib Agg figure; return it as ``(size_px, size_px, 3)`` uint8."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 64
    fig = Figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.12, 0.1, 0.84, 0.8))
    draw(ax)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def finite_obs(obs: np.ndarray, space) -> np.ndarray:
    """``obs`` as float32 clipped into the observation space (non-finite values become its bounds or 0)."""
    big = float(np.finfo(np.float32).max)
    o = np.nan_to_num(np.asarray(obs, dtype=np.float64), nan=0.0, posinf=big, neginf=-big)
    return np.clip(o, space.low, space.high).astype(np.float32)
