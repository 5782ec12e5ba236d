"""The ``nanoctl drift`` command group: ``estimate``, ``correct``, ``predict`` and ``watch`` (paper 2).

- ``estimate INPUT...``: drift of every frame relative to frame 0, written to ``DIR/drift.csv``
  (columns ``frame, time_s, dx_px, dy_px, dx_nm, dy_nm, valid_blocks, rejected_blocks, quality,
  residual_px``;
  ``dx_px > 0`` when features appear at a larger column index than in frame 0, ``dy_px > 0`` at a
  larger row index), ``DIR/drift.png``, the block vector field of one frame before and after
  rejection (``DIR/vectors.png``, Fig. 7, paper 2) and, with ``--registered``, the registered stack.
- ``correct INPUT... --out DIR [--reference K] [--pad nan]``: the drift-corrected stack as a multi-page
  float32 TIFF ``DIR/corrected.tif`` (every frame moved onto frame ``K`` by an exact sub-pixel shift; the
  common area, or full NaN-padded frames with ``--pad nan``), with ``drift.csv`` and ``drift.png``.
- ``predict DRIFT_CSV``: one-step-ahead predictions of each method and the sinc reconstruction
  (Figs. 10 and 11, paper 2).
- ``watch FOLDER``: the live loop of Fig. 3, paper 2; ``--once`` processes what is there and exits;
  ``--corrected`` appends each corrected frame to ``corrected.tif`` as it arrives.

Options are checked, and the whole computation done, before anything is written: a bad option or input
leaves the output folder as it was. Bad input raises :class:`nanoctl.errors.InputError`; ``nanoctl.cli.main`` prints it as one line, exit 2.
"""

from __future__ import annotations

import argparse
import csv
import os
import time
import warnings
from pathlib import Path

import numpy as np

from nanoctl.cli._output import check_out_dir, make_out_dir, remove_if_new
from nanoctl.errors import InputError

__all__ = ["register", "CSV_COLUMNS"]

CSV_COLUMNS = ["frame", "time_s", "dx_px", "dy_px", "dx_nm", "dy_nm", "valid_blocks", "rejected_blocks", "quality",
               "residual_px"]
_PRED_METHODS = ("last_value", "constant_velocity", "kalman_cv", "nn")


def _pixel_size(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise InputError(f"--pixel-size-nm expects X or X,Y in nm (numbers > 0), got {text!r}.") from None
    if len(v) not in (1, 2) or min(v) <= 0:
        raise InputError(f"--pixel-size-nm expects X or X,Y in nm (numbers > 0), got {text!r}.")
    return v


def _params(args: argparse.Namespace):
    from nanoctl.drift.estimate import PAPER_PARAMS, EstimatorParams

    base = PAPER_PARAMS if args.method == "paper" else EstimatorParams()
    import dataclasses

    kw = {}
    if args.block is not None:
        if args.block < 4:
            raise InputError(f"--block must be >= 4 px, got {args.block}.")
        kw.update(block=(args.block, args.block), search=(2 * args.block, 2 * args.block))
    return dataclasses.replace(base, **kw)


def _fmt(x: float) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.6g}"


def _rows(drift_px, t, px, n_used, n_rej, quality, residual):
    rows = []
    for k in range(drift_px.shape[0]):
        dy, dx = drift_px[k]
        dx_nm = dx * px[1] * 1e9 if px is not None else np.nan
        dy_nm = dy * px[0] * 1e9 if px is not None else np.nan
        tk = t[k] if t is not None else np.nan
        rows.append([str(k), _fmt(tk), _fmt(dx), _fmt(dy), _fmt(dx_nm), _fmt(dy_nm), str(int(n_used[k])),
                     str(int(n_rej[k])), _fmt(quality[k]), _fmt(residual[k])])
    return rows


