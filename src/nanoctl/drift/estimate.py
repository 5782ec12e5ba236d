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
   outlier rejection (mean and threshold as printed, or median/MAD); inliers that
   disagree on the integer cell, or too few of them, send the pair to the match
   verification of the whole image (:func:`~nanoctl.drift._candidates.verify_by_match`);
5. frame drift: the mean of the inlier vectors (as printed) or, with
   ``subpixel=True``, the upsampled-DFT refinement of their combined
   cross-power spectrum around it;
6. a frame with fewer than ``min_valid_blocks`` usable inlier blocks (blank, tip
   lost, scene replaced) gets no number (NaN) and ``valid=False``.

:func:`estimate_sequence` measures each frame directly against a keyframe
(re-anchored when overlap or match quality drops) and against the previous
frame, then solves all pairwise measurements for globally consistent drifts
(weighted least squares over their graph, :mod:`nanoctl.drift._graph`); frames
without a number are named in one warning.

Sign convention: ``(dy, dx)`` [px] is the displacement of the features,
``dx > 0`` when they appear at larger column index than in the reference.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanoctl.drift._candidates import verify_by_match
from nanoctl.drift._graph import solve_graph
from nanoctl.drift._masked import refine_masked, refine_rows
from nanoctl.drift.gradient import GRADIENTS, gradient_image, unit_gradient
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
    local_radius : int  [px]
        In a sequence, a frame is first measured with each block's peak searched only within this many
        pixels of the displacement predicted from the previous frame (the whole search follows when that
        gives no strong match).
    masked_refine : bool
        With ``subpixel``, refine each pair's displacement on the pixels that still match (a masked correlation
        weighted by the local correlation at the block estimate, :func:`~nanoctl.drift._masked.refine_masked`;
        beyond the paper). Where manipulation rewrote 70 % of a real image it takes the error from up to
        0.37 px to below 0.1 px (docs/drift.md).
    match_window : int or None  [px]
        Side of the sliding window of that local correlation; None: a quarter of the block's smaller side
        (16 px for the paper's 64 px blocks).
    verify_match : bool
        With ``masked_refine``, verify the integer cell of a pair whose inlier blocks disagree by more than a
        pixel, and measure a pair whose blocks find no common peak, by the matched area of the whole image at
        each candidate integer shift (:func:`~nanoctl.drift._candidates.verify_by_match`; beyond the paper): on
        periodic texture (the Si(7x7) lattice) a wrong peak one period or a few pixels away can win in every
        block, and where 70 % of the area changed no single block may see the 30 % that did not
        (docs/drift.md, "Lattice aliases").
    vertical_below : float
        With ``masked_refine`` and the horizontal gradient, a pair whose refinement matched less than this
        fraction of the area (its mean match weight) is refined on the vertical gradient images too, blind to
        the scan lines' offsets (:func:`~nanoctl.drift._masked.refine_rows`), and the two are combined
        (:func:`_masked`; beyond the paper; 0: never). The horizontal gradient of Eq. (2), paper 2 carries the y
        displacement only through the texture: on the Si(7x7) STM image with 70 % of the area rewritten that
        left up to 0.14 px in y (docs/drift.md, "Precision of the pairs"). Heavy manipulation with 30 %
        unchanged matches 0.01-0.19 of the area, the benchmark's simulated frames 0.51-0.73 (which never pay).
    refine_max_pixels : int
        The refinement uses at most this many pixels: the central rows of a larger frame (its cost, three
        whole-image FFTs, grows with the area; 2^17 = 256 x 512, half of a 512 x 512 frame; docs/drift.md).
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
    reanchor_overlap : float
        A sequence re-anchors its keyframe at a frame overlapping it less than this fraction of the image ...
    reanchor_fraction : float
        ... or matching it with fewer than this fraction of the inliers (or of the peak quality) of the
        keyframe's first match.
    old_keyframes : int
        Earlier keyframes a frame is measured against when the current keyframe does not match (well).
    min_pair_overlap : float
        A frame is not measured against a keyframe that the provisional drifts say overlaps it less than this
        fraction of the image.
    max_disagreement_px : float  [px]
        A frame whose measurements disagree with the least-squares solution by more than this is flagged
        and gets no number.
    """

    block: tuple[int, int] | None = None
    search: tuple[int, int] | None = None
    gradient: str = "horizontal"
    n_candidates: int = 4  # Deviation: "several candidates" (Sec. III.B, paper 2); the number is ours
    min_overlap: float = 0.5
    normalised_mse: bool = True
    local_radius: int = 3
    masked_refine: bool = True
    match_window: int | None = None
    verify_match: bool = True
    vertical_below: float = 0.35
    refine_max_pixels: int = 2**17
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
    reanchor_overlap: float = 0.8
    reanchor_fraction: float = 0.5
    old_keyframes: int = 2
    min_pair_overlap: float = 0.3
    max_disagreement_px: float = 0.5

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
        if not (0.0 < self.reanchor_overlap <= 1.0) or not (0.0 <= self.reanchor_fraction <= 1.0):
            raise InputError("reanchor_overlap must be in (0, 1] and reanchor_fraction in [0, 1].")
        if not 0.0 <= self.vertical_below <= 1.0:
            raise InputError(f"vertical_below must be in [0, 1], got {self.vertical_below}.")
        if self.refine_max_pixels < 1:
            raise InputError(f"refine_max_pixels must be >= 1, got {self.refine_max_pixels}.")
        if self.match_window is not None and self.match_window < 4:
            raise InputError(f"match_window must be >= 4 px, got {self.match_window}.")
        if self.local_radius < 2:
            raise InputError(f"local_radius must be >= 2 px, got {self.local_radius}.")
        if self.old_keyframes < 0 or not self.max_disagreement_px > 0:
            raise InputError("old_keyframes must be >= 0 and max_disagreement_px > 0 px.")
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
    verified : bool
        Measured at the integer shift that the matched area of the whole image chose, after the blocks disagreed
        or found no common peak (``EstimatorParams.verify_match``): a sequence then also measures the frame
        against its previous frame, since such a pair is less precise than one the blocks agree on.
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
    verified: bool = False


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
    return _gradient(h, p)[0]


def _gradient(h: NDArray[np.float64], p: EstimatorParams) -> tuple[NDArray[np.float32], float]:
    """:func:`_grad` and the gradient's RMS before scaling (NaN or inf when ``h`` holds NaN or inf)."""
    if p.smooth_px > 0:
        from scipy.ndimage import gaussian_filter

        h = gaussian_filter(h, p.smooth_px, mode="nearest")
    if p.gradient != "none":
        # one compiled pass: the gradient and the unit-RMS scaling below
        rms = np.empty(1)
        g = unit_gradient(np.ascontiguousarray(h, dtype=np.float64), p.gradient == "vertical",
                          np.empty(h.shape, dtype=np.float32), rms)
        return g, float(rms[0])
    g = gradient_image(h, p.gradient, dtype=np.float64)
    # scale to unit RMS: heights in metres (~1e-9) would make float32 spectra products denormal (slow, inexact)
    s = float(np.sqrt(np.mean(g * g)))
    return (g / s if s > 0 else g).astype(np.float32), s


def _uses_vertical(p: EstimatorParams) -> bool:
    """Whether weak pairs are refined on the vertical gradient images too (``params.vertical_below``)."""
    return p.vertical_below > 0 and p.gradient == "horizontal" and p.masked_refine and p.subpixel


def _vertical(h: NDArray[np.float64], p: EstimatorParams) -> tuple[NDArray[np.float32], float]:
    """The vertical gradient image of the heights ``h`` ("defined similarly", Sec. III.A, paper 2), low-passed as
    the horizontal one, unit RMS, and its RMS before scaling (:func:`_gradient`): its scan lines' offsets stay in,
    for the refinement to fit."""
    return _gradient(h, dataclasses.replace(p, gradient="vertical"))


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
                         p: EstimatorParams, vert=None) -> PairResult:
    return _pair_core(ga, gb, lay, p, vert=vert)[0]


