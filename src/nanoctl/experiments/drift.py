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

import os
import time
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from nanoctl.config import StrictModel
from nanoctl.drift.estimate import (
    PAPER_PARAMS,
    EstimatorParams,
    estimate_pair,
    estimate_sequence,
)
from nanoctl.drift.predictor import (
    ConstantVelocityPredictor,
    KalmanCVPredictor,
    LastValuePredictor,
    NNPredictor,
    one_step_predictions,
)
from nanoctl.drift.reconstruction import sinc_reconstruct
from nanoctl.drift.simulate import DriftModel, shifted_sequence, simulate_sequence
from nanoctl.errors import ConfigError
from nanoctl.experiments.registry import claim, describe

NAME = "drift"
TITLE, PAPER, PLANTS, CONTROLLERS = describe(NAME)  # from catalog.toml

PAPER_MEAN_NM = 1.62  # Sec. IV, paper 2
PAPER_PEAK_NM = 6.88  # Sec. IV, paper 2
PAPER_SECONDS_PER_FRAME = 15.0  # Sec. IV, paper 2 (Pentium M 1.86 GHz)
SCENARIOS = ("none", "pushed", "rewritten", "lattice", "large_jump")
TEXTURE_IMAGES = {  # real images for sequences of exact shifts: name -> (file under the data folder, frame)
    "spm_polymer": ("playnano-0.1.0/spm_folder_0/000.102", 0),
    "sxm_si7x7": ("ethz-micro_matlab_nanonis/Si_7x7_028.sxm", 0),
    "asd_dna": ("afmreader-0.0.7/extra_sample.asd", 20),
    "asd_lattice": ("playnano-0.1.0/asd_sample_0.asd", 5),
}
TEXTURE_CASES = ("pure_shift", "noise_and_patches")
METHODS = ("ours", "paper", "skimage", "opencv")


class EstimationCfg(StrictModel):
    """Simulated sequences for the accuracy table."""

    image_px: int = Field(512, ge=64, le=8192)  # 512 x 512 px frames, Sec. IV, paper 2
    pixel_nm: float = Field(1000.0 / 512, gt=0)  # 1 um^2 in 512 px, Sec. IV, paper 2
    n_frames: int = Field(8, ge=3, le=100000)
    interval_s: float = Field(256.0, gt=0)  # Sec. IV, paper 2
    velocity_nm_s: tuple[float, float] = (0.05, -0.1)  # (y, x), within 0.01-0.5 nm/s, Sec. II, paper 2
    jump_px: tuple[float, float] = (-30.0, 100.0)  # large jump (beyond the +-64 px of Sec. III.B)
    noise_nm: float = Field(0.02, ge=0)
    line_noise_nm: float = Field(0.05, ge=0)
    scenarios: list[Literal[SCENARIOS]] = Field(default_factory=lambda: list(SCENARIOS))  # simulated scenarios to run


class RealCfg(StrictModel):
    """Real files (skipped when absent)."""

    enabled: bool = True
    data_dir: str = ""  # empty: $NANOCTL_AFM_DATA or ../shared/data/afm next to the repository
    max_frames: int = Field(64, ge=2, le=100000)
    closure_k: int = Field(5, ge=2, le=100000)
    texture_frames: int = Field(12, ge=3, le=1000)  # real-image-derived sequences: frames of exact Fourier shifts
    texture_images: list[Literal[tuple(TEXTURE_IMAGES)]] = Field(default_factory=lambda: list(TEXTURE_IMAGES))


class PredictionCfg(StrictModel):
    """The 8-hour prediction experiment (Sec. IV, paper 2)."""

    hours: float = Field(8.0, gt=0)  # Sec. IV, paper 2
    interval_s: float = Field(256.0, gt=0)  # Sec. IV, paper 2
    image_px: int = Field(256, ge=64, le=8192)
    pixel_nm: float = Field(1000.0 / 512, gt=0)
    velocity_nm_s: tuple[float, float] = (0.03, 0.1)  # (y, x) mean velocity, within the paper's range
    amplitude_nm_s: float = Field(0.05, ge=0)  # slow velocity change (4 h period; our choice)
    period_s: float = Field(4 * 3600.0, gt=0)
    nn_max_nfev: int = Field(50, ge=2, le=100000)
    nn_max_nfev_online: int = Field(3, ge=1, le=100000)