def _write_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def _vector_figure(pair, img, path: Path, title: str) -> None:
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(1, 2, width=8.0, height=3.8)
    c = pair.centres
    v = pair.vectors
    ok = np.isfinite(v[:, 0])
    shape = img.shape
    for a, mask, name in ((ax[0, 0], ok, "before rejection"), (ax[0, 1], pair.inliers, "after rejection")):
        a.imshow(img, cmap="gray", extent=(-0.5, shape[1] - 0.5, shape[0] - 0.5, -0.5), interpolation="nearest")
        a.quiver(c[mask, 1], c[mask, 0], v[mask, 1], v[mask, 0], angles="xy", scale_units="xy", scale=0.25,
                 color="C1")
        bad = ok & ~mask
        if np.any(bad):
            a.plot(c[bad, 1], c[bad, 0], "x", color="C3", label="rejected")
            a.legend(loc="upper right", fontsize=7)
        a.set_xlim(0, shape[1])
        a.set_ylim(shape[0], 0)
        a.set_aspect("equal")
        a.set_xlabel("column [px]")
        a.set_ylabel("row [px]")
        a.set_title(f"{title}: {name} (arrows x4)", fontsize=9)
    save_figure(fig, path)


def _drift_figure(t, drift_px, px, path: Path) -> None:
    from nanoctl.experiments.plotting import new_figure, save_figure

    fig, ax = new_figure(1, 1, width=7.0, height=3.0)
    a = ax[0, 0]
    x = t if t is not None else np.arange(drift_px.shape[0])
    scale = (px[1] * 1e9, px[0] * 1e9) if px is not None else (1.0, 1.0)
    unit = "nm" if px is not None else "px"
    a.plot(x, drift_px[:, 1] * scale[0], "o-", ms=3, label="dx")
    a.plot(x, drift_px[:, 0] * scale[1], "s-", ms=3, label="dy")
    a.set_xlabel("time [s]" if t is not None else "frame")
    a.set_ylabel(f"drift [{unit}]")
    a.legend()
    a.grid(alpha=0.3)
    save_figure(fig, path)


