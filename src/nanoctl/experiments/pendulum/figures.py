"""Outputs of the ``pendulum`` experiment: trial-0 trajectories, the figures, the tables and the notes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nanoctl.experiments.pendulum.config import Config
from nanoctl.experiments.pendulum.setup import wrap_to_pi
from nanoctl.sim.trajectory import Trajectory


def trajectory_of(res: dict, seed: int) -> Trajectory:
    n = res["U"].shape[0]
    sig = {"theta": res["X"][:n, 0], "omega": res["X"][:n, 1], "F": res["U"][:, 0]}
    units = {"theta": "rad", "omega": "rad/s", "F": "N m"}
    if "J" in res:
        sig.update({"J_hat": res["J"], "cost_r": res["r"], "bellman_error": res["ec"], "e_n": res["En"][:, 0],
                    "theta_hat": res["Xhat"][:, 0], "omega_hat": res["Xhat"][:, 1],
                    "norm_Wa": res["norms"][:, 0], "norm_Wc": res["norms"][:, 1], "norm_Wo": res["norms"][:, 2]})
        units.update({"J_hat": "1", "cost_r": "1", "bellman_error": "1", "e_n": "rad", "theta_hat": "rad",
                      "omega_hat": "rad/s", "norm_Wa": "1", "norm_Wc": "1", "norm_Wo": "1"})
    return Trajectory(t=res["t"][:n], signals=sig, units=units, status="diverged" if res["diverged"] else "ok",
                      message=(f"diverged at step {n}" if res["diverged"] else ""), seed=seed)


def write_figures(out: Path, kept: dict[str, dict], opt, cfg: Config, sweep: dict) -> list[dict]:
    from nanoctl.experiments.plotting import new_figure, save_figure

    figs = []
    for key, fname, title in [("state_feedback", "fig3_state_feedback.png", "state feedback"),
                              ("output_feedback", "fig4_output_feedback.png", "output feedback")]:
        fig, ax = new_figure(2, 1)
        for name, style in [(key, "-"), (f"{key}_tracking", "-."), (f"{key}_as_printed", "--")]:
            r = kept[name]
            ax[0, 0].plot(r["t"], wrap_to_pi(r["X"][:, 0]), style, label=name)
            ax[1, 0].plot(r["t"], r["X"][:, 1], style, label=name)
        if key == "output_feedback":
            r = kept[key]
            ax[1, 0].plot(r["t"][:-1], r["Xhat"][:, 1], ":", label="omega estimate (observer)")
        ax[0, 0].set_ylabel("theta [rad]")
        ax[1, 0].set_ylabel("omega [rad/s]")
        ax[1, 0].set_ylim(-8, 8)  # the printed scheme's divergence would flatten the rest
        ax[1, 0].set_xlabel("t [s]")
        fig.suptitle(f"Pendulum, {title} (trial 0; as printed dashed, cut where it diverged)", fontsize=10)
        ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax[1, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        save_figure(fig, out / fname)
        figs.append({"file": fname, "caption": f"Paper 5 Fig. {3 if key == 'state_feedback' else 4} analogue: {title}, "
                     "theta and omega against time: working design, previous variant (dash-dot) and the scheme as printed (dashed)."})
    fig, ax = new_figure(3, 1)
    for name in ("state_feedback_tracking", "state_feedback_as_printed"):
        r = kept[name]
        ax[0, 0].plot(r["t"][:-1], r["J"], label=name)
        ax[1, 0].semilogy(r["t"][:-1], np.maximum(r["norms"][:, 0], 1e-12), label=name)
        ax[2, 0].semilogy(r["t"][:-1], np.maximum(r["norms"][:, 1], 1e-12), label=name)
    ax[0, 0].set_ylabel("critic J_hat [1]")
    ax[1, 0].set_ylabel("|W_a| [1]")
    ax[2, 0].set_ylabel("|W_c| [1]")
    ax[2, 0].set_xlabel("t [s]")
    ax[0, 0].set_ylim(-50, 50)
    ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "learning.png")
    figs.append({"file": "learning.png", "caption": "Critic output J_hat and weight norms, trial 0: the printed critic "
                 "update (24) blows up, the residual-gradient one settles."})
    fig, ax = new_figure(2, 1)
    t_opt = np.arange(opt.X.shape[0]) * cfg.dt
    # The swing-up is mirror-symmetric: show the optimum on the side the learning controller took.
    sf_th = wrap_to_pi(kept["state_feedback"]["X"][:, 0])
    opt_th = wrap_to_pi(opt.X[:, 0])
    sgn = -1.0 if (np.sign(sf_th[len(sf_th) // 10]) != np.sign(opt_th[len(opt_th) // 10])) else 1.0
    lab = "optimum (iLQR, known model)" + (", mirrored" if sgn < 0 else "")
    ax[0, 0].plot(t_opt, sgn * opt_th, "k-", label=lab)
    ax[1, 0].plot(t_opt[:-1], sgn * opt.U[:, 0], "k-", label=lab)
    for name in ("state_feedback", "output_feedback", "state_feedback_tracking", "lqr"):
        r = kept[name]
        ax[0, 0].plot(r["t"], wrap_to_pi(r["X"][:, 0]), label=name)
        ax[1, 0].plot(r["t"][:-1], r["U"][:, 0], label=name)
    ax[0, 0].set_ylabel("theta [rad]")
    ax[1, 0].set_ylabel("F [N m]")
    ax[1, 0].set_xlabel("t [s]")
    ax[0, 0].set_xlim(0, min(cfg.duration_s, 8))
    ax[1, 0].set_xlim(0, min(cfg.duration_s, 8))
    ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "optimum.png")
    figs.append({"file": "optimum.png", "caption": "The learning controllers against the known-model optimum "
                 f"(|F| <= {cfg.torque_bound:g} N m), first seconds of trial 0."})
    fig, ax = new_figure(1, 1)
    labels = [("none" if b <= 0 else f"{b:g}") for b in cfg.torque_sweep]
    xs = np.arange(len(labels))
    names = list(next(iter(sweep.values())).keys()) if sweep else []
    for j, name in enumerate(names):
        ax[0, 0].bar(xs + (j - len(names) / 2) * 0.8 / max(len(names), 1), [sweep[b][name] for b in cfg.torque_sweep],
                     width=0.8 / max(len(names), 1), label=name)
    ax[0, 0].set_xticks(xs, labels)
    ax[0, 0].set_xlabel("torque bound |F| [N m]")
    ax[0, 0].set_ylabel(f"successes of {cfg.sweep_trials}")
    ax[0, 0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, out / "torque_sweep.png")
    figs.append({"file": "torque_sweep.png", "caption": "Successes against the torque bound (no tracking design lifts "
                 "the pendulum at 2 N m < m g l = 4.9 N m: that needs energy pumping)."})
    return figs


def notes(cfg: Config, opt, timing: dict, gains: dict, caught: list[str]) -> list[str]:
    """The success definition (first), the optimum's convergence, the compute time and the gain conditions."""
    return [
        "Success: the wrapped angle stays below "
        f"{cfg.success_tol_rad} rad from some step on to the end of the {cfg.duration_s:g} s run, with at least "
        f"{cfg.hold_s:g} s of hold, and the run did not diverge.",
        f"Optimum: iLQR of the charged cost (wrapped angle) on the noise-free model from theta = pi, best of "
        f"{opt.starts} starts (start {opt.best_start}), {opt.iterations} iterations, converged = {opt.converged}, "
        f"cost {opt.cost:.6g}.",
        "Model-learning critic, per sample (one trial alone): "
        + "; ".join(f"{k} {v['step_time_ms_mean']:.3g} ms mean, {v['step_time_ms_first_s']:.3g} ms over the first "
                    f"second, of the {v['sample_time_ms']:.3g} ms sample" for k, v in timing.items()),
        "Gain conditions: " + gains["state_feedback"]["reason"] + "; for paper 5's scheme: "
        + ("; ".join(caught) if caught else "none violated"),
    ]