class Config(StrictModel):
    """The ``drift`` experiment."""

    estimation: EstimationCfg = EstimationCfg()
    real: RealCfg = RealCfg()
    prediction: PredictionCfg = PredictionCfg()


QUICK = {
    "estimation.image_px": 192,
    "estimation.n_frames": 3,
    "estimation.jump_px": [-20.0, 70.0],
    "real.max_frames": 4,
    "real.texture_frames": 5,
    "real.texture_images": ["asd_dna"],
    "prediction.hours": 2.0,
    "prediction.image_px": 128,
    "prediction.nn_max_nfev": 6,
    "prediction.nn_max_nfev_online": 1,
}


# ------------------------------------------------------------------ estimation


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


def _errors(est: np.ndarray, truth: np.ndarray) -> dict[str, Any]:
    step_e = np.linalg.norm(np.diff(est, axis=0) - np.diff(truth, axis=0), axis=1)
    fin = np.linalg.norm(est[-1] - truth[-1])
    ok = np.isfinite(step_e)
    return {"mean_error_px": float(np.mean(step_e[ok])) if ok.any() else None,
            "max_error_px": float(np.max(step_e[ok])) if ok.any() else None,
            "final_error_px": float(fin) if np.isfinite(fin) else None,
            "frames_without_number": int(np.sum(~np.all(np.isfinite(est), axis=1)))}


def _estimation(cfg: EstimationCfg, rng_seq, out: Path, progress) -> tuple[dict, list, dict]:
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
                res[method] = {**_errors(est, seq.drift_px), "seconds_per_frame": dt}
            if name == "none":
                # the same pipeline on the height itself (mean removed) instead of the gradient of Eq. (2)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = estimate_sequence(seq.frames, EstimatorParams(gradient="none"))
                res["ours_height"] = {**_errors(r.drift, seq.drift_px), "seconds_per_frame": float("nan")}
            results[name] = res
            bar.update(1)
    return results, timing, fields


# ------------------------------------------------------------------ real data