def _estimate(args: argparse.Namespace):
    """Load, check the options that need the stack, measure: ``(stack, result)``; nothing is written."""
    from nanoctl.drift.estimate import estimate_sequence
    from nanoctl.drift.io import load_stack

    # NaN and inf are refused frame by frame as the measurement reads them (a memory-mapped .npy is read once: the
    # check comes from the gradient's own pass, estimate_sequence)
    stack = load_stack(args.inputs, channel=args.channel, pixel_size_nm=_pixel_size(args.pixel_size_nm),
                       interval_s=args.interval_s, check_finite=False)
    K = stack.frames.shape[0]
    vk = getattr(args, "vector_frame", None)
    if vk is not None and not (0 < vk < K):
        raise InputError(f"--vector-frame must name a frame in 1..{K - 1}, got {vk}.")
    ref = getattr(args, "reference", None)
    if ref is not None and not (0 <= ref < K):
        raise InputError(f"--reference must name a frame in 0..{K - 1}, got {ref}.")
    params = _params(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = estimate_sequence(stack.frames, params, where=stack.where)
    for w in caught:
        print(f"nanoctl: warning: {w.message}", flush=True)
    return stack, res


def _write_drift(out: Path, stack, res) -> None:
    rows = _rows(res.drift, stack.t, stack.pixel_size, res.n_used, res.n_rejected, res.quality, res.residual)
    _write_csv(out / "drift.csv", CSV_COLUMNS, rows)
    _drift_figure(stack.t, res.drift, stack.pixel_size, out / "drift.png")


def _write_tiff(path: Path, stack: np.ndarray) -> None:
    import tifffile

    tifffile.imwrite(path, np.asarray(stack, dtype=np.float32), photometric="minisblack")


def _summary(args, stack, res, out: Path, what: str) -> None:
    if not args.quiet:
        n_ok = int(res.valid.sum())
        px = stack.pixel_size
        pxs = f"{px[1] * 1e9:.4g} x {px[0] * 1e9:.4g} nm" if px else "unknown"
        print(f"[nanoctl] {len(stack.frames)} frames of {stack.frames.shape[1]} x {stack.frames.shape[2]} px "
              f"(pixel {pxs}), {n_ok} with a drift value -> {out / what}")


def _cmd_estimate(args: argparse.Namespace) -> int:
    from nanoctl.drift.correct import correct_stack

    out = check_out_dir(args.out)
    stack, res = _estimate(args)
    k = args.vector_frame
    if k is None:
        cand = [i for i in range(1, len(res.pairs)) if res.pairs[i] is not None and res.pairs[i].vectors.size]
        k = max(cand, key=lambda i: (res.pairs[i].n_rejected, -i)) if cand else None
    elif res.pairs[k] is None or not res.pairs[k].vectors.size:
        raise InputError(f"--vector-frame {k}: that frame was not measured (no block field to draw).")
    origin = max(res.origin, 0)
    reg = correct_stack(stack.frames, res.drift, reference=origin, pad="nan") if args.registered and res.origin >= 0 \
        else None
    # everything is computed and checked: now write
    make_out_dir(out)
    _write_drift(out, stack, res)
    if k is not None:
        _vector_figure(res.pairs[k], stack.frames[k], out / "vectors.png", f"frame {k}")
    if reg is not None:
        np.save(out / "registered.npy", reg.astype(np.float64))
        _write_tiff(out / "registered.tif", reg)
    _summary(args, stack, res, out, "drift.csv")
    return 0


def _cmd_correct(args: argparse.Namespace) -> int:
    from nanoctl.drift.correct import correct_stack

    out = check_out_dir(args.out)
    stack, res = _estimate(args)
    if res.origin < 0:
        raise InputError(f"{args.inputs[0]}: no frame pair could be measured; nothing to correct.")
    ref = res.origin if args.reference is None else args.reference
    corrected = correct_stack(stack.frames, res.drift, reference=ref, pad="nan" if args.pad == "nan" else "crop")
    make_out_dir(out)
    _write_tiff(out / "corrected.tif", corrected)
    _write_drift(out, stack, res)
    if not args.quiet:
        print(f"[nanoctl] {corrected.shape[0]} frames corrected onto frame {ref}, "
              f"{corrected.shape[1]} x {corrected.shape[2]} px -> {out / 'corrected.tif'}")
    return 0


# ------------------------------------------------------------------ predict


def _read_drift_csv(path: Path):
    if not path.is_file():
        raise InputError(f"{path}: no such file.")
    try:
        with open(path, newline="") as fh:
            rd = csv.DictReader(fh)
            cols = rd.fieldnames or []
            rows = list(rd)
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read as CSV: {exc}") from exc
    missing = [c for c in ("frame", "time_s", "dx_px", "dy_px", "dx_nm", "dy_nm") if c not in cols]
    if missing:
        raise InputError(f"{path}: missing columns {', '.join(missing)} (expected the drift.csv of `drift estimate`).")
    try:
        data = {c: np.array([float(r[c]) if r[c] not in ("", None) else np.nan for r in rows]) for c in cols
                if c in CSV_COLUMNS}
    except ValueError as exc:
        raise InputError(f"{path}: non-numeric value: {exc}") from exc
    return data


def _read_temperature(path: Path, frames: np.ndarray, t: np.ndarray) -> np.ndarray:
    if not path.is_file():
        raise InputError(f"{path}: no such file.")
    try:
        arr = np.loadtxt(path, delimiter=",", ndmin=2, comments="#", skiprows=_header_lines(path))
    except ValueError as exc:
        raise InputError(f"{path}: expected numbers (one temperature per frame, or time_s,temperature_K): {exc}"
                         ) from exc
    if arr.shape[1] == 1:
        if arr.shape[0] != frames.size:
            raise InputError(f"{path}: {arr.shape[0]} temperatures for {frames.size} frames.")
        return arr[:, 0]
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise InputError(f"{path}: the time column must be ascending.")
    return np.interp(t, arr[:, 0], arr[:, 1])


def _header_lines(path: Path) -> int:
    with open(path) as fh:
        first = fh.readline()
    try:
        [float(x) for x in first.strip().split(",") if x]
        return 0
    except ValueError:
        return 1


def _predictors(use_temp: bool):
    from nanoctl.drift.predictor import (ConstantVelocityPredictor, KalmanCVPredictor, LastValuePredictor,
                                         NNPredictor)

    p = {"last_value": LastValuePredictor(), "constant_velocity": ConstantVelocityPredictor(),
         "kalman_cv": KalmanCVPredictor(), "nn": NNPredictor()}
    if use_temp:
        p["nn_temperature"] = NNPredictor(use_temperature=True)
    return p


def _cmd_predict(args: argparse.Namespace) -> int:
    from nanoctl.drift.predictor import one_step_predictions
    from nanoctl.drift.reconstruction import sinc_reconstruct
    from nanoctl.experiments.plotting import new_figure, save_figure

    path = Path(args.drift_csv)
    out = check_out_dir(args.out)
    data = _read_drift_csv(path)
    unit = "nm"
    dx, dy = data["dx_nm"], data["dy_nm"]
    if not np.any(np.isfinite(dx)):
        dx, dy, unit = data["dx_px"], data["dy_px"], "px"
    t = data["time_s"]
    if not np.all(np.isfinite(t)):
        t = data["frame"].astype(float)
    ok = np.isfinite(dx) & np.isfinite(dy)
    if ok.sum() < 3:
        raise InputError(f"{path}: need at least 3 frames with a drift value, found {int(ok.sum())}.")
    t, frames = t[ok], data["frame"][ok]
    if np.any(np.diff(t) <= 0):
        raise InputError(f"{path}: time_s must be strictly ascending.")
    scale = 1e-9 if unit == "nm" else 1.0  # predictors work in metres (Kalman noise levels are in m)
    d = np.column_stack([dx[ok], dy[ok]]) * scale
    temp = _read_temperature(Path(args.temperature), frames, t) if args.temperature else None
    preds = {}
    for name, pr in _predictors(temp is not None).items():
        preds[name] = one_step_predictions(pr, t, d, temperature=temp if name == "nn_temperature" else None)
    header = ["frame", "time_s", f"dx_{unit}", f"dy_{unit}"]
    for name in preds:
        header += [f"{name}_dx_{unit}", f"{name}_dy_{unit}"]
    rows = []
    for k in range(t.size):
        r = [str(int(frames[k])), _fmt(t[k]), _fmt(d[k, 0] / scale), _fmt(d[k, 1] / scale)]
        for name in preds:
            r += [_fmt(preds[name][k, 0] / scale), _fmt(preds[name][k, 1] / scale)]
        rows.append(r)
    make_out_dir(out)
    _write_csv(out / "predictions.csv", header, rows)
    # summary (errors from the 21st measurement on: after the NN's offline training)
    start = min(20, t.size - 1)
    print(f"one-step prediction error in x [{unit}] from frame {int(frames[start])} on (mean / peak):")
    for name, pr in preds.items():
        e = np.abs(pr[start:, 0] - d[start:, 0]) / scale
        print(f"  {name:<18} {np.nanmean(e):10.4g} / {np.nanmax(e):10.4g}")
    # Fig. 10 analogue
    fig, ax = new_figure(2, 1, width=7.0, height=2.6)
    ax[0, 0].plot(t, d[:, 0] / scale, "ko", ms=3, label="measured")
    for name, pr in preds.items():
        ax[0, 0].plot(t, pr[:, 0] / scale, "-", lw=1, label=name)
        ax[1, 0].plot(t, (pr[:, 0] - d[:, 0]) / scale, "-", lw=1, label=name)
    ax[0, 0].set_ylabel(f"x drift [{unit}]")
    ax[0, 0].legend(fontsize=7)
    ax[1, 0].set_ylabel(f"prediction error [{unit}]")
    ax[1, 0].set_xlabel("time [s]")
    save_figure(fig, out / "prediction.png")
    # Fig. 11 analogue: continuous drift through the measurements and the NN prediction of the next one
    dt = float(np.median(np.diff(t)))
    from nanoctl.drift.predictor import NNPredictor

    _, nxt = NNPredictor().advance(t, d)
    ta = np.append(t, t[-1] + dt)
    da = np.vstack([d, nxt[None, :]])
    te = np.linspace(ta[0], ta[-1], 40 * ta.size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # uneven real frame times are reported in the figure title instead
        rec, _ = sinc_reconstruct(te, ta, da, interval_s=dt)
    fig, ax = new_figure(1, 1, width=7.0, height=3.0)
    ax[0, 0].plot(te, rec[:, 0] / scale, "-", label="sinc reconstruction, Eq. (12)")
    ax[0, 0].plot(t, d[:, 0] / scale, "ko", ms=3, label="measured")
    ax[0, 0].plot(ta[-1:], da[-1:, 0] / scale, "r^", label="predicted next")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].set_ylabel(f"x drift [{unit}]")
    ax[0, 0].legend(fontsize=7)
    save_figure(fig, out / "reconstruction.png")
    if not args.quiet:
        print(f"[nanoctl] predictions -> {out / 'predictions.csv'}")
    return 0


# ------------------------------------------------------------------ watch


def _scan_files(folder: Path) -> list[Path]:
    from nanoctl.drift.io import _kind

    files = []
    for p in sorted(folder.iterdir()):
        if not p.is_file() or p.name.startswith("."):
            continue
        try:
            _kind(p)
        except InputError:
            continue
        files.append(p)
    return files


def _cmd_watch(args: argparse.Namespace) -> int:
    folder = Path(args.folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder.")
    out_csv = Path(args.csv) if args.csv else folder / "drift_watch.csv"
    if len(os.fsencode(out_csv.name)) > 255:
        raise InputError(f"--csv {str(out_csv)[:40]}...: the file name is too long (at most 255 bytes).")
    if out_csv.is_dir():
        raise InputError(f"--csv {out_csv}: names a folder; give a file name.")
    check_out_dir(out_csv.parent, option="--csv")
    if not (np.isfinite(args.poll_s) and args.poll_s > 0):
        raise InputError(f"--poll-s must be a number of seconds > 0, got {args.poll_s}.")
    corrected = out_csv.parent / "corrected.tif" if args.corrected else None
    px_opt = _pixel_size(args.pixel_size_nm)
    params = _params(args)
    header = CSV_COLUMNS + ["next_dx_nm", "next_dy_nm", "source"]
    created = make_out_dir(out_csv.parent, option="--csv")
    existed = out_csv.exists()
    with open(out_csv, "w", newline="") as fh:
        csv.writer(fh).writerow(header)
    if corrected is not None and corrected.exists():
        corrected.unlink()  # a new run: the pages are appended as the frames arrive
    try:
        return _watch_loop(args, folder, out_csv, corrected, px_opt, params, header)
    except InputError:
        if not existed and _csv_rows(out_csv) == 0:  # refused before any frame: nothing stays written
            out_csv.unlink(missing_ok=True)
            remove_if_new(created)
        raise


def _csv_rows(path: Path) -> int:
    try:
        with open(path) as fh:
            return sum(1 for _ in fh) - 1
    except OSError:
        return 0


def _watch_loop(args, folder: Path, out_csv: Path, corrected: Path | None, px_opt, params, header) -> int:
    from nanoctl.drift.estimate import TrackerState, track
    from nanoctl.drift.io import read_file
    from nanoctl.drift.predictor import NNPredictor

    state = TrackerState()
    seen: set[Path] = set()
    times, drifts = [], []
    predictor = NNPredictor()
    t0 = None
    while True:
        skip = {out_csv.resolve()} | ({corrected.resolve()} if corrected is not None else set())
        new = [p for p in _scan_files(folder) if p not in seen and p.resolve() not in skip]
        for p in new:
            try:
                arr, px, t, _, _, _ = read_file(p, channel=args.channel)
            except InputError as exc:
                if args.once:
                    raise
                # a scan still being written: try again at the next poll
                print(f"nanoctl: warning: {exc} (retrying)", flush=True)
                continue
            seen.add(p)
            if px_opt is not None:
                px = (px_opt[-1] * 1e-9, px_opt[0] * 1e-9)  # X[,Y] -> (y, x) [m]
            for j in range(arr.shape[0]):
                k = state.n_frames
                if args.interval_s is not None:
                    tk = k * args.interval_s
                elif t is not None:
                    t0 = t[j] if t0 is None else t0
                    tk = float(t[j] - t0)
                else:
                    tk = np.nan  # unknown: as `estimate` writes it (the predictor then counts in frames)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    state, d, pair = track(state, arr[j], params)
                pxs = px or (np.nan, np.nan)
                n_used = pair.n_used if pair else 0
                n_rej = pair.n_rejected if pair else 0
                q = pair.quality if pair else np.nan
                nxt = (np.nan, np.nan)
                if corrected is not None:
                    import tifffile

                    from nanoctl.drift.correct import shift_frame

                    page = shift_frame(arr[j], -d) if np.all(np.isfinite(d)) else np.full(arr[j].shape, np.nan)
                    tifffile.imwrite(corrected, page.astype(np.float32), photometric="minisblack", append=True)
                if np.all(np.isfinite(d)) and px is not None:
                    times.append(tk if np.isfinite(tk) else float(k))
                    drifts.append([d[1] * pxs[1], d[0] * pxs[0]])
                    if len(times) >= 2 and np.all(np.diff(times) > 0):
                        predictor, nx = predictor.advance(np.array(times), np.array(drifts))
                        nxt = (nx[0] * 1e9, nx[1] * 1e9)
                row = [str(k), _fmt(tk), _fmt(d[1]), _fmt(d[0]), _fmt(d[1] * pxs[1] * 1e9), _fmt(d[0] * pxs[0] * 1e9),
                       str(n_used), str(n_rej), _fmt(q), "nan", _fmt(nxt[0]), _fmt(nxt[1]), p.name]
                with open(out_csv, "a", newline="") as fh:
                    csv.writer(fh).writerow(row)
                status = "" if np.all(np.isfinite(d)) else "  (no usable texture: no drift value)"
                print(f"frame {k:4d} t={_fmt(tk):>9} s  dx={row[2]:>9} px  dy={row[3]:>9} px  "
                      f"next dx={row[10]:>9} nm{status}", flush=True)
        if args.once:
            break
        time.sleep(args.poll_s)
    return 0


# ------------------------------------------------------------------ registration


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--channel", default=None, help="channel to read (default: TP, height_trace, Height or Z)")
    p.add_argument("--pixel-size-nm", default=None, metavar="X[,Y]", help="pixel size in nm (overrides metadata)")
    p.add_argument("--interval-s", type=float, default=None, metavar="T", help="frame interval in s (overrides metadata)")
    p.add_argument("--method", choices=("ours", "paper"), default="ours",
                   help="ours (sub-pixel, robust, coarse-to-fine) or the paper's method as printed")
    p.add_argument("--block", type=int, default=None, metavar="N",
                   help="block size in px (extended blocks are 2N; default 64, halved for small images)")


def _stack_command(sub, name: str, help: str) -> argparse.ArgumentParser:
    """A subcommand that reads an image sequence (``INPUT...``, the reader options) and writes into ``--out``."""
    s = sub.add_parser(name, help=help)
    s.add_argument("inputs", nargs="+", metavar="INPUT", help="a multi-frame file, or single-frame files in order")
    _common(s)
    s.add_argument("--out", default="drift_out", metavar="DIR", help="output folder (default drift_out)")
    return s


def register(subparsers) -> None:
    """Add the ``drift`` command group to ``nanoctl``'s subparsers."""
    d = subparsers.add_parser("drift", help="AFM thermal-drift measurement and prediction (paper 2)")
    sub = d.add_subparsers(dest="drift_command", required=True, parser_class=type(d))

    s = _stack_command(sub, "estimate", "drift of every frame of an image sequence")
    s.add_argument("--vector-frame", type=int, default=None, metavar="K",
                   help="frame whose block vector field is drawn (default: the one with most rejected blocks)")
    s.add_argument("--registered", action="store_true",
                   help="also write the registered stack (registered.tif and .npy, NaN-padded, onto the origin frame)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_estimate)

    s = _stack_command(sub, "correct", "drift-corrected stack (multi-page float32 TIFF) with drift.csv and the plot")
    s.add_argument("--reference", type=int, default=None, metavar="K",
                   help="frame the others are moved onto (default: the origin, frame 0 unless it is blank)")
    s.add_argument("--pad", choices=("nan",), default=None,
                   help="nan: keep the full frames, NaN where a frame has no data (default: the common area)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_correct)

    s = sub.add_parser("predict", help="one-step-ahead drift prediction and sinc reconstruction")
    s.add_argument("drift_csv", metavar="DRIFT_CSV", help="drift.csv written by `drift estimate`")
    s.add_argument("--temperature", default=None, metavar="FILE",
                   help="temperatures: one per frame, or two columns time_s,temperature_K")
    s.add_argument("--out", default="drift_out", metavar="DIR")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_predict)

    s = sub.add_parser("watch", help="measure each new scan that appears in a folder (Fig. 3, paper 2)")
    s.add_argument("folder", metavar="FOLDER")
    _common(s)
    s.add_argument("--csv", default=None, help="output CSV (default FOLDER/drift_watch.csv)")
    s.add_argument("--once", action="store_true", help="process the files there now and exit")
    s.add_argument("--poll-s", type=float, default=2.0, help="seconds between folder scans")
    s.add_argument("--corrected", action="store_true",
                   help="append each frame, drift-corrected onto the origin, to corrected.tif beside the CSV")
    s.set_defaults(func=_cmd_watch)
