"""Figures and tables of the ``pickup`` experiment: the gaps and the applied force of each controller (Figs. 6-13,
paper 1) and Table 1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nanoctl.experiments.pickup.config import COST_UNITS, PAPER_TABLE1, Config
from nanoctl.sim.trajectory import Trajectory


def write_figures(trajs: dict[str, Trajectory], out: Path, D0: float) -> list[dict[str, str]]:
    from nanoctl.experiments.plotting import new_figure, save_figure

    figs = []
    nums = {"pd": (6, 7), "robust": (8, 9), "critic": (10, 11), "critic_hgo": (12, 13), "adaptive": (None, None)}
    for name, tr in trajs.items():
        a, b = nums[name]
        tag = f"fig{a:02d}_{b:02d}" if a else "ours"
        fig, ax = new_figure(2, 1, height=2.4)
        t_ms = tr.t * 1e3
        ax[0, 0].plot(t_ms, tr["D_1"] * 1e9, label="D_1")
        ax[0, 0].plot(t_ms, (tr["D_2"] - D0) * 1e9, label="D_2 - D_0")
        ax[0, 0].set_yscale("symlog", linthresh=1.0)
        ax[0, 0].set_ylabel("gap [nm]")
        ax[0, 0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
        ax[0, 0].set_title(f"{name}: displacements" + (f" (Fig. {a}, paper 1)" if a else ""))
        ax[1, 0].plot(t_ms, tr["F_ext"] * 1e3, color="C3")
        ax[1, 0].set_ylabel("F_ext [mN]")
        ax[1, 0].set_xlabel("t [ms]")
        ax[1, 0].set_title(f"{name}: applied force" + (f" (Fig. {b}, paper 1)" if b else ""))
        f = f"{tag}_{name}.png"
        save_figure(fig, out / f)
        figs.append({"file": f, "caption": f"{name}: D_1, D_2 - D_0 (symlog, nm) and F_ext (mN), seed 0"
                     + (f"; analogue of Figs. {a}-{b}, paper 1" if a else "; our adaptive NN")})
    from nanoctl.experiments.plotting import legend_outside, line_style

    fig, ax = new_figure(2, 1, height=2.4)
    for i, (name, tr) in enumerate(trajs.items()):  # wider lines first: pd stays visible under critic's
        ax[0, 0].plot(tr.t * 1e3, (tr["D_2"] - D0) * 1e9, label=name, **line_style(i, len(trajs)))
        ax[1, 0].plot(tr.t * 1e3, tr["F_ext"] * 1e3, label=name, **line_style(i, len(trajs)))
    ax[0, 0].set_yscale("symlog", linthresh=1.0)
    ax[0, 0].set_ylabel("D_2 - D_0 [nm]")
    legend_outside(ax[0, 0])
    ax[1, 0].set_yscale("symlog", linthresh=1e-3)
    ax[1, 0].set_ylabel("F_ext [mN]")
    ax[1, 0].set_xlabel("t [ms]")
    ax[0, 0].set_title("all controllers, seed 0")
    save_figure(fig, out / "compare_controllers.png")
    figs.append({"file": "compare_controllers.png", "caption": "D_2 - D_0 and F_ext of every controller (symlog), "
                 "seed 0; where two controllers coincide (pd and critic) the wider line shows beneath"})
    return figs


def tables(cfg: Config, per: dict, sens: dict | None, seeds: list[int]) -> list[dict[str, Any]]:
    """Table 1 of paper 1 (the cost J of every controller over the seeds) and the sensitivity count."""
    u = cfg.cost.units
    rows = []
    for k in per:
        c = per[k]["cost"]
        rows.append([k, PAPER_TABLE1.get(k), c["mean"], c["std"], per[k]["cost_all_units"]["mm_ms_newton"]["mean"],
                     per[k]["captured_fraction"], per[k]["capture_time_s"]["mean"], per[k]["peak_force_N"]["mean"],
                     per[k]["force_tv_N"]["mean"]])
    tables = [{"title": f"Table 1, paper 1: cost J of Eq. (6.1) (Q = {cfg.cost.Q:g}, R = {cfg.cost.R:g}, "
                        f"0-{cfg.sim.duration * 1e3:g} ms), {len(seeds)} seeds; J in {COST_UNITS[u]}",
               "columns": ["controller", "paper J", "J mean", "J std", "J (mm, ms, N)", "captured frac.",
                           "capture t [s]", "peak |F_ext| [N]", "TV(F_ext) [N]"],
               "rows": rows}]
    if sens is not None:
        tables.append({"title": "Sensitivity: combinations of unstated choices giving PD > robust > critic",
                       "columns": ["combinations", "with paper ordering (any cost units)"],
                       "rows": [[sens["n_combinations"], sens["n_paper_ordering"]]]})
    return tables
