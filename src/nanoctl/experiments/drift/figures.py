"""Figures and tables of the ``drift`` experiment (Figs. 7, 9, 10, 11, paper 2).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.drift.reconstruction import sinc_reconstruct
from nanoctl.experiments.drift.config import PAPER_MEAN_NM, PAPER_PEAK_NM, Config


def plot_fig7(out: Path, name: str, r, frames: np.ndarray) -> str:
    from nanoctl.experiments.plotting import new_figure, save_figure

    k = max(range(1, len(r.pairs)), key=lambda i: (r.pairs[i].n_rejected if r.pairs[i] else -1))
    pr = r.pairs[k]
    fig, ax = new_figure(1, 2, width=8.0, height=3.8)
    c, v = pr.centres, pr.vectors
    ok = np.isfinite(v[:, 0])
    img = frames[k]
    R, C = img.shape
    for a, mask, title in ((ax[0, 0], ok, "(a) before noise cancellation"), (ax[0, 1], pr.inliers, "(b) after")):
        # the frame under its vectors (Fig. 7, paper 2 draws them over the image)
        a.imshow(img, cmap="gray", extent=(-0.5, C - 0.5, R - 0.5, -0.5), interpolation="nearest")
        a.quiver(c[mask, 1], c[mask, 0], v[mask, 1], v[mask, 0], angles="xy", scale_units="xy", scale=0.2,
                 color="C1", width=0.006)
        bad = ok & ~mask
        if np.any(bad):
            a.plot(c[bad, 1], c[bad, 0], "x", color="C3", ms=5)
        a.set_xlim(-0.5, C - 0.5)
        a.set_ylim(R - 0.5, -0.5)
        a.set_aspect("equal")
        a.set_xlabel("column [px]")
        a.set_ylabel("row [px]")
        a.set_title(f"{title}, scenario '{name}', frame {k}", fontsize=8)
    save_figure(fig, out / "fig7_vectors.png")
    return "fig7_vectors.png"


def plot_fig9(out: Path, fig9) -> str:
    from scipy.ndimage import shift as nd_shift

    from nanoctl.experiments.plotting import new_figure, save_figure

    name, f0, fk, d, k = fig9
    fig, ax = new_figure(1, 3, width=9.0, height=3.2)
    reg = nd_shift(fk, -d, order=1, mode="nearest")
    for a, img, title in ((ax[0, 0], f0, "reference frame"), (ax[0, 1], fk, f"frame {k} (drifted)"),
                          (ax[0, 2], reg, f"frame {k} compensated")):
        a.imshow(img, cmap="afmhot", aspect="auto")
        a.set_title(f"{name}: {title}", fontsize=8)
        a.set_xticks([])
        a.set_yticks([])
    save_figure(fig, out / "fig9_compensation.png")
    return "fig9_compensation.png"


def plot_fig10_11(out: Path, pr: dict) -> list[str]:
    from nanoctl.experiments.plotting import new_figure, save_figure

    t_h = pr["t"] / 3600
    fig, ax = new_figure(2, 1, width=7.0, height=2.6)
    ax[0, 0].plot(t_h, pr["x_meas"] * 1e9, "k.", ms=4, label="measured (block phase correlation)")
    ax[0, 0].plot(t_h, pr["series"]["nn"] * 1e9, "-", lw=1, label="NN prediction")
    ax[0, 0].set_ylabel("x drift [nm]")
    ax[0, 0].legend(fontsize=7)
    for name in ("nn", "nn_temperature", "kalman_cv", "constant_velocity"):
        ax[1, 0].plot(t_h[20:], (pr["series"][name][20:] - pr["x_meas"][20:]) * 1e9, lw=1, label=name)
    ax[1, 0].axhline(PAPER_PEAK_NM, color="0.6", ls=":", lw=1)
    ax[1, 0].axhline(-PAPER_PEAK_NM, color="0.6", ls=":", lw=1, label="paper's peak error")
    ax[1, 0].set_xlabel("time [h]")
    ax[1, 0].set_ylabel("prediction error [nm]")
    ax[1, 0].legend(fontsize=7, ncol=3)
    save_figure(fig, out / "fig10_prediction.png")
    # Fig. 11: continuous drift through measurements and the predicted next sample
    t = pr["t"]
    m = min(t.size, 30)
    ts = t[-m:]
    ds = pr["x_meas"][-m:]
    dt = float(np.median(np.diff(ts)))
    nxt = pr["series"]["nn"][-1] if np.isfinite(pr["series"]["nn"][-1]) else ds[-1]
    ta, da = np.append(ts, ts[-1] + dt), np.append(ds, nxt)
    te = np.linspace(ta[0], ta[-1], 30 * ta.size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec, _ = sinc_reconstruct(te, ta, da, interval_s=dt)
        rec_p, _ = sinc_reconstruct(te, ta, da, interval_s=dt, detrend=False)
    fig, ax = new_figure(1, 1, width=7.0, height=3.0)
    a = ax[0, 0]
    a.plot(te / 3600, rec[:, 0] * 1e9, "-", label="sinc reconstruction (ours, detrended)")
    a.plot(te / 3600, rec_p[:, 0] * 1e9, "--", lw=0.8, label="Eq. (12) as printed")
    a.plot(ts / 3600, ds * 1e9, "ko", ms=3, label="measured")
    a.plot(ta[-1:] / 3600, da[-1:] * 1e9, "r^", label="predicted next")
    a.set_xlabel("time [h]")
    a.set_ylabel("x drift [nm]")
    a.legend(fontsize=7)
    save_figure(fig, out / "fig11_reconstruction.png")
    return ["fig10_prediction.png", "fig11_reconstruction.png"]


def write_figures(out: Path, f: dict[str, Any], fig9, pr: dict[str, Any]) -> list[dict[str, str]]:
    """Figs. 7, 9, 10 and 11 of paper 2 from the three parts' results; the figure list."""
    figures = []
    if "fig7" in f:
        figures.append({"file": plot_fig7(out, *f["fig7"]), "caption": "Block motion vectors before and after "
                        "rejection on a simulated frame pair with pushed particles, drawn over the frame; x: rejected "
                        "blocks (Fig. 7, paper 2)."})
    if fig9 is not None:
        figures.append({"file": plot_fig9(out, fig9), "caption": f"Real data ({fig9[0]}): reference frame, drifted "
                        "frame, and the drifted frame compensated by our measured drift (Fig. 9, paper 2)."})
    f10, f11 = plot_fig10_11(out, pr)
    figures.append({"file": f10, "caption": "Measured x drift and NN one-step predictions over the simulated "
                    "series imaged every 256 s, and prediction errors of each method (Fig. 10, paper 2)."})
    figures.append({"file": f11, "caption": "Continuous drift from the sinc reconstruction through the last "
                    "measurements and the predicted next sample, ours and Eq. (12) as printed (Fig. 11, paper 2)."})
    return figures


