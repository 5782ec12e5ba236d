"""Outputs of the ``two_link`` experiment: trial-0 trajectories, the Fig. 6-7 analogues, the learned gravity, the
tables and the notes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.experiments.two_link.config import Config
from nanoctl.plants.two_link import TwoLinkParams, two_link_gravity
from nanoctl.sim.trajectory import Trajectory


def _g3(v: float | None) -> str | None:
    """A ratio to 3 significant digits for the tables (None stays None)."""
    return None if v is None else f"{v:.3g}"


def write_outputs(out: Path, kept: dict, *, seed: int) -> list[dict[str, str]]:
    """Trial 0 of every controller as netCDF, the Fig. 6-7 analogues and the learned gravity; the figure list."""
    from nanoctl.experiments.plotting import new_figure, save_figure

    p = TwoLinkParams().as_array()
    for nm, res in kept.items():
        k = res["U"].shape[0]
        Trajectory(t=res["t"][:k], signals={"q": res["X"][:k, :2], "dq": res["X"][:k, 2:], "tau": res["U"]},
                   units={"q": "rad", "dq": "rad/s", "tau": "N m"}, seed=seed).to_netcdf(out / f"trial0_{nm}.nc")
    figs = []
    for nm, fname, num in [("state_feedback", "fig6_state_feedback.png", 6), ("output_feedback", "fig7_output_feedback.png", 7)]:
        fig, ax = new_figure(2, 1)
        for key, style in [(nm, "-"), (f"{nm}_tracking", "-."), (f"{nm}_as_printed", "--"), ("optimum", ":")]:
            if key not in kept:
                continue
            r = kept[key]
            ax[0, 0].plot(r["t"], np.rad2deg(r["X"][:, 0]), style, label=f"q1 {key}")
            ax[0, 0].plot(r["t"], np.rad2deg(r["X"][:, 1]), style, label=f"q2 {key}")
            ax[1, 0].plot(r["t"][:-1], r["U"][:, 0], style, label=f"tau1 {key}")
            ax[1, 0].plot(r["t"][:-1], r["U"][:, 1], style, label=f"tau2 {key}")
        ax[0, 0].axhline(0.0, color="k", lw=0.8, ls="--", label="desired")
        ax[0, 0].set_ylabel("q [deg] (symlog)")
        ax[0, 0].set_yscale("symlog", linthresh=1.0)  # the as-printed arm falls to ~170 deg, ours stays within 10
        ax[1, 0].set_ylabel("tau [N m]")
        ax[1, 0].set_xlabel("t [s]")
        ax[0, 0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax[1, 0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        save_figure(fig, out / fname)
        figs.append({"file": fname, "caption": f"Paper 5 Fig. {num} analogue: joint angles and torques, trial 0 "
                     "(our working design solid, previous variant dash-dot, as printed dashed, optimum dotted)."})
    # Our design's learned gravity against the true G(q) (trial 0, first 50 ms).
    fig, ax = new_figure(1, 1)
    k50 = min(50, kept["state_feedback"]["U"].shape[0])
    for nm, style in (("state_feedback", "-"), ("output_feedback", "--")):
        r = kept[nm]
        G = np.array([two_link_gravity(x[:2], p) for x in r["Xhat"][:k50]])
        for j in range(2):
            ax[0, 0].plot(1e3 * r["t"][:k50], r["G_hat"][:k50, j], style, label=f"G_hat{j + 1} {nm}")
            ax[0, 0].plot(1e3 * r["t"][:k50], r["U"][:k50, j], style, lw=0.6, label=f"tau{j + 1} {nm}")
        if nm == "state_feedback":
            for j in range(2):
                ax[0, 0].plot(1e3 * r["t"][:k50], G[:, j], "k:", label=f"G{j + 1}(q) true")
    ax[0, 0].set_xlabel("t [ms]")
    ax[0, 0].set_ylabel("torque [N m]")
    ax[0, 0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "gravity_learned.png")
    figs.append({"file": "gravity_learned.png", "caption": "Our design's learned gravity G_hat(q) = -B^-1 (c + A_q q) "
                 "and applied torque against the true G(q), trial 0, first 50 ms."})
    return figs


def tables(cfg: Config, rows: dict, ablation: dict) -> list[dict[str, Any]]:
    """The per-controller table and the ablation table of our design."""
    return [{"title": "Per controller (same trials, same disturbance)",
             "columns": ["controller", "settled", "settling time [s]", "final error [deg]", "cost (2)",
                         "cost beyond gravity", "ratio to optimum", "ratio to free optimum"],
             "rows": [[k, f"{v['settled']}/{v['trials']}", v["settling_time_s"], v["final_error_deg"], v["cost"],
                       v["cost_beyond_gravity"], _g3(v["cost_ratio_to_optimum"]), _g3(v["cost_ratio_to_free_optimum"])]
                      for k, v in rows.items()]},
            {"title": f"Ablation of our design ({cfg.trials} trials each, the same trials)",
             "columns": ["variant", "settled", "settling time [s]", "cost beyond gravity", "band-penalised cost",
                         "ratio to optimum"],
             "rows": [[k, f"{v['settled']}/{v['trials']}", v["settling_time_s"], v["cost_beyond_gravity"],
                       v["cost_band"], _g3(v["cost_ratio_to_optimum"])] for k, v in ablation.items()]}]


def notes(cfg: Config, rows: dict, timing: dict, learned: dict, caught: list[str]) -> list[str]:
    """The optima's convergence, our design's compute time and the gain-condition warnings."""
    o = rows.get("optimum")
    return [(f"Optimum (band by {o['band']['settle_by_s']:.4g} s): iLQR, {o['iterations']} iterations at the last "
             f"weight, converged and band held = {o['converged']}; weights tried {o['band']['weights_tried']}.")
            if o else "No band optimum: a working design did not settle.",
            f"Free optimum: {rows['optimum_free']['iterations']} iterations, converged = "
            f"{rows['optimum_free']['converged']}, final error {rows['optimum_free']['final_error_deg']:.3g} deg.",
            "Our design's compute time per sample (one trial alone): "
            + "; ".join(f"{k} {v['step_time_ms_mean']:.3g} ms mean, first sample {v['step_time_ms_first']:.3g} ms, "
                        f"{learned[k]['critic_recomputations']} critic recomputations (trial 0)"
                        for k, v in timing.items())
            + f" (sample time {1e3 * cfg.dt:g} ms).",
            "Gain-condition warnings: " + ("; ".join(caught) if caught else "none")]
