"""Shared pieces of the environments: configuration from an experiment, rendering, argument checks."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from nanoctl.errors import ConfigError

__all__ = ["RENDER_MODES", "check_render_mode", "configure_env", "experiment_config", "figure_rgb", "finite_obs"]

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


def configure_env(env: Any, name: str, config: Mapping[str, Any] | None, quick: bool, render_mode: str | None,
                  divergence_penalty: float):
    """Set the attributes every environment has (``cfg``, ``render_mode``, ``divergence_penalty``); return ``cfg``.

    ``cfg`` is :func:`experiment_config` of experiment ``name``; ``render_mode`` is checked by
    :func:`check_render_mode`.
    """
    cfg = experiment_config(name, config, quick)
    env.cfg = cfg
    env.render_mode = check_render_mode(render_mode)
    env.divergence_penalty = float(divergence_penalty)
    return cfg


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
