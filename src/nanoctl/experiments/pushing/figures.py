"""Figures of the ``pushing`` experiment: each case's tracking and deflection, and the comparison of cases.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.experiments.pushing.config import Config


# ---------------------------------------------------------------- outputs
def case_figure(out: Path, name: str, series: dict[str, np.ndarray], cfg: Config) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    t = series["t"]
    fig, ax = new_figure(5, 1, width=7.0, height=1.8)
    labels = ("x", "y", "z")
    for i in range(3):
        a = ax[i, 0]
        a.plot(t, series["s_d"][:, i] * 1e9, "--", color="k", lw=1, label="desired")
        a.plot(t, series["s"][:, i] * 1e9, "-", color="C0", lw=1, label="actual")
        a.set_ylabel(f"{labels[i]}_s [nm]")
    ax[0, 0].legend(loc="upper left", fontsize=7)  # explicit loc: "best" is slow on long series
    a = ax[3, 0]
    a.plot(t, series["zeta"] * 1e9, color="C1", lw=1, label="zeta_z")
    a.axhline(cfg.control.zeta_d * 1e9, ls="--", color="k", lw=1, label="zeta_d")
    a.set_ylabel("deflection [nm]")
    a.legend(loc="upper right", fontsize=7)
    a = ax[4, 0]
    a.semilogy(t, np.maximum(series["particle_error"], 1e-13) * 1e9, color="C2", lw=1)
    a.set_ylabel("particle path\nerror [nm]")
    a.set_xlabel("t [s]")
    ax[0, 0].set_title(name)
    f = f"{name}.png"
    save_figure(fig, out / f)
    return f


def comparison_figure(out: Path, results: dict[str, dict[str, Any]]) -> str:
    from nanoctl.experiments.plotting import (
        legend_outside,
        line_style,
        new_figure,
        save_figure,
    )

    fig, ax = new_figure(2, 1, width=8.5, height=2.4)
    for i, (name, res) in enumerate(results.items()):  # distinct colour + dash for any number of cases
        s = res["series"]
        k = max(1, s["t"].size // 2000)  # decimate further for plotting
        st = {**line_style(i, len(results)), "lw": 0.9}
        ax[0, 0].semilogy(s["t"][::k], np.maximum(s["e_xy"][::k], 1e-13) * 1e9, label=name, **st)
        err = s["particle_error"]
        ax[1, 0].semilogy(s["t"][::k], np.maximum(err[::k], 1e-13) * 1e9, label=name, **st)
    ax[0, 0].set_ylabel("|e_xy| [nm]")
    ax[1, 0].set_ylabel("particle path error [nm]")
    ax[1, 0].set_xlabel("t [s]")
    legend_outside(ax[0, 0], fontsize=6)
    save_figure(fig, out / "comparison.png")
    return "comparison.png"