def tables(cfg: Config, est: dict, pr: dict, real: dict, texture: dict) -> list[dict[str, Any]]:
    """Estimation per scenario and method, prediction per method, the real data and the real-texture shifts."""
    rows = []
    for sc, res in est.items():
        for m, e in res.items():
            ms = e["seconds_per_frame"]
            rows.append([sc, m] + [x if x is not None else "-" for x in
                                   (e["mean_error_px"], e["max_error_px"], e["final_error_px"])]
                        + [e["frames_without_number"], 1e3 * ms if np.isfinite(ms) else "-"])
    tables = [{"title": "Drift estimation on simulated sequences (errors in px; frame to frame and cumulative; "
                        "ms per frame after an untimed warm-up call that compiles the kernels; '-': no frame with a "
                        "number, or not timed)",
               "columns": ["scenario", "method", "mean", "max", "final", "frames without number", "ms per frame"],
               "rows": rows}]
    prow = [[m, v["mean_error_nm"], v["peak_error_nm"], v["mean_error_vs_truth_nm"], v["peak_error_vs_truth_nm"]]
            for m, v in pr["methods"].items()]
    prow.append(["paper (NN, real AFM)", PAPER_MEAN_NM, PAPER_PEAK_NM, None, None])
    tables.append({"title": f"One-step x-drift prediction over {cfg.prediction.hours:g} h every "
                            f"{cfg.prediction.interval_s:g} s (nm; after the first 20 measurements)",
                   "columns": ["method", "mean vs measured", "peak vs measured", "mean vs truth", "peak vs truth"],
                   "rows": prow})
    if real:
        tables.append({"title": "Real data: drift and scores without ground truth",
                       "columns": ["sequence", "frames", "with number (ours)", "with number (paper)",
                                   "final drift (dy, dx) px", "closure mean px", "closure max px",
                                   "channel agreement px", "residual RMS before", "after"],
                       "rows": [[n, e["frames"], e["with_number"], e["paper_with_number"], e.get("final_drift_px"),
                                 e.get("closure_mean_px"), e.get("closure_max_px"), e.get("channel_agreement_px"),
                                 e.get("residual_rms_before"), e.get("residual_rms_after")] for n, e in real.items()]})

    if texture:
        tables.append({"title": f"Sequences of {cfg.real.texture_frames} frames made from real images by exact "
                                "sub-pixel shifts: cumulative error against the truth (px)",
                       "columns": ["image", "case", "ours mean", "ours max", "ours frames without number",
                                   "skimage (each vs frame 0) mean", "skimage max"],
                       "rows": [[n, c, v["ours_mean_px"], v["ours_max_px"], v["ours_frames_without_number"],
                                 v["skimage_mean_px"], v["skimage_max_px"]]
                                for n, cases in texture.items() for c, v in cases.items()]})
    return tables
