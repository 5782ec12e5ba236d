"""Frame drift from block motion vectors: pairs and whole sequences (Sec. III.A-B, paper 2, and beyond).

Pipeline of :func:`estimate_pair` (one previous and one current frame):

1. gradient images, Eq. (2), paper 2;
2. coarse stage (beyond the paper): a whole-image, downsampled phase correlation
   with alias disambiguation and overlap-checked verification gives an integer
   first estimate, so drift larger than the block search range (+-B/2) is
   handled instead of being wrapped;
3. batched block phase correlation with candidate verification around that
   estimate (:func:`~nanoctl.drift.phase_correlation.block_motion`);
4. blocks without a sharp enough peak are "no texture"; the others go through
   outlier rejection (mean and threshold as printed, or median/MAD);
5. frame drift: the mean of the inlier vectors (as printed) or, with
   ``subpixel=True``, the upsampled-DFT refinement of their combined
   cross-power spectrum around it;
6. a frame with fewer than ``min_valid_blocks`` usable inlier blocks (blank, tip
   lost, scene replaced) gets no number (NaN) and ``valid=False``.

:func:`estimate_sequence` measures each frame against the last valid frame and
sums the steps into the drift relative to frame 0 (or to the first frame with
texture when frame 0 is blank). Blank frames are named in one warning.

Sign convention: ``(dy, dx)`` [px] is the displacement of the features,
``dx > 0`` when they appear at larger column index than in the reference.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl.drift.gradient import GRADIENTS, gradient_image
from nanoctl.drift.phase_correlation import (BlockLayout, auto_block_sizes, block_layout, block_motion,
                                             refine_blocks, residual_shift, whole_image_shift)
from nanoctl.drift.rejection import REJECTIONS, reject_robust, reject_threshold
from nanoctl.errors import InputError

__all__ = ["EstimatorParams", "PAPER_PARAMS", "PairResult", "SequenceResult", "estimate_pair", "estimate_sequence",
           "prepare", "check_frames", "TrackerState", "track"]


@dataclass(frozen=True, slots=True, kw_only=True)
class EstimatorParams:
    """Settings of the drift measurement.

    Parameters
    ----------
    block : (int, int) or None  [px]
        Block size ``(b_y, b_x)``; 64 x 64 in Sec. III.B, paper 2. None: 64 x 64, halved until
        the extended block fits the image and there are at least 4 blocks.
    search : (int, int) or None  [px]
        Extended block size; 128 x 128 in Sec. III.B, paper 2. None: twice ``block``.
    gradient : {"horizontal", "vertical", "none"}
        Eq. (2), paper 2 (horizontal) or the alternatives.
    n_candidates : int
        Correlation peaks verified per block ("several candidates", Sec. III.B, paper 2; the number is not given).
    min_overlap : float
        A candidate must overlap at least this fraction of its block.
    normalised_mse : bool
        Verify with the MSE of normalised overlaps (default) or the raw MSE (as printed).
    rejection : {"robust", "threshold"}
        Median/MAD, or the paper's mean and threshold ``epsilon_px``.
    epsilon_px : float  [px]
        The paper's threshold (its value is not given; 3 px is our choice).
    mad_k, mad_floor_px, mad_cap_px : float
        Robust rejection parameters (see :func:`~nanoctl.drift.rejection.reject_robust`).
    smooth_px : float  [px]
        Gaussian low-pass (sigma) applied to the height images before the gradient; 0 = none (as printed).
        Helps on noisy high-speed AFM frames.
    subpixel : bool
        Upsampled-DFT refinement of the frame drift (beyond the paper).
    upsample : int
        Upsampling factor of the refinement (1/upsample px resolution).
    coarse : bool
        Whole-image first estimate (coarse-to-fine; beyond the paper).
    min_peak_ratio : float
        A block is usable when its chosen peak is this many standard deviations above the surface
        mean (noise alone gives about 4 to 4.5 on a 128 x 128 surface). 0 keeps every block (as printed).
    retry_smooth_px : float  [px]
        A frame pair that gets no number is measured once more with this Gaussian low-pass (noisy
        high-speed AFM frames); 0 disables the retry.
    min_valid_blocks : int
        Fewer usable inlier blocks than this: the frame has no number.
    min_valid_fraction : float
        ... or fewer than this fraction of all blocks.
    """

    block: tuple[int, int] | None = None
    search: tuple[int, int] | None = None
    gradient: str = "horizontal"
    n_candidates: int = 4  # Deviation: "several candidates" (Sec. III.B, paper 2); the number is ours
    min_overlap: float = 0.5
    normalised_mse: bool = True
    rejection: str = "robust"
    epsilon_px: float = 3.0  # Deviation: the paper gives no value of epsilon; 3 px is ours
    mad_k: float = 3.0
    mad_floor_px: float = 1.0
    mad_cap_px: float = 3.0
    smooth_px: float = 0.0
    subpixel: bool = True
    upsample: int = 50
    coarse: bool = True
    fine_floor_px: float = 0.2
    refine_iterations: int = 1
    min_peak_ratio: float = 5.0
    retry_smooth_px: float = 2.0
    min_valid_blocks: int = 3
    min_valid_fraction: float = 0.25

    def __post_init__(self) -> None:
        if self.gradient not in GRADIENTS:
            raise InputError(f"gradient must be one of {', '.join(GRADIENTS)}, got {self.gradient!r}.")
        if self.rejection not in REJECTIONS:
            raise InputError(f"rejection must be one of {', '.join(REJECTIONS)}, got {self.rejection!r}.")
        if self.n_candidates < 1 or self.upsample < 1 or self.min_valid_blocks < 1:
            raise InputError("n_candidates, upsample and min_valid_blocks must be >= 1.")
        if not (0.0 < self.min_overlap <= 1.0) or not (0.0 <= self.min_valid_fraction <= 1.0):
            raise InputError("min_overlap must be in (0, 1] and min_valid_fraction in [0, 1].")
        if self.epsilon_px <= 0 or self.mad_k <= 0 or self.mad_floor_px < 0:
            raise InputError("epsilon_px and mad_k must be > 0 px and mad_floor_px >= 0 px.")
        for name in ("block", "search"):
            v = getattr(self, name)
            if v is not None and (len(v) != 2 or min(v) < 4):
                raise InputError(f"{name} must be two sizes >= 4 px, got {v!r}.")


#: The method of Sec. III.B, paper 2 as printed: 64/128 blocks, integer pixels, raw MSE,
#: mean and threshold, no coarse stage, no blank-frame test (every block counts).
PAPER_PARAMS = EstimatorParams(block=(64, 64), search=(128, 128), normalised_mse=False, rejection="threshold",
                               subpixel=False, coarse=False, min_peak_ratio=0.0, min_valid_blocks=1,
                               min_valid_fraction=0.0, retry_smooth_px=0.0)


@dataclass(frozen=True, slots=True)
class PairResult:
    """Drift between two frames.

    Attributes
    ----------
    shift : ndarray, shape (2,)  [px]
        ``(dy, dx)``, NaN when ``valid`` is False.
    valid : bool
    n_blocks, n_used, n_rejected, n_blank : int
        All blocks; inliers used; usable blocks rejected as outliers; blocks without a usable peak.
    quality : float
        Median phase-correlation peak of the inlier blocks (1 = perfect translation, ~0.03 = noise).
    coarse : (int, int)  [px]
        The whole-image first estimate (0, 0 without the coarse stage).
    vectors : ndarray, shape (n_blocks, 2)  [px]
        Block motion vectors before rejection (NaN for blank blocks), for Fig. 7, paper 2.
    inliers : ndarray of bool, shape (n_blocks,)
    centres : ndarray, shape (n_blocks, 2)  [px]
        Block centres ``(row, col)``.
    message : str
    """

    shift: NDArray[np.float64]
    valid: bool
    n_blocks: int
    n_used: int
    n_rejected: int
    n_blank: int
    quality: float
    coarse: tuple[int, int]
    vectors: NDArray[np.float64]
    inliers: NDArray[np.bool_]
    centres: NDArray[np.float64]
    message: str = ""


def check_frames(frames: ArrayLike | list, *, where: str = "frames") -> list[NDArray[np.float64]]:
    """Validate a stack (K, rows, cols) or list of 2-D frames: same shape, finite, at least 2 x 2."""
    if isinstance(frames, np.ndarray):
        if frames.ndim != 3:
            raise InputError(f"{where}: expected a stack (frames, rows, columns), got shape {frames.shape}.")
        lst = list(frames)
    else:
        lst = [np.asarray(f) for f in frames]
    if not lst:
        raise InputError(f"{where}: no frames.")
    shape = lst[0].shape
    for i, f in enumerate(lst):
        if f.ndim != 2:
            raise InputError(f"{where}: frame {i} is not 2-D (shape {f.shape}).")
        if f.shape != shape:
            raise InputError(f"{where}: frame {i} has shape {f.shape}, frame 0 has {shape}; all frames must match.")
        if not np.all(np.isfinite(f)):
            raise InputError(f"{where}: frame {i} contains NaN or inf values.")
    if min(shape) < 8:
        raise InputError(f"{where}: frames of {shape[0]} x {shape[1]} px are too small (need >= 8 px per side).")
    return [np.asarray(f, dtype=np.float64) for f in lst]


def _grad(h: NDArray[np.float64], p: EstimatorParams) -> NDArray[np.float32]:
    """Optional Gaussian low-pass, then the gradient image of Eq. (2), paper 2."""
    if p.smooth_px > 0:
        from scipy.ndimage import gaussian_filter

        h = gaussian_filter(h, p.smooth_px, mode="nearest")
    g = gradient_image(h, p.gradient, dtype=np.float64)
    # scale to unit RMS: heights in metres (~1e-9) would make float32 spectra products denormal (slow, inexact)
    s = float(np.sqrt(np.mean(g * g)))
    return (g / s if s > 0 else g).astype(np.float32)


def prepare(shape: tuple[int, int], params: EstimatorParams) -> tuple[BlockLayout, EstimatorParams]:
    """The block layout for gradient images of ``shape``, with automatic sizes resolved."""
    block, search = params.block, params.search
    if block is None:
        block, auto_search = auto_block_sizes(shape)
        search = search or auto_search
    elif search is None:
        search = (2 * block[0], 2 * block[1])
    lay = block_layout(shape, block, search)
    return lay, dataclasses.replace(params, block=tuple(block), search=tuple(search))


def min_inliers(n_blocks: int, params: EstimatorParams) -> int:
    """Fewest inlier blocks that give a number: ``max(min_valid_blocks, ceil(min_valid_fraction n_blocks))``."""
    return max(params.min_valid_blocks, int(np.ceil(params.min_valid_fraction * n_blocks)))


def _pair_from_gradients(ga: NDArray[np.float32], gb: NDArray[np.float32], lay: BlockLayout,
                         p: EstimatorParams) -> PairResult:
    return _pair_core(ga, gb, lay, p)[0]


def _pair_core(ga: NDArray[np.float32], gb: NDArray[np.float32], lay: BlockLayout, p: EstimatorParams,
               prev_spectra: NDArray[np.complex64] | None = None) -> tuple[PairResult, NDArray[np.complex64]]:
    """The pair result and the current frame's block spectra (the previous frame's of the next pair)."""
    coarse = (0, 0)
    if p.coarse:
        coarse, _, _ = whole_image_shift(ga, gb, min_overlap=0.25)
    bf = block_motion(ga, gb, lay, offset=coarse, n_candidates=p.n_candidates, min_overlap=p.min_overlap,
                      normalised=p.normalised_mse, prev_spectra=prev_spectra)
    usable = np.isfinite(bf.vectors[:, 0]) & (bf.peak_ratio >= p.min_peak_ratio)
    v = np.where(usable[:, None], bf.vectors, np.nan)
    if p.rejection == "threshold":
        inl = reject_threshold(v, p.epsilon_px)
    else:
        inl = reject_robust(v, k=p.mad_k, floor=p.mad_floor_px, cap=p.mad_cap_px)
    n_used = int(inl.sum())
    n_blank = int((~usable).sum())
    n_rej = int(usable.sum()) - n_used
    need = min_inliers(lay.n_blocks, p)
    nan2 = np.full(2, np.nan)
    if n_used < need:
        msg = (f"no usable texture: {n_used} of {lay.n_blocks} blocks matched (need {need}); "
               "blank frame, tip lost or scene changed")
        return PairResult(nan2, False, lay.n_blocks, n_used, n_rej, n_blank, 0.0, coarse, bf.vectors, inl,
                          lay.centres, msg), bf.cur_spectra
    mean = v[inl].mean(axis=0)  # drift of the frame: mean of the remaining blocks (Sec. III.B, paper 2)
    quality = float(np.median(bf.peak[inl]))
    if p.subpixel:
        around = tuple(float(x) for x in np.round(np.median(v[inl], axis=0)))
        # screen the inliers again at sub-pixel level: a block whose content moved a little (a pushed
        # particle) would pull the cross-correlation; the screen never takes the count below the inlier rule
        f = np.where(inl[:, None] & np.isfinite(bf.fine), bf.fine, np.nan)
        inl2 = reject_robust(f, k=p.mad_k, floor=p.fine_floor_px)
        if inl2.sum() >= need:
            n_rej += n_used - int(inl2.sum())
            inl = inl2
            n_used = int(inl.sum())
        sel = np.nonzero(inl)[0]
        dy, dx, _ = refine_blocks(bf.prev_spectra, sel, bf.cur_spectra, sel, bf.mag[sel], bf.offsets[sel],
                                  around, upsample=p.upsample, shape=lay.search)
        shift = np.array([dy, dx])
        for _ in range(p.refine_iterations):
            # the windows are static while the content moves, which pulls a windowed correlation peak towards
            # zero by a few percent of the residual shift; so move the previous frame by the estimate (exact
            # Fourier shift) and measure what is left in the current frame's windows, which is then near zero
            ry, rx = residual_shift(ga, gb, lay, inl, (float(shift[0]), float(shift[1])), upsample=p.upsample,
                                    cur_spectra=bf.cur_spectra)
            shift = shift + np.array([ry, rx])
    else:
        shift = mean
    return PairResult(shift, True, lay.n_blocks, n_used, n_rej, n_blank, quality, coarse, bf.vectors, inl,
                      lay.centres), bf.cur_spectra


def estimate_pair(prev: ArrayLike, cur: ArrayLike, params: EstimatorParams | None = None) -> PairResult:
    """Drift (feature displacement) of ``cur`` relative to ``prev``.

    Parameters
    ----------
    prev, cur : array_like, shape (rows, cols)
        Height images (any unit), same shape.
    params : EstimatorParams, optional

    Returns
    -------
    PairResult
    """
    p = params or EstimatorParams()
    a, b = check_frames([prev, cur], where="estimate_pair")
    ga, gb = _grad(a, p), _grad(b, p)
    lay, p = prepare(ga.shape, p)
    return _pair_from_gradients(ga, gb, lay, p)


@dataclass(frozen=True, slots=True)
class SequenceResult:
    """Drift of every frame of a sequence.

    Attributes
    ----------
    drift : ndarray, shape (K, 2)  [px]
        Cumulative ``(dy, dx)`` of each frame relative to the origin frame (NaN for frames without a number,
        including the frames before the origin).
    steps : ndarray, shape (K, 2)  [px]
        Displacement of each frame relative to its reference frame (NaN for row 0 and invalid frames).
    reference : ndarray of int, shape (K,)
        The frame each step was measured against (-1 for none).
    valid : ndarray of bool, shape (K,)
    n_used, n_rejected, n_blank : ndarray of int, shape (K,)
    quality : ndarray, shape (K,)
    origin : int
        The frame whose drift is 0: the first frame that matches one of the next two (frame 0 unless
        it is blank); -1 when no pair matched.
    pairs : list of PairResult or None
        The pair results (``pairs[k]`` for frame ``k``; None for the origin), for vector-field figures.
    params : EstimatorParams
        The settings, with block sizes resolved.
    """

    drift: NDArray[np.float64]
    steps: NDArray[np.float64]
    reference: NDArray[np.int64]
    valid: NDArray[np.bool_]
    n_used: NDArray[np.int64]
    n_rejected: NDArray[np.int64]
    n_blank: NDArray[np.int64]
    quality: NDArray[np.float64]
    origin: int
    pairs: list
    params: EstimatorParams


def estimate_sequence(frames: ArrayLike | list, params: EstimatorParams | None = None, *,
                      progress=None) -> SequenceResult:
    """Drift of every frame relative to frame 0 (consecutive steps against the last valid frame, summed).

    Parameters
    ----------
    frames : array_like, shape (K, rows, cols), or a list of 2-D arrays
        Height images in acquisition order.
    params : EstimatorParams, optional
    progress : callable, optional
        Called with no arguments after each frame (e.g. a tqdm ``update``).

    Returns
    -------
    SequenceResult

    Warns
    -----
    UserWarning
        Naming the frames that got no number (no usable texture).
    """
    p = params or EstimatorParams()
    fr = check_frames(frames, where="estimate_sequence")
    K = len(fr)
    g = [_grad(f, p) for f in fr]
    lay, p = prepare(g[0].shape, p)
    drift = np.full((K, 2), np.nan)
    steps = np.full((K, 2), np.nan)
    ref = np.full(K, -1, dtype=np.int64)
    valid = np.zeros(K, dtype=bool)
    n_used = np.zeros(K, dtype=np.int64)
    n_rej = np.zeros(K, dtype=np.int64)
    n_blank = np.zeros(K, dtype=np.int64)
    quality = np.zeros(K)
    pairs: list = [None] * K
    smooth: dict[int, NDArray[np.float32]] = {}
    p_retry = dataclasses.replace(p, smooth_px=p.retry_smooth_px)

    # block spectra of the frames that can still be a reference (the current frame's spectra of a pair are the
    # previous frame's of the next pair when its windows do not move, i.e. a zero coarse offset: one batched
    # FFT of the blocks fewer)
    spectra: dict[int, NDArray] = {}

    def pair(i: int, j: int) -> PairResult:
        r, cs = _pair_core(g[i], g[j], lay, p, prev_spectra=spectra.get(i))
        spectra[j] = cs
        for n in [n for n in spectra if n not in (i, j)]:
            del spectra[n]  # the next reference is i or j
        if not r.valid and p.retry_smooth_px > 0:
            for n in (i, j):
                if n not in smooth:
                    smooth[n] = _grad(fr[n], p_retry)
            r2 = _pair_from_gradients(smooth[i], smooth[j], lay, p_retry)
            if r2.valid:
                return dataclasses.replace(r2, message=f"measured after a {p.retry_smooth_px:g} px low-pass")
        return r

    # origin: the first frame that matches one of the next two (frame 0 unless it is blank)
    origin = -1
    cache: dict[tuple[int, int], PairResult] = {}
    for f in range(K - 1):
        for j in (f + 1, f + 2):
            if j < K:
                cache[(f, j)] = pair(f, j)
                if cache[(f, j)].valid:
                    origin = f
                    break
        if origin >= 0:
            break
    if origin >= 0:
        drift[origin] = 0.0
        valid[origin] = True
        last = origin
        for k in range(origin + 1, K):
            r = cache.pop((last, k), None) or pair(last, k)
            pairs[k] = r
            n_used[k], n_rej[k], n_blank[k], quality[k] = r.n_used, r.n_rejected, r.n_blank, r.quality
            if r.valid:
                steps[k] = r.shift
                ref[k] = last
                drift[k] = drift[last] + r.shift
                valid[k] = True
                last = k
            if progress is not None:
                progress()
    bad = [k for k in range(K) if not valid[k]]
    if bad:
        shown = ", ".join(str(k) for k in bad[:20]) + (" ..." if len(bad) > 20 else "")
        warnings.warn(f"{len(bad)} of {K} frames have no usable texture (blank, tip lost or scene changed) "
                      f"and get no drift value: frames {shown}.", stacklevel=2)
    return SequenceResult(drift, steps, ref, valid, n_used, n_rej, n_blank, quality, origin, pairs, p)


@dataclass(frozen=True, slots=True)
class TrackerState:
    """State of the live measurement loop (Fig. 3, paper 2): the last frame with a number and its drift.

    Attributes
    ----------
    n_frames : int
        Frames seen so far.
    ref_gradient : ndarray or None
        Gradient image of the last frame with a number.
    ref_index : int
        Its index (-1 before the first frame).
    ref_drift : ndarray, shape (2,)  [px]
        Its drift relative to the origin (frame 0).
    layout, params
        Block layout and resolved settings (set by the first frame).
    """

    n_frames: int = 0
    ref_gradient: NDArray[np.float32] | None = None
    ref_index: int = -1
    ref_drift: NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros(2))
    layout: BlockLayout | None = None
    params: EstimatorParams | None = None


def track(state: TrackerState, frame: ArrayLike, params: EstimatorParams | None = None
          ) -> tuple[TrackerState, NDArray[np.float64], PairResult | None]:
    """Measure one new frame against the last frame with a number.

    Returns
    -------
    state : TrackerState
        The new state.
    drift : ndarray, shape (2,)  [px]
        Drift of the new frame relative to frame 0 (NaN when it has no number; 0 for frame 0).
    pair : PairResult or None
        The pair result (None for the first frame).
    """
    (f,) = check_frames([frame], where="track")
    if state.params is None:
        p = params or EstimatorParams()
        g = _grad(f, p)
        lay, p = prepare(g.shape, p)
        return TrackerState(1, g, 0, np.zeros(2), lay, p), np.zeros(2), None
    p, lay = state.params, state.layout
    g = _grad(f, p)
    if g.shape != state.ref_gradient.shape:
        raise InputError(f"track: frame {state.n_frames} has shape {f.shape}, earlier frames differ.")
    r = _pair_from_gradients(state.ref_gradient, g, lay, p)
    k = state.n_frames
    if r.valid:
        d = state.ref_drift + r.shift
        return TrackerState(k + 1, g, k, d, lay, p), d, r
    return dataclasses.replace(state, n_frames=k + 1), np.full(2, np.nan), r
