"""Part 3 of the ``drift`` experiment: prediction over an 8-hour simulated series imaged every 256 s (Sec. IV,
paper 2), the NN predictor against the baselines, and the sinc reconstruction.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from nanoctl.drift.estimate import estimate_sequence
from nanoctl.drift.predictor import (ConstantVelocityPredictor, KalmanCVPredictor, LastValuePredictor, NNPredictor,
                                     one_step_predictions)
from nanoctl.drift.simulate import DriftModel, simulate_sequence
from nanoctl.errors import ConfigError
from nanoctl.experiments.drift.config import PredictionCfg


def run_prediction(cfg: PredictionCfg, rng: np.random.Generator, progress) -> dict[str, Any]:
    n = int(cfg.hours * 3600 / cfg.interval_s) + 1
    px = cfg.pixel_nm * 1e-9
    model = DriftModel(kind="varying", velocity=tuple(v * 1e-9 for v in cfg.velocity_nm_s),
                       amplitude=cfg.amplitude_nm_s * 1e-9, period=cfg.period_s)
    seq = simulate_sequence(rng, n_frames=n, interval_s=cfg.interval_s, surface="texture", drift=model,
                            shape=(cfg.image_px, cfg.image_px), pixel_size=(px, px), margin=cfg.image_px // 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = estimate_sequence(seq.frames)
    t = seq.t
    meas = r.drift * px  # [m] (y, x)
    ok = np.all(np.isfinite(meas), axis=1)
    x_meas = meas[ok, 1:2]
    x_true = seq.drift_m[ok, 1:2]
    tt = t[ok]
    temp = seq.temperature[ok]
    nn_kw = dict(max_nfev=cfg.nn_max_nfev, max_nfev_online=cfg.nn_max_nfev_online)
    preds = {"nn": NNPredictor(**nn_kw), "nn_temperature": NNPredictor(use_temperature=True, **nn_kw),
             "last_value": LastValuePredictor(), "constant_velocity": ConstantVelocityPredictor(),
             "kalman_cv": KalmanCVPredictor()}
    out: dict[str, Any] = {}
    series = {}
    start = 20  # errors after the offline training on the first 20 measurements (Sec. IV, paper 2)
    if tt.size <= start:
        raise ConfigError(f"prediction: only {tt.size} of {n} simulated frames got a drift value; the one-step "
                         f"errors need more than {start} (use a larger prediction.image_px or a slower drift)")
    with progress.bar(len(preds), "drift prediction") as bar:
        for name, p in preds.items():
            t0 = time.perf_counter()
            y = one_step_predictions(p, tt, x_meas, temperature=temp if name == "nn_temperature" else None)
            e = np.abs(y[start:, 0] - x_meas[start:, 0]) * 1e9
            et = np.abs(y[start:, 0] - x_true[start:, 0]) * 1e9
            out[name] = {"mean_error_nm": float(e.mean()), "peak_error_nm": float(e.max()),
                         "mean_error_vs_truth_nm": float(et.mean()), "peak_error_vs_truth_nm": float(et.max()),
                         "seconds": time.perf_counter() - t0}
            series[name] = y[:, 0]
            bar.update(1)
    meas_err = np.abs(x_meas[:, 0] - x_true[:, 0]) * 1e9
    return {"methods": out, "series": series, "t": tt, "x_meas": x_meas[:, 0], "x_true": x_true[:, 0],
            "n_frames": n, "measurement_error_mean_nm": float(meas_err.mean()),
            "measurement_error_max_nm": float(meas_err.max()), "frames_without_number": int((~ok).sum())}
