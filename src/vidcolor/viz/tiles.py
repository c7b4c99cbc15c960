"""Pictures made of tiles, the one way: frames side by side with white gaps, rows of them, chosen columns.

Every strip (tracking overlays, PCA, colorization, skeletons, track-points) is `strip` or `join_tiles`; pictures are
written with `vidcolor.io.images.write_rgb` (the one PNG writer). Images are ``uint8 H W 3`` RGB.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vidcolor.errors import InputError


def column_indices(num_frames: int, max_columns: int) -> np.ndarray:
    """Up to `max_columns` evenly spaced frame indices, first and last included."""
    return np.unique(np.linspace(0, num_frames - 1, min(num_frames, max_columns)).round().astype(int))


def join_tiles(tiles: Sequence[np.ndarray], gap_px: int = 4, axis: int = 1) -> np.ndarray:
    """Images ``uint8 H W 3`` of one height side by side (axis 1; axis 0: one width, stacked) with white gaps."""
    shape = list(tiles[0].shape)
    shape[axis] = gap_px
    gap = np.full(shape, 255, dtype=np.uint8)
    parts = [tiles[0]]
    for tile in tiles[1:]:
        parts += [gap, tile]
    return np.concatenate(parts, axis=axis)


def strip(
    rows: Sequence[np.ndarray], max_columns: int = 8, gap_px: int = 2, indices: Sequence[int] | None = None
) -> np.ndarray:
    """A picture of a few frames: each row a video ``uint8 T H W 3`` (e.g. frames | PCA), columns the frames
    `indices` (default: up to `max_columns` evenly spaced), white gaps between tiles -> ``uint8 H' W' 3``."""
    if any(r.shape != rows[0].shape for r in rows):
        raise InputError(f"strip rows differ in shape: {[r.shape for r in rows]}")
    cols = column_indices(len(rows[0]), max_columns) if indices is None else list(indices)
    return join_tiles([join_tiles([r[t] for t in cols], gap_px) for r in rows], gap_px, axis=0)


def side_by_side(*videos: np.ndarray, gap_px: int = 2) -> np.ndarray:
    """Videos ``uint8 T H W 3`` of one size next to each other (white gap) -> ``uint8 T H W' 3``."""
    return join_tiles(videos, gap_px, axis=2)
