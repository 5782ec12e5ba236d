"""Block phase correlation with candidate peaks and MSE verification (Sec. III.B, Eqs. (6)-(11), paper 2): public names.

The frame (a gradient image, Eq. (2), paper 2) is divided into ``b_y x b_x`` blocks (64 x 64 in the
paper), each extended to ``B_y x B_x`` (128 x 128) and weighted by the raised-cosine window of Eq. (4),
paper 2; for each block pair the normalised cross-power spectrum ``Phi = G_{k+1} G_k^* / |G_{k+1} G_k^*|``
(Eq. (9), paper 2) is inverted to the phase-correlation surface (Eqs. (10)-(11), paper 2), several
local maxima are verified by image match, and the inliers' raw cross-power gives the sub-pixel drift.

The implementation is split by concept, each module readable alone:

- :mod:`._layout`: where the blocks are (:class:`BlockLayout`);
- :mod:`._spectra`: the windowed block spectra from shared strip row FFTs;
- :mod:`._resample`: exact Fourier shift and block-mean downsampling;
- :mod:`._cross_power`: Eq. (8), paper 2 once, whitened (Eq. (9)) or summed raw;
- :mod:`._candidates`: candidate peaks and their verification;
- :mod:`._motion`: the motion vector of every block (:func:`block_motion`);
- :mod:`._subpixel`: the upsampled-DFT sub-pixel step and its refinement iteration;
- :mod:`._coarse`: the whole-image coarse stage.

Convention: ``d = (d_y, d_x)`` [px] is the displacement of the features, ``cur[y, x] = prev[y - d_y, x - d_x]``.
"""

from __future__ import annotations

from nanoctl.drift._coarse import phase_correlate_pair, whole_image_shift
from nanoctl.drift._layout import BlockLayout, auto_block_sizes, block_layout
from nanoctl.drift._motion import BlockField, block_motion
from nanoctl.drift._subpixel import refine_blocks, refine_subpixel, residual_shift

__all__ = ["BlockLayout", "block_layout", "auto_block_sizes", "BlockField", "block_motion", "whole_image_shift",
           "refine_subpixel", "refine_blocks", "residual_shift", "phase_correlate_pair"]