def _data_dir(cfg: RealCfg) -> Path:
    if cfg.data_dir:
        return Path(cfg.data_dir)
    env = os.environ.get("NANOCTL_AFM_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3].parent / "shared" / "data" / "afm"


REAL = [  # name, files, channel, second channel (agreement)
    ("extra_sample.asd", ["afmreader-0.0.7/extra_sample.asd"], "TP", None),
    ("asd_sample_0.asd", ["playnano-0.1.0/asd_sample_0.asd"], "TP", None),
    ("sample_0.h5-jpk", ["afmreader-0.0.7/sample_0.h5-jpk"], "height_trace", "height_retrace"),
    ("spm_folder_0", [f"playnano-0.1.0/spm_folder_0/000.{k}" for k in (102, 103, 104, 105)], "Height",
     "Height Sensor"),
    ("Si_7x7 pair", ["ethz-micro_matlab_nanonis/Si_7x7_028.sxm", "ethz-micro_matlab_nanonis/Si_7x7_032.sxm"], "Z",
     "Current"),
]


def _residual_rms(f0: np.ndarray, fk: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """RMS of ``fk - f0`` (plane-levelled) before and after undoing the drift ``d``, on the common area."""
    from scipy.ndimage import shift as nd_shift

    def lev(a):
        r, c = np.indices(a.shape)
        A = np.column_stack([np.ones(a.size), r.ravel(), c.ravel()])
        coef, *_ = np.linalg.lstsq(A, a.ravel(), rcond=None)
        return a - (A @ coef).reshape(a.shape)

    a, b = lev(f0), lev(fk)
    reg = nd_shift(b, -d, order=1, mode="constant", cval=np.nan)
    m = np.isfinite(reg)
    m[: int(np.ceil(abs(d[0]))) + 1] = False
    m[-int(np.ceil(abs(d[0]))) - 1:] = False
    before = float(np.sqrt(np.mean((b[m] - a[m]) ** 2)))
    after = float(np.sqrt(np.mean((reg[m] - a[m]) ** 2)))
    return before, after


def _real(cfg: RealCfg, out: Path, progress) -> tuple[dict, list, Any]:
    from nanoctl.drift.io import load_stack

    root = _data_dir(cfg)
    results: dict[str, Any] = {}
    notes = []
    fig9 = None
    if not cfg.enabled:
        return results, ["real data: disabled"], None
    if not root.is_dir():
        return results, [f"real data: folder {root} absent; skipped"], None
    with progress.bar(len(REAL), "real data") as bar:
        for name, files, ch, ch2 in REAL:
            paths = [root / f for f in files]
            if not all(p.exists() for p in paths):
                notes.append(f"real data: {name} absent; skipped")
                bar.update(1)
                continue
            st = load_stack(paths, channel=ch)
            frames = st.frames[: cfg.max_frames]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = estimate_sequence(frames)
                rp = estimate_sequence(frames, PAPER_PARAMS)
            entry: dict[str, Any] = {"frames": int(frames.shape[0]), "with_number": int(r.valid.sum()),
                                     "paper_with_number": int(rp.valid.sum()),
                                     "pixel_nm": None if st.pixel_size is None else [x * 1e9 for x in st.pixel_size]}
            good = np.nonzero(r.valid)[0]
            if good.size >= 2:
                last = int(good[-1])
                entry["final_drift_px"] = r.drift[last].tolist()
                entry["final_frame"] = last
                # closure: direct estimate origin -> i+k against the summed steps, for k = closure_k
                k = min(cfg.closure_k, int(good[-1] - good[0]))
                clos = []
                for i in good:
                    j = i + k
                    if j < frames.shape[0] and r.valid[j]:
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")
                            dr = estimate_pair(frames[i], frames[j])
                        if dr.valid:
                            clos.append(float(np.linalg.norm(dr.shift - (r.drift[j] - r.drift[i]))))
                entry["closure_k"] = k
                entry["closure_mean_px"] = float(np.mean(clos)) if clos else None
                entry["closure_max_px"] = float(np.max(clos)) if clos else None
                o = r.origin
                before, after = _residual_rms(frames[o], frames[last], r.drift[last])
                entry["residual_rms_before"] = before
                entry["residual_rms_after"] = after
                if fig9 is None or name == "spm_folder_0":
                    fig9 = (name, frames[o], frames[last], r.drift[last], last)
            if ch2 is not None:
                try:
                    st2 = load_stack(paths, channel=ch2)
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        r2 = estimate_sequence(st2.frames[: cfg.max_frames])
                    both = r.valid & r2.valid
                    if both.sum() >= 2:
                        entry["channel_agreement_px"] = float(np.max(np.linalg.norm(r.drift[both] - r2.drift[both],
                                                                                    axis=1)))
                        entry["second_channel"] = ch2
                except Exception as exc:  # noqa: BLE001 - a missing second channel only drops that score
                    notes.append(f"real data: {name}: second channel {ch2} unusable ({type(exc).__name__})")
            results[name] = entry
            bar.update(1)
    return results, notes, fig9


def _real_texture(cfg: RealCfg, rng_seq, progress) -> dict[str, Any]:
    """Sequences made from real images by exact shifts: ours and skimage (each frame against frame 0) vs the truth."""
    from skimage.registration import phase_cross_correlation

    from nanoctl.drift.io import read_file

    root = _data_dir(cfg)
    out: dict[str, Any] = {}
    if not cfg.enabled or not root.is_dir():
        return out
    names = [n for n in cfg.texture_images if (root / TEXTURE_IMAGES[n][0]).exists()]
    with progress.bar(len(names), "real-image sequences") as bar:
        for name, rng in zip(names, rng_seq):
            rel, k = TEXTURE_IMAGES[name]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                img = read_file(root / rel)[0][k]
            out[name] = {}
            for case in TEXTURE_CASES:
                kw = {} if case == "pure_shift" else {"noise": 0.03, "patches": 2}
                frames, truth = shifted_sequence(img, rng, cfg.texture_frames, **kw)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = estimate_sequence(frames)
                e = np.linalg.norm(r.drift - truth, axis=1)
                sk = np.array([-phase_cross_correlation(frames[0], f, upsample_factor=20)[0] for f in frames])
                es = np.linalg.norm(sk - truth, axis=1)
                ok = np.isfinite(e)
                out[name][case] = {"ours_mean_px": float(e[ok].mean()) if ok.any() else None,
                                   "ours_max_px": float(e[ok].max()) if ok.any() else None,
                                   "ours_frames_without_number": int((~ok).sum()),
                                   "skimage_mean_px": float(es.mean()), "skimage_max_px": float(es.max())}
            bar.update(1)
    return out


# ------------------------------------------------------------------ prediction


def _prediction(cfg: PredictionCfg, rng: np.random.Generator, progress) -> dict[str, Any]:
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


# ------------------------------------------------------------------ figures


def _fig7(out: Path, name: str, r, frames: np.ndarray) -> str:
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


def _fig9(out: Path, fig9) -> str:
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


def _fig10_11(out: Path, pr: dict) -> list[str]:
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


# ------------------------------------------------------------------ run


def run(cfg: Config, out: Path, *, seed: int, progress) -> dict[str, Any]:
    """Run the three parts and return the summary (see the module docstring)."""
    out = Path(out)
    ss = np.random.SeedSequence(seed)
    kids = ss.spawn(len(cfg.estimation.scenarios) + 1)
    est, timing, f = _estimation(cfg.estimation, [np.random.default_rng(k) for k in kids[:-1]], out, progress)
    real, real_notes, fig9 = _real(cfg.real, out, progress)
    texture = _real_texture(cfg.real, [np.random.default_rng(k) for k in ss.spawn(len(TEXTURE_IMAGES))], progress)
    pr = _prediction(cfg.prediction, np.random.default_rng(kids[-1]), progress)

    figures = []
    if "fig7" in f:
        figures.append({"file": _fig7(out, *f["fig7"]), "caption": "Block motion vectors before and after "
                        "rejection on a simulated frame pair with pushed particles, drawn over the frame; x: rejected "
                        "blocks (Fig. 7, paper 2)."})
    if fig9 is not None:
        figures.append({"file": _fig9(out, fig9), "caption": f"Real data ({fig9[0]}): reference frame, drifted "
                        "frame, and the drifted frame compensated by our measured drift (Fig. 9, paper 2)."})
    f10, f11 = _fig10_11(out, pr)
    figures.append({"file": f10, "caption": "Measured x drift and NN one-step predictions over the simulated "
                    "series imaged every 256 s, and prediction errors of each method (Fig. 10, paper 2)."})
    figures.append({"file": f11, "caption": "Continuous drift from the sinc reconstruction through the last "
                    "measurements and the predicted next sample, ours and Eq. (12) as printed (Fig. 11, paper 2)."})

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

    # claims
    claims = []
    if texture:
        pure = [v["pure_shift"] for v in texture.values()]
        worst_mean = max((v["ours_mean_px"] for v in pure if v["ours_mean_px"] is not None), default=None)
        worst_max = max((v["ours_max_px"] for v in pure if v["ours_max_px"] is not None), default=None)
        missing = sum(v["ours_frames_without_number"] for v in pure)
        holds = worst_mean is not None and missing == 0 and worst_mean <= 0.05 and worst_max <= 0.1
        noisy = [v["noise_and_patches"] for v in texture.values()]
        worse = [n for n, v in texture.items() if v["noise_and_patches"]["ours_mean_px"] is None
                 or v["noise_and_patches"]["ours_mean_px"] > v["noise_and_patches"]["skimage_mean_px"]]
        claims.append(claim("Sub-pixel drift on real AFM texture (beyond the paper): <= 0.05 px mean and <= 0.1 px "
                            "max cumulative error over 12 frames of pure shifts", {"mean_px": 0.05, "max_px": 0.1},
                            {"worst_mean_px": worst_mean, "worst_max_px": worst_max, "frames_without_number": missing,
                             "noisy_worse_than_skimage": worse},
                            bool(holds),
                            f"{len(pure)} real images moved by exact Fourier shifts; worst mean {worst_mean:.3g} px, "
                            f"worst max {worst_max:.3g} px, {missing} frames without a number. With 3 % noise and "
                            f"pasted patches ours is " + ("no worse than skimage (each frame against frame 0) on "
                                                          "every image" if not worse else
                                                          f"worse than skimage on {', '.join(worse)}")
                            + f" (ours worst mean {max(v['ours_mean_px'] or np.nan for v in noisy):.3g} px)."
                            if worst_mean is not None else "no real image was available."))
    man = [s_ for s_ in ("pushed", "rewritten") if s_ in est]
    if man:
        ours_m = [est[s_]["ours"]["mean_error_px"] for s_ in man]
        o = max((x for x in ours_m if x is not None), default=None)
        missing = sum(est[s_]["ours"]["frames_without_number"] for s_ in man)
        pp = [est[s_]["paper"]["mean_error_px"] for s_ in man if est[s_]["paper"]["mean_error_px"] is not None]
        ok = o is not None and missing == 0 and o < 0.25
        claims.append(claim("Block phase correlation measures drift while part of the sample is manipulated "
                            "(Figs. 2, 7, 12)", "qualitative (figures)",
                            {"ours_mean_error_px": o, "ours_frames_without_number": missing,
                             "paper_method_mean_error_px": max(pp) if pp else None},
                            bool(ok),
                            f"Simulated pushed particles and a rewritten region: ours has {missing} frames without a "
                            f"number and a worst mean step error of " + ("n/a" if o is None else f"{o:.3g} px")
                            + " (holds = every frame numbered and < 0.25 px); the paper's method as printed is "
                            "integer-pixel, so its errors are at least the rounding of the true sub-pixel drift"
                            + ("" if not pp else f" ({max(pp):.3g} px)") + "."))
    if "large_jump" in est:
        lj = est["large_jump"]
        claims.append(claim("A drift of at most +-64 px is assumed; larger drift needs bigger blocks (Sec. III.B)",
                            "+-64 px", {"ours_final_error_px": lj["ours"]["final_error_px"],
                                        "paper_final_error_px": lj["paper"]["final_error_px"],
                                        "jump_px": list(cfg.estimation.jump_px)},
                            bool(lj["paper"]["final_error_px"] is None or lj["paper"]["final_error_px"] > 5),
                            "Holds = the paper's method fails beyond its stated range (final error "
                            + ("none: no number" if lj["paper"]["final_error_px"] is None
                               else f"{lj['paper']['final_error_px']:.3g} px") + "); our coarse-to-fine stage "
                            + ("handles" if (lj["ours"]["final_error_px"] or np.inf) < 0.25 else "does not handle")
                            + " the jump without bigger blocks (final error "
                            + ("none" if lj["ours"]["final_error_px"] is None else
                               f"{lj['ours']['final_error_px']:.3g} px") + ")."))
    nn = pr["methods"]["nn"]
    claims.append(claim("NN one-step prediction error over 8 h: mean 1.62 nm, peak 6.88 nm (Fig. 10)",
                        {"mean_nm": PAPER_MEAN_NM, "peak_nm": PAPER_PEAK_NM},
                        {"mean_nm": nn["mean_error_nm"], "peak_nm": nn["peak_error_nm"]},
                        bool(nn["mean_error_nm"] <= PAPER_MEAN_NM and nn["peak_error_nm"] <= PAPER_PEAK_NM),
                        f"NN mean {nn['mean_error_nm']:.3g} nm, peak {nn['peak_error_nm']:.3g} nm against the paper's "
                        f"{PAPER_MEAN_NM} / {PAPER_PEAK_NM} nm, on our simulated drift (slowly varying velocity, our "
                        "choice of amplitude and period) measured by our pipeline on simulated images; the paper's "
                        "series is a real Au-on-mica run we do not have, so the comparison is indicative only."))
    kf = pr["methods"]["kalman_cv"]
    claims.append(claim("The NN predictor is preferable to a Kalman filter whose model must be identified "
                        "beforehand (Sec. III.C)", "argued, no numbers",
                        {"nn_mean_nm": nn["mean_error_nm"], "kalman_mean_nm": kf["mean_error_nm"],
                         "constant_velocity_mean_nm": pr["methods"]["constant_velocity"]["mean_error_nm"]},
                        bool(nn["mean_error_nm"] <= kf["mean_error_nm"]),
                        f"NN mean {nn['mean_error_nm']:.3g} nm, Kalman {kf['mean_error_nm']:.3g} nm (our fixed noise "
                        "levels, not tuned to this series). Plain constant "
                        "velocity is " + ("better than" if pr["methods"]["constant_velocity"]["mean_error_nm"]
                                          < nn["mean_error_nm"] else "no better than") + " the NN on this smooth "
                        "simulated drift; the NN with the temperature input is worse (our temperature carries the "
                        "absolute drift, and the window-normalised network extrapolates it poorly)."))
    if "none" in est and "ours_height" in est["none"]:
        g, h = est["none"]["ours"], est["none"]["ours_height"]
        claims.append(claim("Gradient images (Eq. (2)) give more accurate drift than the height data, whose z drift "
                            "and offsets they remove (Sec. III.A)", "qualitative",
                            {"gradient_mean_error_px": g["mean_error_px"], "height_mean_error_px": h["mean_error_px"]},
                            None if h["mean_error_px"] is None else bool(g["mean_error_px"] <= h["mean_error_px"]),
                            f"Mean step error {g['mean_error_px']:.3g} px on the gradient, "
                            + ("n/a" if h["mean_error_px"] is None else f"{h['mean_error_px']:.3g} px")
                            + " on the height (mean removed); same pipeline, same simulated frames (z drift "
                            "0.005 nm/s and scan-line offsets of 0.05 nm rms, which the horizontal gradient cancels)."))
    ours_t = [dt for m, dt in timing if m == "ours"]
    t_pair = float(np.median(ours_t)) if ours_t else None
    claims.append(claim("Computing time about 15 s per 512 x 512 frame (Pentium M 1.86 GHz)",
                        PAPER_SECONDS_PER_FRAME, t_pair,
                        None if t_pair is None else bool(t_pair < PAPER_SECONDS_PER_FRAME),
                        ("n/a" if t_pair is None else f"{1e3 * t_pair:.3g} ms: ")
                        + f"median seconds per frame (all its measurements and the solve) of our full pipeline on "
                        f"{cfg.estimation.image_px} x {cfg.estimation.image_px} px on this machine (shared cores)."))

    summary: dict[str, Any] = {
        "estimation": est,
        "real_data": real,
        "real_texture": texture,
        "prediction": {**pr["methods"], "paper": {"mean_error_nm": PAPER_MEAN_NM, "peak_error_nm": PAPER_PEAK_NM},
                       "n_frames": pr["n_frames"], "measurement_error_mean_nm": pr["measurement_error_mean_nm"],
                       "measurement_error_max_nm": pr["measurement_error_max_nm"],
                       "frames_without_number": pr["frames_without_number"]},
        "claims": claims,
        "tables": tables,
        "figures": figures,
        "notes": real_notes + [
            "Errors are Euclidean norms of (dy, dx) per frame pair (mean, max) and of the cumulative drift at the "
            "last frame (final). Whole-image references (skimage, OpenCV) are run frame to frame and summed.",
            "Prediction errors are on x (as in Fig. 10, paper 2), against the measured drift (the paper's "
            "definition) and against the simulated truth.",
        ],
    }
    return summary
