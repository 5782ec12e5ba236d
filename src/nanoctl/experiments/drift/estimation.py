"""Part 1 of the ``drift`` experiment: estimation accuracy on simulated sequences with exact ground truth, per
scenario and per method (ours, the paper's as printed, scikit-image, OpenCV).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.drift.estimate import PAPER_PARAMS, EstimatorParams, estimate_sequence
from nanoctl.drift.simulate import DriftModel, simulate_sequence
from nanoctl.errors import ConfigError
from nanoctl.experiments.drift.config import METHODS, SCENARIOS, EstimationCfg
from nanoctl.experiments.drift.score import drift_errors


def _references(frames: np.ndarray, method: str) -> np.ndarray:
    """Cumulative drift (dy, dx) [px] by a whole-image reference method over consecutive frames."""
    K = frames.shape[0]
    steps = np.zeros((K, 2))
    frames = (frames - frames.mean()) / (frames.std() or 1.0)  # heights in m are ~1e-9: OpenCV needs O(1)
    if method == "skimage":
        from skimage.registration import phase_cross_correlation

        for k in range(1, K):
            s, _, _ = phase_cross_correlation(frames[k], frames[k - 1], upsample_factor=20)
            steps[k] = s  # the shift registering frame k-1 onto frame k: the feature displacement
    else:
        import cv2

        win = cv2.createHanningWindow(frames.shape[1:][::-1], cv2.CV_64F)
        for k in range(1, K):
            (sx, sy), _ = cv2.phaseCorrelate(frames[k - 1], frames[k], win)
            steps[k] = (sy, sx)
    return np.cumsum(steps, axis=0)


def _scenario(rng: np.random.Generator, cfg: EstimationCfg, name: str):
    px = cfg.pixel_nm * 1e-9
    v = tuple(x * 1e-9 for x in cfg.velocity_nm_s)
    kw: dict[str, Any] = dict(n_frames=cfg.n_frames, interval_s=cfg.interval_s, shape=(cfg.image_px, cfg.image_px),
                              pixel_size=(px, px), noise=cfg.noise_nm * 1e-9, line_noise=cfg.line_noise_nm * 1e-9,
                              drift=DriftModel(kind="varying", velocity=v, amplitude=0.02e-9), margin=cfg.image_px // 2)
    if name == "none":
        return simulate_sequence(rng, surface="particles", **kw)
    if name == "pushed":
        return simulate_sequence(rng, surface="particles", manipulation="push", **kw)
    if name == "rewritten":
        return simulate_sequence(rng, surface="particles", manipulation="rewrite", **kw)
    if name == "lattice":
        return simulate_sequence(rng, surface="lattice", **kw)
    if name == "large_jump":
        kw["margin"] = cfg.image_px // 2 + int(max(abs(x) for x in cfg.jump_px))
        return simulate_sequence(rng, surface="particles", jump_px=tuple(cfg.jump_px),
                                 jump_frame=cfg.n_frames // 2, **kw)
    raise ConfigError(f"unknown scenario {name!r}; allowed: {', '.join(SCENARIOS)}")


def run_estimation(cfg: EstimationCfg, rng_seq, out: Path, progress) -> tuple[dict, list, dict]:
    results: dict[str, dict] = {}
    fields: dict[str, Any] = {}
    timing = []
    with progress.bar(len(cfg.scenarios), "drift estimation") as bar:
        for name, rng in zip(cfg.scenarios, rng_seq):
            seq = _scenario(rng, cfg, name)
            res: dict[str, Any] = {}
            if not timing:
                # warm-up, untimed: the first call compiles the kernels (seconds), which is not time per frame
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    for method in METHODS:
                        if method in ("ours", "paper"):
                            estimate_sequence(seq.frames[:3], EstimatorParams() if method == "ours" else PAPER_PARAMS)
                        else:
                            _references(seq.frames[:3], method)
            for method in METHODS:
                t0 = time.perf_counter()
                if method in ("ours", "paper"):
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        r = estimate_sequence(seq.frames, EstimatorParams() if method == "ours" else PAPER_PARAMS)
                    est = r.drift
                    if method == "ours":
                        fields.setdefault("fig7", (name, r, seq.frames))
                        if name == "pushed":
                            fields["fig7"] = (name, r, seq.frames)
                else:
                    est = _references(seq.frames, method)
                dt = (time.perf_counter() - t0) / (seq.frames.shape[0] - 1)
                timing.append((method, dt))
                res[method] = {**drift_errors(est, seq.drift_px), "seconds_per_frame": dt}
            if name == "none":
                # the same pipeline on the height itself (mean removed) instead of the gradient of Eq. (2)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = estimate_sequence(seq.frames, EstimatorParams(gradient="none"))
                res["ours_height"] = {**drift_errors(r.drift, seq.drift_px), "seconds_per_frame": float("nan")}
            results[name] = res
            bar.update(1)
    return results, timing, fields