def _pair_core(ga: NDArray[np.float32], gb: NDArray[np.float32], lay: BlockLayout, p: EstimatorParams,
               prev_spectra: NDArray[np.complex64] | None = None,
               cur_spectra: NDArray[np.complex64] | None = None, *, offset: tuple[int, int] | None = None,
               prev_offset: tuple[int, int] = (0, 0), fields: list | None = None,
               prev_fft: dict | None = None, cur_offset: tuple[int, int] = (0, 0),
               expect: tuple[float, float] | None = None, starts: tuple[tuple[int, int], ...] = (),
               vert=None) -> tuple[PairResult, NDArray[np.complex64]]:
    """The pair result and the current frame's block spectra (the previous frame's of the next pair).

    ``offset`` (a prediction, e.g. from the drifts measured so far) replaces the coarse stage;
    ``prev_spectra`` are the previous frame's block spectra at the windows of ``prev_offset``. The block
    field is appended to ``fields`` when given (its previous-frame spectra can be reused). ``prev_fft`` holds
    (key ``"F"``) the previous frame's whole-image ``rfft2`` for the residual iteration, filled when empty.
    ``cur_offset`` moves the current frame's windows and ``expect`` (a predicted displacement) limits each
    block's peak search to ``params.local_radius`` px around it (see
    :func:`~nanoctl.drift.phase_correlation.block_motion`). ``starts`` are further integer displacements [px]
    (a prediction) that the match verification tries when the blocks find no common peak. ``vert`` (a callable
    giving the vertical gradient images of both frames and their RMS ratio, :func:`_masked`) lets the masked
    refinement of weak pairs use them too.
    """
    coarse = (0, 0)
    if offset is not None:
        coarse = (int(offset[0]), int(offset[1]))
    elif p.coarse:
        coarse, _, _ = whole_image_shift(ga, gb, min_overlap=0.25)
    bf = block_motion(ga, gb, lay, offset=coarse, n_candidates=p.n_candidates, min_overlap=p.min_overlap,
                      normalised=p.normalised_mse, prev_spectra=prev_spectra,
                      cur_spectra=cur_spectra, prev_offset=prev_offset, cur_offset=cur_offset, expect=expect,
                      radius=p.local_radius)
    if fields is not None:
        fields.append(bf)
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
    # Deviation: Sec. III.B, paper 2 verifies each block's candidates by its own MSE only; on periodic texture a
    # wrong peak one lattice period (or, among noise peaks, a few pixels) away wins in enough blocks, and where 70 %
    # of the area changed no block may see the rest. Ours: such pairs are decided by the matched area of the whole
    # image at each candidate integer shift (docs/drift.md, "Lattice aliases")
    check = p.verify_match and p.subpixel and p.masked_refine
    if n_used < need and check and offset is None and p.coarse:
        # no common peak in enough blocks: the whole image decides between the coarse stage's shift, the caller's
        # prediction and the blocks' own votes (the best of them moved to the local maximum of the matched area)
        r = _verified_pair(ga, gb, lay, p, bf, usable, [coarse, *starts, *_modes(v[usable])], coarse, prev_fft,
                           climb=True, vert=vert)
        if r is not None:
            return r, bf.cur_spectra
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
        if expect is not None:
            # blocks at the image edge whose current window could not follow the prediction (by more than 4 px)
            # hold a large residual in their windows, which the static windows pull towards zero (about 0.4 %
            # of it on the benchmark's sequence): left out of the sub-pixel step when enough others remain
            # (a 2 px limit left too few of the 16 blocks of a 256 x 256 frame: noisier)
            follow = inl & np.all(np.abs(bf.offsets - np.round(expect)) <= 4, axis=1)
            sel = np.nonzero(_thinned(follow if follow.sum() >= need else inl, lay, need))[0]
            # the residual iteration is needed only when such blocks had to be kept (small frames, large offsets)
            iterations = 0 if follow.sum() >= need else p.refine_iterations
        else:
            sel = np.nonzero(inl)[0]
            iterations = p.refine_iterations
        # Deviation (speed): with the masked refinement to follow, the block step only gives its start, on a
        # 1/20 px grid (with its parabola within a few thousandths of a pixel of the 1/50 px one)
        dy, dx, _ = refine_blocks(bf.prev_spectra, sel, bf.cur_spectra, sel, bf.mag[sel], bf.offsets[sel],
                                  around, upsample=min(p.upsample, 20) if p.masked_refine else p.upsample,
                                  shape=lay.search)
        shift = np.array([dy, dx])
        vi = v[inl]
        if check and np.any(np.abs(vi - np.median(vi, axis=0)) > 1):
            # the inliers disagree on the integer cell (a lattice alias, or noise peaks that the robust rejection
            # let through): the matched area of the whole image picks among the cells around the block estimate
            # and the inliers' own votes (then its local maximum), and the pair is measured there
            fy, fx = int(np.floor(shift[0])), int(np.floor(shift[1]))
            cells = [(fy + u, fx + w) for u in (0, 1) for w in (0, 1)] + _modes(vi)
            r = _verified_pair(ga, gb, lay, p, bf, usable, cells, coarse, prev_fft, climb=True, vert=vert)
            if r is None:
                r = PairResult(nan2, False, lay.n_blocks, 0, int(usable.sum()), n_blank, 0.0, coarse, bf.vectors,
                               np.zeros(lay.n_blocks, dtype=bool), lay.centres,
                               "inlier blocks disagree with the matched area of the image")
            return r, bf.cur_spectra
        if p.masked_refine:
            # the pixels that still match decide the sub-pixel displacement (beyond the paper): the block windows
            # mix unchanged and new content. It replaces the residual iteration below (whose job, removing the
            # static windows' pull, the whole-image exact shift does too) unless it declines
            # at most ``refine_max_pixels``: the central rows (whole scan lines) of larger frames
            r = _masked(ga, gb, shift, lay, p, prev_fft, vert)
            if r is not None:
                start = shift
                shift, iterations = np.array(r), 0
                for _ in range(3):
                    if np.abs(shift - start).max() < 0.1:
                        break
                    r = _masked(ga, gb, shift, lay, p, prev_fft, vert)
                    if r is None or np.abs(np.array(r) - start).max() > 1:
                        break
                    start, shift = shift, np.array(r)
        if iterations > 0 and prev_fft is not None and "F" not in prev_fft:
            import scipy.fft

            prev_fft["F"] = scipy.fft.rfft2(ga, workers=1)
        for _ in range(iterations):
            # the windows are static while the content moves, which pulls a windowed correlation peak towards
            # zero by a few percent of the residual shift; so move the previous frame by the estimate (exact
            # Fourier shift) and measure what is left in the current frame's windows, which is then near zero
            ry, rx = residual_shift(ga, gb, lay, _thinned(inl, lay, need), (float(shift[0]), float(shift[1])),
                                    upsample=p.upsample,
                                    cur_spectra=bf.cur_spectra if expect is None else None,  # (moved windows)
                                    prev_fft=prev_fft.get("F") if prev_fft is not None else None)
            shift = shift + np.array([ry, rx])
    else:
        shift = mean
    return PairResult(shift, True, lay.n_blocks, n_used, n_rej, n_blank, quality, coarse, bf.vectors, inl,
                      lay.centres), bf.cur_spectra


