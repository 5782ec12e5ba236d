"""Experiment ``drift``: paper 2's drift measurement, prediction and reconstruction, on simulated and real data.

Three parts:

1. Estimation accuracy on simulated sequences with exact ground truth, per scenario
   (no manipulation, particles pushed, a region rewritten, a lattice, a large jump) and per
   method: ours, the paper's method as printed (integer pixels, mean and threshold), and the
   whole-image references scikit-image ``phase_cross_correlation`` (upsample 20) and OpenCV
   ``phaseCorrelate``.
2. Real data (``../shared/data/afm``): drift of each multi-frame sequence with scores that need
   no ground truth: closure (direct ``i -> i + k`` against the summed steps), agreement across
   channels (trace/retrace, Height/Height Sensor), residual RMS of the frame difference before
   and after registration (Fig. 9, paper 2).
3. Prediction over an 8-hour simulated series imaged every 256 s (Sec. IV, paper 2): our
   measurement on the simulated images, then the NN predictor (with and without temperature)
   and the baselines, errors beside the paper's 1.62 nm mean and 6.88 nm peak (Fig. 10), and
   the sinc reconstruction (Fig. 11).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.experiments.drift.claims import check_claims
from nanoctl.experiments.drift.config import (METHODS, NAME, PAPER_MEAN_NM, PAPER_PEAK_NM, PAPER_SECONDS_PER_FRAME,
                                              QUICK, SCENARIOS, TEXTURE_CASES, TEXTURE_IMAGES, Config, EstimationCfg,
                                              PredictionCfg, RealCfg)
from nanoctl.experiments.drift.estimation import run_estimation
from nanoctl.experiments.drift.figures import plot_fig7, plot_fig9, plot_fig10_11, tables, write_figures
from nanoctl.experiments.drift.prediction import run_prediction
from nanoctl.experiments.drift.real import REAL, run_real, run_real_texture
from nanoctl.experiments.drift.score import drift_errors, residual_rms
from nanoctl.experiments.registry import describe

TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

__all__ = ["NAME", "TITLE", "PAPER", "PLANTS", "CONTROLLERS", "check_claims", "METHODS", "PAPER_MEAN_NM",
           "PAPER_PEAK_NM", "PAPER_SECONDS_PER_FRAME", "QUICK", "SCENARIOS", "TEXTURE_CASES", "TEXTURE_IMAGES",
           "Config", "EstimationCfg", "PredictionCfg", "RealCfg", "run_estimation", "plot_fig10_11", "plot_fig7",
           "plot_fig9", "tables", "write_figures", "run_prediction", "REAL", "run_real", "run_real_texture",
           "drift_errors", "residual_rms", "run"]


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the three parts and return the summary (see the module docstring)."""
    out = Path(out)
    ss = np.random.SeedSequence(seed)
    kids = ss.spawn(len(cfg.estimation.scenarios) + 1)
    est, timing, f = run_estimation(cfg.estimation, [np.random.default_rng(k) for k in kids[:-1]], out, progress)
    real, real_notes, fig9 = run_real(cfg.real, out, progress)
    texture = run_real_texture(cfg.real, [np.random.default_rng(k) for k in ss.spawn(len(TEXTURE_IMAGES))], progress)
    pr = run_prediction(cfg.prediction, np.random.default_rng(kids[-1]), progress)

    figures = write_figures(out, f, fig9, pr)
    claims = check_claims(cfg, est, texture, pr, timing)

    summary: dict[str, Any] = {
        "estimation": est,
        "real_data": real,
        "real_texture": texture,
        "prediction": {**pr["methods"], "paper": {"mean_error_nm": PAPER_MEAN_NM, "peak_error_nm": PAPER_PEAK_NM},
                       "n_frames": pr["n_frames"], "measurement_error_mean_nm": pr["measurement_error_mean_nm"],
                       "measurement_error_max_nm": pr["measurement_error_max_nm"],
                       "frames_without_number": pr["frames_without_number"]},
        "claims": claims,
        "tables": tables(cfg, est, pr, real, texture),
        "figures": figures,
        "notes": real_notes + [
            "Errors are Euclidean norms of (dy, dx) per frame pair (mean, max) and of the cumulative drift at the "
            "last frame (final). Whole-image references (skimage, OpenCV) are run frame to frame and summed.",
            "Prediction errors are on x (as in Fig. 10, paper 2), against the measured drift (the paper's "
            "definition) and against the simulated truth.",
        ],
    }
    return summary
