"""Part 2 of the ``drift`` experiment: real AFM data (``../shared/data/afm``), scored without ground truth, and
sequences of exact sub-pixel shifts made from real images.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from nanoctl.drift.estimate import PAPER_PARAMS, estimate_pair, estimate_sequence
from nanoctl.drift.simulate import shifted_sequence
from nanoctl.experiments.drift.config import TEXTURE_CASES, TEXTURE_IMAGES, RealCfg
from nanoctl.experiments.drift.score import residual_rms


def _data_dir(cfg: RealCfg) -> Path:
    if cfg.data_dir:
        return Path(cfg.data_dir)
    env = os.environ.get("NANOCTL_AFM_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4].parent / "shared" / "data" / "afm"  # repo/../shared


REAL = [  # name, files, channel, second channel (agreement)
    ("extra_sample.asd", ["afmreader-0.0.7/extra_sample.asd"], "TP", None),
    ("asd_sample_0.asd", ["playnano-0.1.0/asd_sample_0.asd"], "TP", None),
    ("sample_0.h5-jpk", ["afmreader-0.0.7/sample_0.h5-jpk"], "height_trace", "height_retrace"),
    ("spm_folder_0", [f"playnano-0.1.0/spm_folder_0/000.{k}" for k in (102, 103, 104, 105)], "Height",
     "Height Sensor"),
    ("Si_7x7 pair", ["ethz-micro_matlab_nanonis/Si_7x7_028.sxm", "ethz-micro_matlab_nanonis/Si_7x7_032.sxm"], "Z",
     "Current"),
]


def run_real(cfg: RealCfg, out: Path, progress) -> tuple[dict, list, Any]:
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
                before, after = residual_rms(frames[o], frames[last], r.drift[last])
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


def run_real_texture(cfg: RealCfg, rng_seq, progress) -> dict[str, Any]:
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
