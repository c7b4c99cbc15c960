"""First-frame marks made in the page: brush layers -> an object-id mask, clicked points -> (x, y).

The brush paints in the DAVIS palette, one colour per object id (`brush_colors`): a painted pixel (alpha at least
half) is the id whose colour is nearest; later layers paint over earlier ones, erased pixels are background.
"""

from __future__ import annotations

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.images import DAVIS_PALETTE

NUM_BRUSH_IDS = 6


def brush_colors(n: int = NUM_BRUSH_IDS) -> list[str]:
    """CSS colours of object ids 1..n (the palette the masks are written in)."""
    return [f"rgb({r}, {g}, {b})" for r, g, b in DAVIS_PALETTE[1: n + 1].tolist()]


def layers_to_mask(layers, size_hw: tuple[int, int], n: int = NUM_BRUSH_IDS) -> np.ndarray:
    """RGBA layers ``H W 4`` (uint8) painted over the first frame -> ``uint8 H W`` object ids (0 = background)."""
    mask = np.zeros(size_hw, np.uint8)
    colors = DAVIS_PALETTE[1: n + 1].astype(np.int32)                       # n 3
    for layer in layers or []:
        if layer is None:
            continue
        layer = np.asarray(layer)
        if layer.ndim != 3 or layer.shape[2] != 4:
            continue                                                        # not a paint layer (no alpha)
        if layer.shape[:2] != tuple(size_hw):
            raise InputError(f"the painted layer is {layer.shape[1]}x{layer.shape[0]} but the video is "
                             f"{size_hw[1]}x{size_hw[0]}; paint on the first frame as shown, without resizing")
        painted = layer[..., 3] >= 128                                      # H W
        if not painted.any():
            continue
        rgb = layer[painted, :3].astype(np.int32)                           # N 3
        nearest = ((rgb[:, None, :] - colors[None]) ** 2).sum(-1).argmin(1)  # N
        mask[painted] = (nearest + 1).astype(np.uint8)
    return mask


def mask_to_layer(mask: np.ndarray, alpha: int = 160) -> np.ndarray:
    """Object ids ``uint8 H W`` -> an RGBA paint layer ``H W 4`` in the brush's colours (`layers_to_mask` reads it
    back as the same ids, for ids 1..NUM_BRUSH_IDS): a mask to edit in the editor, half see-through."""
    layer = np.zeros((*mask.shape, 4), np.uint8)
    shown = (mask > 0) & (mask <= NUM_BRUSH_IDS)
    layer[shown, :3] = DAVIS_PALETTE[mask[shown]]
    layer[shown, 3] = alpha
    return layer


def describe(mask: np.ndarray) -> str:
    """One line: the objects of a mask, their pixels and boxes (x0..x1, y0..y1)."""
    parts = []
    for k in np.unique(mask[mask > 0]).tolist():
        ys, xs = np.nonzero(mask == k)
        parts.append(f"object {k}: {len(xs)} px in x {xs.min()}..{xs.max()}, y {ys.min()}..{ys.max()}")
    return "; ".join(parts) if parts else "no object"


def clicked(points: list, index) -> list:
    """`points` with the click at `index` ((x, y) pixels of the shown first frame) appended."""
    if index is None or len(index) != 2:
        return list(points)
    return [*points, (float(index[0]), float(index[1]))]
