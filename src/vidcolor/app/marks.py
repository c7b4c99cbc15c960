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
    return [f"rgb({r}, {g}, {b})" for r, g, b in DAVIS_PALETTE[1 : n + 1].tolist()]


def layers_to_mask(layers, size_hw: tuple[int, int], n: int = NUM_BRUSH_IDS) -> np.ndarray:
    """RGBA layers ``H W 4`` (uint8) painted over the first frame -> ``uint8 H W`` object ids (0 = background)."""
    mask = np.zeros(size_hw, np.uint8)
    colors = DAVIS_PALETTE[1 : n + 1].astype(np.int32)  # n 3
    for layer in layers or []:
        if layer is None:
            continue
        layer = np.asarray(layer)
        if layer.ndim != 3 or layer.shape[2] != 4:
            continue  # not a paint layer (no alpha)
        if layer.shape[:2] != tuple(size_hw):
            raise InputError(
                f"the painted layer is {layer.shape[1]}x{layer.shape[0]} but the video is "
                f"{size_hw[1]}x{size_hw[0]}; paint on the first frame as shown, without resizing"
            )
        painted = layer[..., 3] >= 128  # H W
        if not painted.any():
            continue
        rgb = layer[painted, :3].astype(np.int32)  # N 3
        nearest = ((rgb[:, None, :] - colors[None]) ** 2).sum(-1).argmin(1)  # N
        mask[painted] = (nearest + 1).astype(np.uint8)
    return mask


def edit_colors(n: int = NUM_BRUSH_IDS) -> list[str]:
    """The correction brush: the colours of ids 1..n (id 1 the default, as on the first frame), then black
    (background: it takes pixels off the mask)."""
    return [*brush_colors(n), "rgb(0, 0, 0)"]


def layers_to_edit(layers, base: np.ndarray, n: int = NUM_BRUSH_IDS) -> np.ndarray:
    """RGBA layers painted over a frame and its mask `base` (``uint8 H W`` ids) -> the mask with the painted
    pixels replaced by the id of the nearest brush colour, black being background (0); unpainted pixels keep
    base's ids."""
    out = np.array(base, np.uint8, copy=True)
    colors = DAVIS_PALETTE[: n + 1].astype(np.int32)  # n+1 3: 0 is black (background)
    for layer in layers or []:
        if layer is None:
            continue
        layer = np.asarray(layer)
        if layer.ndim != 3 or layer.shape[2] != 4:
            continue
        if layer.shape[:2] != out.shape:
            raise InputError(
                f"the painted layer is {layer.shape[1]}x{layer.shape[0]} but the video is "
                f"{out.shape[1]}x{out.shape[0]}; paint on the frame as shown, without resizing"
            )
        painted = layer[..., 3] >= 128
        if painted.any():
            rgb = layer[painted, :3].astype(np.int32)
            out[painted] = ((rgb[:, None, :] - colors[None]) ** 2).sum(-1).argmin(1).astype(np.uint8)
    return out


def is_painted(layers) -> bool:
    """True when a layer holds a painted pixel (alpha at least half)."""
    return any(
        np.asarray(x).ndim == 3 and np.asarray(x).shape[2] == 4 and (np.asarray(x)[..., 3] >= 128).any()
        for x in layers or []
        if x is not None
    )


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
