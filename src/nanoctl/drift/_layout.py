"""Block layout of a frame: the grid of blocks and their extended (search) blocks (Sec. III.B, paper 2).

The frame is divided into ``b_y x b_x`` blocks (64 x 64 in the paper); each is extended to
``B_y x B_x`` (128 x 128) around it. This module only says where they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["BlockLayout", "auto_block_sizes", "block_layout"]


@dataclass(frozen=True, slots=True)
class BlockLayout:
    """Where the blocks of an image are.

    Attributes
    ----------
    shape : (rows, cols)
        Image shape.
    block, search : (int, int)
        Block ``(b_y, b_x)`` and extended block ``(B_y, B_x)`` sizes [px].
    grid : (int, int)
        Number of blocks along y and x.
    core_r0, core_c0 : ndarray of int64, shape (n_blocks,)
        Top-left corners of the blocks.
    ext_r0, ext_c0 : ndarray of int64, shape (n_blocks,)
        Top-left corners of the extended blocks, centred on the blocks and moved inside the image at its edges.
    """

    shape: tuple[int, int]
    block: tuple[int, int]
    search: tuple[int, int]
    grid: tuple[int, int]
    core_r0: NDArray[np.int64]
    core_c0: NDArray[np.int64]
    ext_r0: NDArray[np.int64]
    ext_c0: NDArray[np.int64]

    @property
    def n_blocks(self) -> int:
        """Number of blocks."""
        return int(self.core_r0.size)

    @property
    def centres(self) -> NDArray[np.float64]:
        """Block centres ``(row, col)`` [px], shape (n_blocks, 2)."""
        return np.stack([self.core_r0 + (self.block[0] - 1) / 2, self.core_c0 + (self.block[1] - 1) / 2], axis=1)


def auto_block_sizes(shape: tuple[int, int], *, block: tuple[int, int] = (64, 64), min_blocks: int = 4,
                     min_block: int = 16) -> tuple[tuple[int, int], tuple[int, int]]:
    """Block and extended-block sizes for an image: the paper's 64/128 when they fit, else halved.

    The block is halved (per axis) until the extended block ``2 b`` fits in the image and there are
    at least ``min_blocks`` blocks, but not below ``min_block`` pixels.
    """
    by, bx = (int(v) for v in block)
    R, C = shape
    while True:
        changed = False
        if 2 * by > R and by > min_block:
            by, changed = max(min_block, by // 2), True
        if 2 * bx > C and bx > min_block:
            bx, changed = max(min_block, bx // 2), True
        if not changed and (R // by) * (C // bx) < min_blocks and max(by, bx) > min_block:
            by, bx, changed = max(min_block, by // 2), max(min_block, bx // 2), True
        if not changed:
            break
    return (by, bx), (2 * by, 2 * bx)


def block_layout(shape: tuple[int, int], block: tuple[int, int], search: tuple[int, int]) -> BlockLayout:
    """The grid of ``block`` blocks (centred in the image) and their ``search``-sized extensions.

    Raises
    ------
    InputError
        When the image is smaller than one extended block, or the sizes are inconsistent.
    """
    R, C = (int(s) for s in shape)
    by, bx = (int(s) for s in block)
    By, Bx = (int(s) for s in search)
    if by < 4 or bx < 4 or By < by or Bx < bx:
        raise InputError(f"block sizes: need 4 <= block <= extended block, got block {block}, extended {search}.")
    if R < By or C < Bx:
        raise InputError(f"image of {R} x {C} px is smaller than one extended block of {By} x {Bx} px; "
                         "use smaller blocks (block size >= 4 px).")
    ny, nx = R // by, C // bx
    oy, ox = (R - ny * by) // 2, (C - nx * bx) // 2
    rr, cc = np.meshgrid(oy + by * np.arange(ny), ox + bx * np.arange(nx), indexing="ij")
    core_r0 = rr.ravel().astype(np.int64)
    core_c0 = cc.ravel().astype(np.int64)
    # Deviation: the paper does not say what an extended block does at the image edge; we move it inside
    # the image (it still contains its block), rather than padding with zeros.
    ext_r0 = np.clip(core_r0 - (By - by) // 2, 0, R - By).astype(np.int64)
    ext_c0 = np.clip(core_c0 - (Bx - bx) // 2, 0, C - Bx).astype(np.int64)
    return BlockLayout((R, C), (by, bx), (By, Bx), (ny, nx), core_r0, core_c0, ext_r0, ext_c0)
