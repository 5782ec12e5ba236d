"""Figures of the ``pushing_rl`` experiment: each case's tracking and force, and the Monte Carlo trials.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

# ---------------------------------------------------------------- outputs
FIG_OF = {"online_rl": "Fig. 5", "traditional_nn": "Fig. 6", "online_rl_no_drift_comp": "Fig. 7"}


def case_figure(out: Path, name: str, s: dict[str, np.ndarray], k: int) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    t = s["t"][::k]
    fig, ax = new_figure(4, 1, width=7.0, height=1.7)
    for i, lab in enumerate(("x_s", "y_s")):
        ax[i, 0].plot(t, s["s_d"][::k, i] * 1e9, "--", color="k", lw=1, label="desired")
        ax[i, 0].plot(t, s["s"][::k, i] * 1e9, "-", color="C0", lw=1, label="actual")
        ax[i, 0].set_ylabel(f"{lab} [nm]")
    ax[0, 0].legend(loc="upper left", fontsize=7)
    ax[2, 0].plot(t, (s["s"][::k, 2] - s["s_d"][::k, 2]) * 1e9, color="C0", lw=1)
    ax[2, 0].set_ylabel("z_s - z_d [nm]")
    ax[3, 0].plot(t, s["F_tp"][::k] * 1e9, color="C1", lw=1)
    ax[3, 0].set_ylabel("F_tp [nN]")
    ax[3, 0].set_xlabel("t [s] (push starts at 0)")
    ax[0, 0].set_title(f"{name} ({FIG_OF.get(name, 'extra')} analogue, paper 4)")
    f = f"{name}.png"
    save_figure(fig, out / f)
    return f


def monte_carlo_figure(out: Path, mc: dict[str, Any]) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(1, 2, width=7.0, height=2.6)
    r = [x["cost_ratio"] for x in mc["trials"] if x["cost_ratio"] is not None]
    tr = [x["tracking_cost_ratio"] for x in mc["trials"] if x["tracking_cost_ratio"] is not None]
    ax[0, 0].plot(r, "o", label="cost")
    ax[0, 0].plot(tr, "s", label="tracking part")
    ax[0, 0].axhline(377.75 / 468.02, ls="--", color="k", lw=1, label="paper 0.81")
    ax[0, 0].set_yscale("log")
    ax[0, 0].set_xlabel("trial")
    ax[0, 0].set_ylabel("online / traditional")
    ax[0, 0].legend(fontsize=7)
    za = [x["zvar_online"] for x in mc["trials"]]
    zb = [x["zvar_traditional"] for x in mc["trials"]]
    ax[0, 1].plot([np.nan if v is None else v for v in za], "o", label="online_rl")
    ax[0, 1].plot([np.nan if v is None else v for v in zb], "s", label="traditional_nn")
    ax[0, 1].set_xlabel("trial")
    ax[0, 1].set_ylabel("std/mean of F_tp")
    ax[0, 1].legend(fontsize=7)
    save_figure(fig, out / "monte_carlo.png")
    return "monte_carlo.png"
