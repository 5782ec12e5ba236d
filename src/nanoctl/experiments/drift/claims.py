"""Claims of paper 2 checked by the ``drift`` experiment, each verdict computed from the three parts' numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from nanoctl.experiments.drift.config import PAPER_MEAN_NM, PAPER_PEAK_NM, PAPER_SECONDS_PER_FRAME, Config
from nanoctl.experiments.registry import claim


def check_claims(cfg: Config, est: dict, texture: dict, pr: dict, timing: list) -> list[dict[str, Any]]:
    """The claims of paper 2 (and one beyond it, on real texture) from the results of the three parts."""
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
    return claims