def tables(cfg: Config, rows: dict, sweep: dict, ablation: dict, ablation_tracking: dict, gains: dict) -> list[dict]:
    """Per controller, the torque-bound sweep, the two ablations and the gain conditions."""
    return [
        {"title": "Per controller (same trials, same noise)",
         "columns": ["controller", "successes", "diverged", "cost (2), mean", "cost (2), worst", "cost_total, mean",
                     "ratio to optimum", "settle time [s]"],
         "rows": [[k, f"{v['successes']}/{v['trials']}" if v["successes"] is not None else "-", v["diverged"],
                   v["cost"], v["cost_worst"], v["cost_total"], v["cost_ratio_to_optimum"], v["settle_time_s_mean"]]
                  for k, v in rows.items()]},
        {"title": f"Successes of {cfg.sweep_trials} against the torque bound (0 = none)",
         "columns": ["|F| bound [N m]"] + list(next(iter(sweep.values())).keys()),
         "rows": [[("none" if b <= 0 else b)] + list(v.values()) for b, v in sweep.items()]},
        {"title": f"Ablation of the working model-learning critic ({cfg.sweep_trials} trials each, "
                  f"|F| <= {cfg.torque_bound:g} N m)",
         "columns": ["variant", "change", "successes", "diverged", "cost_total, mean", "ratio to optimum"],
         "rows": [[k, v["change"], f"{v['successes']}/{cfg.sweep_trials}", v["diverged"], v["cost_total"],
                   v["cost_ratio_to_optimum"]] for k, v in ablation.items()]},
        {"title": f"Ablation of the previous working variant ({cfg.sweep_trials} trials each, "
                  f"|F| <= {cfg.torque_bound:g} N m): one departure undone at a time",
         "columns": ["variant", "change", "successes", "diverged", "cost_total, mean"],
         "rows": [[k, v["change"], f"{v['successes']}/{cfg.sweep_trials}", v["diverged"], v["cost_total"]]
                  for k, v in ablation_tracking.items()]},
        {"title": "Gain conditions (Theorems 1, 2, paper 5) of paper 5's scheme, worst case |phi|^2 = n hidden units",
         "columns": ["configuration", "g_min", "g_max"]
         + [c["equation"] for c in gains["state_feedback_tracking"]["theorem1"]] + ["Eq. (53)", "Eq. (54)"],
         "rows": [[k, v["g_min"], v["g_max"]] + [c["holds"] for c in v["theorem1"]]
                  + [c["holds"] for c in v["theorem2"] if c["equation"] in ("Eq. (53)", "Eq. (54)")]
                  for k, v in gains.items() if v["applies"]]},
    ]