def _window(lay: BlockLayout, p: EstimatorParams) -> int:
    """Side [px] of the local-correlation window of the masked refinement and of the match verification."""
    return p.match_window or max(4, min(lay.block) // 4)


def _masked(ga: NDArray[np.float32], gb: NDArray[np.float32], shift, lay: BlockLayout, p: EstimatorParams,
            prev_fft: dict | None, vert=None) -> tuple[float, float] | None:
    """:func:`~nanoctl.drift._masked.refine_masked` from ``shift`` on at most ``refine_max_pixels``: the central rows
    (whole scan lines) of larger frames.

    With ``vert`` (a callable giving the vertical gradient images of both frames and the ratio of their RMS
    before scaling), where the refinement matched less than ``params.vertical_below`` of the area, the pair is
    refined on those too, from the same start (:func:`~nanoctl.drift._masked.refine_rows`, blind to the scan
    lines' offsets), and the two y displacements are combined by their variances; x stays that of Eq. (2)
    (:func:`_fused`).
    """
    R, C = ga.shape
    rows = min(R, max(8, p.refine_max_pixels // C))
    r0 = (R - rows) // 2
    cache = prev_fft.setdefault("masked", {}) if prev_fft is not None else {}
    st: dict | None = {} if vert is not None else None
    start = (float(shift[0]), float(shift[1]))
    r = refine_masked(ga[r0:r0 + rows], gb[r0:r0 + rows], start, window=_window(lay, p), cache=cache, stats=st,
                      information_below=p.vertical_below)
    if r is None or st is None or "information" not in st:
        return r
    # Deviation: Sec. III.B, paper 2 uses the horizontal gradient of Eq. (2) only (it cancels the scan lines' z
    # offsets); ours adds, for weakly matching pairs, the vertical gradient with a free offset per row, which
    # cancels them as exactly, since the horizontal one carries the y displacement only through the texture
    # (docs/drift.md, "Precision of the pairs")
    va, vb, scale = vert()
    sv: dict = {}
    cv = prev_fft.setdefault("masked_v", {}) if prev_fft is not None else {}
    rv = refine_rows(va[r0:r0 + rows], vb[r0:r0 + rows], start, window=_window(lay, p), scale=scale, cache=cv,
                     stats=sv)
    if rv is None:
        return r
    return _fused(r, st["information"], rv, sv["information"])


def _fused(dh: tuple[float, float], ih: NDArray[np.float64], dv: tuple[float, float], iv: NDArray[np.float64]
           ) -> tuple[float, float]:
    """The horizontal refinement's displacement ``dh`` with its y combined with the vertical one's (beyond the paper).

    ``y = (y_h / v_h + y_v / v_v) / (1 / v_h + 1 / v_v)``, the variances ``v`` the y entries of the inverse
    Fisher information matrices ``ih`` and ``iv`` (the minimum-variance combination of two independent
    measurements); ``x = x_h``. Not the two-dimensional combination ``(I_h + I_v)^-1 (I_h d_h + I_v d_v)``: on the
    real ``.asd`` movie the vertical refinement's x was 0.7 px off the horizontal one's, per pair (18-28 of
    their standard deviations; heavy-manipulation pairs: 2-3, docs/drift.md), and it took the movie's 0 -> 55
    x 0.54 px from scikit-image's (0.41 px with x from Eq. (2)).
    """
    vh, vv = _y_variance(ih), _y_variance(iv)
    if not (vh > 0 and vv > 0):
        return dh  # an information matrix that is not positive definite: nothing to combine
    return float((dh[0] / vh + dv[0] / vv) / (1.0 / vh + 1.0 / vv)), float(dh[1])


def _y_variance(info: NDArray[np.float64]) -> float:
    """The y entry of the inverse of a 2 x 2 information matrix, ``I_xx / det I`` (NaN where ``det I <= 0``)."""
    det = info[0, 0] * info[1, 1] - info[0, 1] * info[1, 0]
    return float(info[1, 1] / det) if det > 0 else float("nan")


def _rms_ratio(ra: float, rb: float) -> float:
    """``ra / rb``, the scale of the reference's vertical gradient against the current frame's (1 where the current
    frame has none: a frame constant along its columns, which the refinement then finds nothing in)."""
    return ra / rb if rb > 0 else 1.0


def _modes(vectors: NDArray[np.float64], n: int = 3) -> list[tuple[int, int]]:
    """The ``n`` integer vectors most blocks voted for (at least two votes each), most votes first."""
    vv = vectors[np.all(np.isfinite(vectors), axis=1)].astype(np.int64)
    if vv.shape[0] < 2:
        return []
    u, c = np.unique(vv, axis=0, return_counts=True)
    order = np.argsort(-c, kind="stable")[:n]
    return [(int(u[i, 0]), int(u[i, 1])) for i in order if c[i] >= 2]


def _verified_pair(ga: NDArray[np.float32], gb: NDArray[np.float32], lay: BlockLayout, p: EstimatorParams, bf,
                   usable: NDArray[np.bool_], cands: list[tuple[int, int]], coarse: tuple[int, int],
                   prev_fft: dict | None, *, climb: bool, vert=None) -> PairResult | None:
    """The pair measured at the candidate integer shift with the largest matched area (beyond the paper).

    The blocks that match there (:func:`~nanoctl.drift._candidates.verify_by_match`) are the inliers, and the
    inlier rule applies to them (None when fewer); the sub-pixel displacement is the masked refinement from that
    shift; ``quality`` is the median phase-correlation peak of the blocks whose own peak lies within a pixel of it.
    """
    best, matched, _ = verify_by_match(ga, gb, cands, lay.core_r0, lay.core_c0, lay.block, _window(lay, p),
                                       climb=climb)
    if best is None:
        return None
    # a block matches at that shift when its local correlation passes the test of verify_by_match, or when its own
    # verified peak (peak ratio >= min_peak_ratio) lies within a pixel of it: where the unrelated content is itself
    # structured (lattice pieces pasted at random phases) the null spreads widely and the first test alone is weak
    with np.errstate(invalid="ignore"):
        near = usable & np.all(np.abs(bf.vectors - np.array(best)) <= 1, axis=1)
    matched = matched | near
    n_used = int(matched.sum())
    if n_used < min_inliers(lay.n_blocks, p):
        return None
    # the masked refinement starts at the verified integer shift itself (it converges from within a pixel): the
    # upsampled cross-power of whole windows, 70 % of whose content may be new, was measured to start it up to a
    # pixel off (Si(7x7), seed 1, frames 9 -> 10: (1.54, -1.75) for the truth (0.75, -0.66)); the mask and the
    # energy term are taken about the start, so it is run again from its own result while that moves
    shift = np.array([float(best[0]), float(best[1])])
    for _ in range(4):
        r = _masked(ga, gb, shift, lay, p, prev_fft, vert)
        if r is None or np.abs(np.array(r) - best).max() > 1:
            break  # declined, or it left the verified shift's pixel
        step, shift = np.abs(np.array(r) - shift).max(), np.array(r)
        if step < 0.01:
            break
    if np.all(shift == np.array(best)):
        return None  # the refinement declined at once: no sub-pixel displacement
    q = float(np.median(bf.peak[near])) if near.any() else 0.0
    vectors = bf.vectors.copy()
    vectors[matched] = best
    n_rej = int((usable & ~matched).sum())
    return PairResult(shift, True, lay.n_blocks, n_used, n_rej, lay.n_blocks - n_used - n_rej, float(q), coarse,
                      vectors, matched, lay.centres, "verified by the matched area of the image", True)


def _thinned(inl: NDArray[np.bool_], lay: BlockLayout, need: int) -> NDArray[np.bool_]:
    """The inlier blocks of every other row and column of the block grid, when there are at least 32 inliers.

    Deviation (speed, beyond the paper): the residual iteration measures a near-zero shift, and the masked
    refinement needs the sub-pixel sum only for its start; extended blocks of twice the block size overlap by
    half, so every other one in each direction still covers the image, at a quarter of the work. When fewer
    than ``max(need, n_inliers // 8)`` inliers lie on those rows and columns, the inliers of the diagonal
    neighbours (odd rows and odd columns), then of the others, make up the count (before, all inliers were
    taken then: one missing block of the 16 on a 512 x 512 frame tripled the cost of the sub-pixel sum).
    """
    n = int(inl.sum())
    if n < 32:
        return inl
    py = (lay.core_r0 // lay.block[0]) % 2
    px = (lay.core_c0 // lay.block[1]) % 2
    rank = np.array([[0, 2], [3, 1]])[py, px]  # even rows and columns first, then odd-odd, even-odd, odd-even
    sub = inl & (rank == 0)
    want = max(need, n // 8)
    if sub.sum() >= want:
        return sub
    order = np.argsort(np.where(inl, rank, 4), kind="stable")
    out = np.zeros_like(inl)
    out[order[:want]] = True
    return out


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

    def vert():
        (va, ra), (vb, rb) = _vertical(a, p), _vertical(b, p)
        return va, vb, _rms_ratio(ra, rb)

    return _pair_from_gradients(ga, gb, lay, p, vert if _uses_vertical(p) else None)


@dataclass(frozen=True, slots=True)
class SequenceResult:
    """Drift of every frame of a sequence.

    Attributes
    ----------
    drift : ndarray, shape (K, 2)  [px]
        ``(dy, dx)`` of each frame relative to the origin frame, from the weighted least-squares solve over
        all pairwise measurements (NaN for frames without a number: not measurable, not linked to the
        origin, or flagged).
    steps : ndarray, shape (K, 2)  [px]
        Each frame's displacement measured against its ``reference`` frame (NaN where none was valid).
    reference : ndarray of int, shape (K,)
        The frame of that measurement: its keyframe, an earlier keyframe, or the previous frame (-1: none).
    valid : ndarray of bool, shape (K,)
        The frame has a number.
    origin : int
        The frame whose drift is 0: the earliest frame of the largest group of linked frames; -1 when no
        pair matched.
    n_used, n_rejected, n_blank : ndarray of int, shape (K,)
        Blocks of the ``reference`` measurement (inliers, rejected outliers, without texture).
    quality : ndarray, shape (K,)
        Median phase-correlation peak of those inlier blocks (1 = perfect translation).
    pairs : list of PairResult or None
        The ``reference`` measurement of each frame (the failed keyframe measurement for frames without
        one; None for the first frame), for vector-field figures.
    params : EstimatorParams
        The settings, with block sizes resolved.
    residual : ndarray, shape (K,)  [px]
        Weighted RMS disagreement between the frame's measurements and the solved drifts (NaN with only
        one measurement: nothing to compare).
    flagged : ndarray of bool, shape (K,)
        Frames whose measurements disagree by more than ``params.max_disagreement_px`` (no number).
    keyframes : list of int
        The keyframes, in the order they were chosen.
    edges : list of (int, int, ndarray, float)
        Every valid pairwise measurement ``(i, j, d_j - d_i [px], weight)``.
    """

    drift: NDArray[np.float64]
    steps: NDArray[np.float64]
    reference: NDArray[np.int64]
    valid: NDArray[np.bool_]
    origin: int
    n_used: NDArray[np.int64]
    n_rejected: NDArray[np.int64]
    n_blank: NDArray[np.int64]
    quality: NDArray[np.float64]
    pairs: list
    params: EstimatorParams
    residual: NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros(0))
    flagged: NDArray[np.bool_] = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=bool))
    keyframes: list = dataclasses.field(default_factory=list)
    edges: list = dataclasses.field(default_factory=list)


def _check_frame(f: ArrayLike, k: int, shape: tuple[int, int] | None, where: str) -> NDArray[np.float64]:
    """One frame of a sequence: 2-D, the shape of the first, at least 8 x 8 px (finite: :func:`_check_finite`)."""
    a = np.asarray(f, dtype=np.float64)
    if a.ndim != 2:
        raise InputError(f"{where}: frame {k} is not 2-D (shape {a.shape}).")
    if shape is not None and a.shape != shape:
        raise InputError(f"{where}: frame {k} has shape {a.shape}, frame 0 has {shape}; all frames must match.")
    if min(a.shape) < 8:
        raise InputError(f"{where}: frames of {a.shape[0]} x {a.shape[1]} px are too small (need >= 8 px per side).")
    return a


def _check_finite(a: NDArray[np.float64], rms: float, k: int, where: str) -> None:
    """Refuse a frame holding NaN or inf; ``rms`` (:func:`_gradient`) is finite for every finite frame whose squared
    differences do not overflow, so the frame is read again only when it is not (one pass over the frame saved)."""
    if not np.isfinite(rms) and not np.all(np.isfinite(a)):
        raise InputError(f"{where}: frame {k} contains NaN or inf values.")


def _drop_unconfirmed(K: int, edges: list, strong: float, tried: list[tuple[int, int]]
                      ) -> tuple[list, NDArray[np.bool_]]:
    """Drop the frames whose only valid measurement is weak (fewer than ``strong`` inliers) although they were
    measured more than once (their other measurements failed and nothing confirms that one), and the weak
    edges that alone join two groups of frames.

    ``tried`` lists every pair measured (valid or not). Returns the remaining edges and the frames dropped
    (flagged: no number).
    """
    attempts = np.bincount(np.array([f for pr in tried for f in pr], dtype=np.int64), minlength=K)
    drop = np.zeros(K, dtype=bool)
    while True:
        cnt = np.zeros(K, dtype=np.int64)
        for i, j, _, _ in edges:
            cnt[i] += 1
            cnt[j] += 1
        new = [f for i, j, _, w in edges for f in (i, j)
               if cnt[f] == 1 and w < strong and attempts[f] >= 2 and not drop[f]]
        if not new:
            break
        drop[new] = True
        edges = [e for e in edges if not (drop[e[0]] or drop[e[1]])]
    # weak edges between groups of frames joined by strong edges are trusted only where at least two of them join
    # the same two groups (then the solve checks them against each other); a lone weak link leaves the groups
    # apart, and the smaller gets no number (nothing one could check links it to the origin)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    st = [(i, j) for i, j, _, w in edges if w >= strong]
    ii = np.array([e[0] for e in st], dtype=np.int64)
    jj = np.array([e[1] for e in st], dtype=np.int64)
    _, lab = connected_components(coo_matrix((np.ones(ii.size), (ii, jj)), shape=(K, K)), directed=False)
    pairs: dict[tuple[int, int], int] = {}
    for i, j, _, w in edges:
        if w < strong and lab[i] != lab[j]:
            key = (min(lab[i], lab[j]), max(lab[i], lab[j]))
            pairs[key] = pairs.get(key, 0) + 1
    across: dict[tuple[int, int], int] = {}  # pairs measured between two groups, valid or not
    for i, j in tried:
        if lab[i] != lab[j]:
            key = (min(lab[i], lab[j]), max(lab[i], lab[j]))
            across[key] = across.get(key, 0) + 1

    def trusted(i, j, w):
        if w >= strong or lab[i] == lab[j]:
            return True
        key = (min(lab[i], lab[j]), max(lab[i], lab[j]))
        return pairs[key] >= 2 or across[key] == 1  # a lone weak link stays when it was the only one tried

    keep = [trusted(i, j, w) for i, j, _, w in edges]
    return [e for e, u in zip(edges, keep) if u], drop


_NOT_MEASURED = PairResult(np.full(2, np.nan), False, 0, 0, 0, 0, 0.0, (0, 0), np.zeros((0, 2)),
                           np.zeros(0, dtype=bool), np.zeros((0, 2)), "not measured: predicted overlap too small")


class _Linker:
    """Measures each new frame against references and keeps the graph of pairwise measurements (streaming).

    Per frame ``k`` (only the keyframes and the previous frame are kept in memory):

    1. against the current keyframe (direct measurement, no chain of steps);
    2. against the previous frame (a second, independent link: redundancy for the least-squares solve,
       and the way through frames that cannot be matched to the keyframe);
    3. when the keyframe does not match, against up to ``params.old_keyframes`` earlier keyframes.

    The keyframe moves to ``k`` when ``k`` matches it with an overlap below ``params.reanchor_overlap`` or
    with fewer than ``params.reanchor_fraction`` of the inliers or peak quality of the keyframe's first
    match or of ``k``'s match with the previous frame (content that changed since the keyframe), or when
    ``k`` matches only other frames. It stays while frames cannot be measured, so the
    frames after them are measured directly against it. Large jumps go through the coarse stage of
    every measurement.
    """

    def __init__(self, params: EstimatorParams, where: str):
        self.p0 = params
        self.p: EstimatorParams | None = None
        self.lay: BlockLayout | None = None
        self.where = where
        self.shape: tuple[int, int] | None = None
        self.K = 0
        self.heights: dict[int, NDArray[np.float64]] = {}
        self.grads: dict[int, NDArray[np.float32]] = {}
        self.smooth: dict[int, NDArray[np.float32]] = {}
        self.vgrads: dict[int, tuple] = {}  # vertical gradient images and their RMS (weak pairs' refinement)
        self.spectra: dict[int, dict[tuple[int, int], NDArray[np.complex64]]] = {}  # per frame and window offset
        self.image_fft: dict[int, dict] = {}  # whole-image rfft2 of the keyframes (residual iteration)
        self.key = -1
        self.key_ref: tuple[int, float] | None = None  # inliers and quality of the keyframe's first match
        self.keys: list[int] = []
        self.linked: set[int] = set()
        self.edges: list[tuple[int, int, NDArray[np.float64], float]] = []
        self.attempts: list[tuple[int, int]] = []  # every pair measured, valid or not
        self.est: dict[int, NDArray[np.float64]] = {}  # provisional (causal) drift of each frame
        self.ref: list[int] = []
        self.pairs: list = []

    def _hint(self, i: int, k: int) -> tuple[int, int] | None:
        """The window offset for measuring ``k`` against ``i`` predicted from the previous frame's provisional
        drift, on a grid of ``B_y / 16`` x ``B_x / 16`` px (so the reference's spectra at that offset are reused
        while the drift stays in a cell); None (coarse stage) without a prediction or without the coarse stage."""
        if not self.p.coarse:
            return None
        d = self.est.get(k - 1, np.nan) - self.est.get(i, np.nan)
        if not np.all(np.isfinite(d)):
            return None
        qy, qx = (max(1, s // 16) for s in self.lay.search)
        return int(qy * np.round(d[0] / qy)), int(qx * np.round(d[1] / qx))

    def _predict(self, i: int, k: int) -> tuple[float, float] | None:
        """The displacement of ``k`` against ``i`` predicted by the previous frame's provisional drift (None
        without one or without the coarse stage).

        Not constant velocity: frames drifting by more than the local search's few pixels per frame then
        take the whole search with its residual iteration, which was more accurate on simulated sequences
        with pushed particles (0.11 against 0.19 px per step; ``tests/drift/test_estimate.py``)."""
        if not self.p.coarse:
            return None
        d = self.est.get(k - 1, np.nan) - self.est.get(i, np.nan)
        return (float(d[0]), float(d[1])) if np.all(np.isfinite(d)) else None

    def _local_pair(self, i: int, j: int, pred: tuple[float, float]) -> PairResult:
        """``j`` against ``i`` with the current frame's windows moved by the prediction and each block's peak
        searched near it; ``i``'s spectra (unmoved windows) are kept for the next frames."""
        fields: list = []
        cached = self.spectra.setdefault(i, {})
        o = (int(np.round(pred[0])), int(np.round(pred[1])))
        r, cs = _pair_core(self.grads[i], self.grads[j], self.lay, self.p_local, prev_spectra=cached.get((0, 0)),
                           cur_spectra=self.spectra.get(j, {}).get((0, 0)) if o == (0, 0) else None,
                           offset=(0, 0), fields=fields, cur_offset=o, expect=pred,
                           prev_fft=self.image_fft.setdefault(i, {}), vert=self._vert(i, j))
        cached[(0, 0)] = fields[0].prev_spectra
        if o == (0, 0):
            self.spectra.setdefault(j, {})[(0, 0)] = cs
        return r

    def _measure(self, i: int, j: int) -> PairResult:
        p = self.p
        self.attempts.append((i, j))
        hint = self._hint(i, j)
        pred = self._predict(i, j)
        r = None
        if pred is not None:
            # Deviation (speed, beyond the paper): a frame is first measured near its predicted displacement
            # (windows moved with it, a local peak search); the whole search runs only when that fails
            r = self._local_pair(i, j, pred)
            if not r.valid or r.n_used < self._strong():
                r = None
        if r is None and hint is not None:
            # Deviation (speed, beyond the paper): the coarse stage runs only when the predicted offset fails
            r = self._block_pair(i, j, hint)
            if not r.valid or r.n_used < self._strong():
                r = None
        if r is None:
            near = () if pred is None else ((int(np.round(pred[0])), int(np.round(pred[1]))),)
            r = self._block_pair(i, j, None, near)
        if not r.valid and p.retry_smooth_px > 0:
            p2 = dataclasses.replace(p, smooth_px=p.retry_smooth_px)
            for n in (i, j):
                if n not in self.smooth:
                    self.smooth[n] = _grad(self.heights[n], p2)
            r2 = _pair_from_gradients(self.smooth[i], self.smooth[j], self.lay, p2)
            if r2.valid:
                r = dataclasses.replace(r2, message=f"measured after a {p.retry_smooth_px:g} px low-pass")
        if r.valid:
            self.edges.append((i, j, np.asarray(r.shift, dtype=np.float64), float(r.n_used)))
            self.linked.update((i, j))
        return r

    def _block_pair(self, i: int, j: int, offset: tuple[int, int] | None, starts: tuple = ()) -> PairResult:
        """One measurement of ``j`` against ``i``, reusing and keeping the block spectra of both frames (``starts``:
        see :func:`_pair_core`)."""
        fields: list = []
        cached = self.spectra.get(i, {})
        po = offset if offset is not None and offset in cached else (0, 0)
        p = self.p if not (i == j - 1 and i != self.key) else self.p_neighbour
        r, cs = _pair_core(self.grads[i], self.grads[j], self.lay, p, prev_spectra=cached.get(po),
                           cur_spectra=self.spectra.get(j, {}).get((0, 0)), offset=offset, prev_offset=po,
                           fields=fields, prev_fft=self.image_fft.setdefault(i, {}), starts=starts,
                           vert=self._vert(i, j))
        self.spectra.setdefault(j, {})[(0, 0)] = cs
        bf = fields[0]
        off = (int(r.coarse[0]), int(r.coarse[1]))
        if off not in cached and len(cached) < 4:
            self.spectra.setdefault(i, {})[off] = bf.prev_spectra
        return r

    def _vert(self, i: int, j: int):
        """The vertical gradient images of frames ``i`` and ``j`` and the ratio of their RMS (:func:`_vertical`),
        computed when first asked for and kept with the frame; None when the estimator does not use them."""
        if not _uses_vertical(self.p):
            return None

        def get():
            for n in (i, j):
                if n not in self.vgrads:
                    self.vgrads[n] = _vertical(self.heights[n], self.p)
            return self.vgrads[i][0], self.vgrads[j][0], _rms_ratio(self.vgrads[i][1], self.vgrads[j][1])

        return get

    def add(self, frame: ArrayLike) -> int:
        """Measure one more frame; returns its index."""
        k = self.K
        h = _check_frame(frame, k, self.shape, self.where)
        if self.p is None:
            g, rms = _gradient(h, self.p0)
            _check_finite(h, rms, k, self.where)
            self.lay, self.p = prepare(g.shape, self.p0)
            # Deviation (speed): the neighbour measurement (a small step) skips the residual iteration of the
            # sub-pixel step; the keyframe measurement keeps it
            self.p_neighbour = dataclasses.replace(self.p, refine_iterations=0)
            # the windows of the local measurement move with the prediction: the residual left in them is below
            # a pixel, so the static-window pull that the residual iteration removes is negligible; it runs only
            # when too few windows could follow (see _pair_core)
            self.p_local = self.p
            self.shape = h.shape
        else:
            g, rms = _gradient(h, self.p)
            _check_finite(h, rms, k, self.where)
        self.heights[k], self.grads[k] = h, g
        self.K += 1
        p = self.p
        R, C = self.shape
        if self.key < 0:
            self.key = k
            self.est[k] = np.zeros(2)
            self.keys.append(k)
            self.ref.append(-1)
            self.pairs.append(None)
            return k
        strong = self._strong()

        def is_strong(r: PairResult) -> bool:
            # a verified pair (its blocks disagreed) is less precise: the previous frame is measured too
            return r.valid and r.n_used >= strong and not r.verified

        # frames predicted (from the previous frame's provisional drift) to overlap k too little are not measured
        # against it: a match there could only be an artefact (fixed scan pattern, a lattice alias)
        rk = self._measure(self.key, k) if self._may_overlap(self.key, k) else _NOT_MEASURED
        found = [(self.key, rk)] if rk.valid else []
        rp = None
        if k - 1 != self.key and not is_strong(rk):
            rp = self._measure(k - 1, k)
            if rp.valid:
                found.append((k - 1, rp))
        if not is_strong(rk):
            # the keyframe does not match (well): measure directly against the keyframes before it
            for o in [x for x in reversed(self.keys) if x not in (self.key, k - 1) and x in self.grads
                      and self._may_overlap(x, k)][:p.old_keyframes]:
                ro = self._measure(o, k)
                if ro.valid:
                    found.append((o, ro))
                    if is_strong(ro):
                        break
        best_ref, best = (-1, None)
        if found:
            best_ref, best = (self.key, rk) if is_strong(rk) else max(
                found, key=lambda x: (is_strong(x[1]), x[1].n_used))
        if is_strong(rk):
            if self.key_ref is None:
                self.key_ref = (rk.n_used, rk.quality)
            dy, dx = rk.shift
            overlap = max(0.0, 1 - abs(dy) / R) * max(0.0, 1 - abs(dx) / C)
            # what the keyframe match should give: its first match, or the previous frame's match when better
            ref_n, ref_q = self.key_ref
            if rp is not None and rp.valid:
                ref_n, ref_q = max(ref_n, rp.n_used), max(ref_q, rp.quality)
            if (overlap < p.reanchor_overlap or rk.n_used < p.reanchor_fraction * ref_n
                    or rk.quality < p.reanchor_fraction * ref_q):
                self._new_key(k)
        elif best is not None and is_strong(best):
            self._new_key(k)  # k matches other frames well but not the keyframe: it anchors what follows
        elif not found and self.key not in self.linked:
            # the keyframe never matched anything (a blank first frame): it is replaced, not kept
            self.keys.remove(self.key)
            self._new_key(k)
            self.est[k] = np.zeros(2)  # a provisional origin
        # otherwise (only weak matches, or none) the keyframe stays: the next frames are measured against it
        self.ref.append(best_ref)
        self.pairs.append(best if best is not None else (rk if rk is not _NOT_MEASURED else rp))
        self.est[k] = self.est[best_ref] + best.shift if best is not None and best_ref in self.est else np.nan
        self._forget(k)
        return k

    def _strong(self) -> int:
        """Inliers of a strong match: twice the inlier rule (at most all blocks)."""
        return min(2 * min_inliers(self.lay.n_blocks, self.p), self.lay.n_blocks)

    def _may_overlap(self, i: int, k: int) -> bool:
        """False when the provisional drifts put frame ``i`` and the previous frame ``k - 1`` less than
        ``params.min_pair_overlap`` of the image apart (unknown drifts: True)."""
        d = self.est.get(k - 1, np.nan) - self.est.get(i, np.nan)
        if not np.all(np.isfinite(d)):
            return True
        R, C = self.shape
        return max(0.0, 1 - abs(d[0]) / R) * max(0.0, 1 - abs(d[1]) / C) >= self.p.min_pair_overlap

    def _new_key(self, k: int) -> None:
        self.key = k
        self.key_ref = None
        self.keys.append(k)

    def _forget(self, k: int) -> None:
        """Keep only what the next frames can be measured against: the keyframes in use and frame ``k``."""
        keep = {k, self.key, *[x for x in reversed(self.keys) if x != self.key][:self.p.old_keyframes]}
        for d in (self.heights, self.grads, self.smooth, self.vgrads, self.spectra, self.image_fft):
            for n in [n for n in d if n not in keep]:
                del d[n]

    def solve(self):
        """The trusted edges and the graph solution over them (unconfirmed frames flagged)."""
        K, p = self.K, self.p
        edges, unconfirmed = _drop_unconfirmed(K, self.edges, self._strong() if self.lay else 0, self.attempts)
        sol = solve_graph(K, edges, max_disagreement_px=p.max_disagreement_px)
        return edges, dataclasses.replace(sol, flagged=sol.flagged | unconfirmed)

    def result(self) -> SequenceResult:
        """Solve the graph of measurements for the drift of every frame."""
        K, p = self.K, self.p
        edges, sol = self.solve()
        steps = np.full((K, 2), np.nan)
        ref = np.array(self.ref, dtype=np.int64)
        n_used = np.zeros(K, dtype=np.int64)
        n_rej = np.zeros(K, dtype=np.int64)
        n_blank = np.zeros(K, dtype=np.int64)
        quality = np.zeros(K)
        for k, r in enumerate(self.pairs):
            if r is not None:
                n_used[k], n_rej[k], n_blank[k], quality[k] = r.n_used, r.n_rejected, r.n_blank, r.quality
                if r.valid:
                    steps[k] = r.shift
        valid = np.all(np.isfinite(sol.drift), axis=1)
        kept = [e for e, u in zip(edges, sol.kept) if u]
        return SequenceResult(sol.drift, steps, ref, valid, sol.origin, n_used, n_rej, n_blank, quality,
                              list(self.pairs), p, sol.residual, sol.flagged, list(self.keys), kept)


def estimate_sequence(frames: ArrayLike | list | Iterable, params: EstimatorParams | None = None, *,
                      progress=None, where: str = "estimate_sequence") -> SequenceResult:
    """Drift of every frame relative to the origin frame, from keyframe and neighbour measurements solved globally.

    Each frame is measured directly against a keyframe (and against the previous frame); the keyframe is
    re-anchored when overlap or match quality drops; frames after unmeasurable ones are measured directly
    against the keyframes before them. All valid pairwise measurements are then made consistent by a
    weighted least-squares solve over their graph (:func:`~nanoctl.drift._graph.solve_graph`); a frame
    whose measurements disagree is flagged and gets no number. Frames are read one at a time, so an
    iterator of frames is processed with flat memory.

    Parameters
    ----------
    frames : array_like, shape (K, rows, cols), or an iterable of 2-D arrays
        Height images in acquisition order.
    params : EstimatorParams, optional
    progress : callable, optional
        Called with no arguments after each frame (e.g. a tqdm ``update``).
    where : str
        What the frames are (e.g. the file they came from), named in the error on a bad frame.

    Returns
    -------
    SequenceResult

    Warns
    -----
    UserWarning
        Naming the frames that got no number.
    """
    p = params or EstimatorParams()
    if isinstance(frames, np.ndarray) and frames.ndim != 3:
        raise InputError(f"estimate_sequence: expected a stack (frames, rows, columns), got shape {frames.shape}.")
    lk = _Linker(p, where)
    for f in frames:
        lk.add(f)
        if progress is not None:
            progress()
    if lk.K == 0:
        raise InputError("estimate_sequence: no frames.")
    res = lk.result()
    bad = [k for k in range(res.drift.shape[0]) if not res.valid[k]]
    if bad:
        shown = ", ".join(str(k) for k in bad[:20]) + (" ..." if len(bad) > 20 else "")
        nf = int(res.flagged.sum())
        why = f"; {nf} of them flagged: their measurements disagree" if nf else ""
        warnings.warn(f"{len(bad)} of {lk.K} frames get no drift value (blank, tip lost, scene changed or not "
                      f"linked to the origin{why}): frames {shown}.", stacklevel=2)
    return res


@dataclass(frozen=True, slots=True)
class TrackerState:
    """State of the live measurement loop (Fig. 3, paper 2).

    Attributes
    ----------
    n_frames : int
        Frames seen so far.
    linker : object or None
        The keyframes, the previous frame and the graph of measurements so far (updated in place by
        :func:`track`; a state is therefore not reusable after the next call).
    """

    n_frames: int = 0
    linker: Any = None


def track(state: TrackerState, frame: ArrayLike, params: EstimatorParams | None = None
          ) -> tuple[TrackerState, NDArray[np.float64], PairResult | None]:
    """Measure one new frame (against the keyframe and the previous frame) and solve for its drift.

    Returns
    -------
    state : TrackerState
        The new state.
    drift : ndarray, shape (2,)  [px]
        Drift of the new frame relative to the origin, from the measurements so far (NaN when it has no
        number; 0 for the origin).
    pair : PairResult or None
        The frame's reference measurement (None for the first frame).
    """
    lk = state.linker if state.linker is not None else _Linker(params or EstimatorParams(), "track")
    k = lk.add(frame)
    if k == 0:
        return TrackerState(lk.K, lk), np.zeros(2), None  # the provisional origin until a pair says otherwise
    _, sol = lk.solve()
    return TrackerState(lk.K, lk), sol.drift[k].copy(), lk.pairs[k]
