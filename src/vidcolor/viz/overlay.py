"""Mask overlays: frame blended with DAVIS palette colors plus contours; PNG per frame, strips, MP4."""

# Function-local imports: the video writer only when a video is written.

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from vidcolor.io.images import DAVIS_PALETTE, write_rgb
from vidcolor.viz.tiles import join_tiles


def overlay(frame: np.ndarray, mask: np.ndarray, alpha: float = 0.5, contour_px: int = 2) -> np.ndarray:
    """Blend `uint8 H W 3` RGB with the palette color of each object id in `int H W`; draw each object's contour."""
    frame = np.asarray(frame, dtype=np.uint8)
    mask = np.asarray(mask)
    fg = mask > 0  # H W
    out = frame.copy()
    colors = DAVIS_PALETTE[mask[fg].astype(np.uint8)].astype(np.float32)  # N 3, the foreground pixels only
    out[fg] = ((1 - alpha) * frame[fg] + alpha * colors).astype(np.uint8)
    return _contours(out, mask, contour_px)


def overlay_reference(frame: np.ndarray, mask: np.ndarray, alpha: float = 0.5, contour_px: int = 2) -> np.ndarray:
    """`overlay` blending every pixel (the reference the foreground-only `overlay` is tested against)."""
    frame = np.asarray(frame, dtype=np.uint8)
    mask = np.asarray(mask)
    colors = DAVIS_PALETTE[mask.astype(np.uint8)].astype(np.float32)  # H W 3
    fg = (mask > 0)[..., None]
    out = np.where(fg, (1 - alpha) * frame + alpha * colors, frame).astype(np.uint8)
    return _contours(out, mask, contour_px)


def _contours(out: np.ndarray, mask: np.ndarray, contour_px: int) -> np.ndarray:
    """Draw each object's outer contour in its palette color onto `out` ``uint8 H W 3`` (in place)."""
    for k in np.unique(mask):
        if k == 0:
            continue
        contours, _ = cv2.findContours((mask == k).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        color = tuple(int(c) for c in DAVIS_PALETTE[int(k)])
        cv2.drawContours(out, contours, -1, color, contour_px)
    return out


def write_overlays(
    folder: str | os.PathLike, frames: np.ndarray, masks: np.ndarray, names: Sequence[str] | None = None
):
    """One overlay PNG per frame, `<folder>/<name>.png` (names default to 00000, 00001, ...)."""
    names = names or [f"{t:05d}" for t in range(len(frames))]
    for name, frame, mask in zip(names, frames, masks):
        write_rgb(Path(folder) / f"{name}.png", overlay(frame, mask))


def overlay_strip(
    frames: np.ndarray, masks: np.ndarray, indices: Sequence[int] | None = None, gap_px: int = 4
) -> np.ndarray:
    """Overlays of a few frames side by side (default first, middle, last) -> `uint8 H W' 3`."""
    if indices is None:
        indices = strip_indices(len(frames))
    return join_tiles([overlay(frames[t], masks[t]) for t in indices], gap_px)


def strip_indices(num_frames: int) -> list[int]:
    """The frames a strip shows by default: first, middle, last."""
    return sorted({0, num_frames // 2, num_frames - 1})


def write_strip(path: str | os.PathLike, frames: np.ndarray, masks: np.ndarray, indices=None) -> None:
    write_rgb(path, overlay_strip(frames, masks, indices))


def write_overlay_video(path: str | os.PathLike, frames: np.ndarray, masks: np.ndarray, fps: float = 10.0) -> None:
    """MP4 of the overlays through `vidcolor.io.video.write_video` (the one video writer; atomic)."""
    from vidcolor.io.video import write_video

    write_video(path, np.stack([overlay(f, m) for f, m in zip(frames, masks)]), fps, preset=OVERLAY_PRESET)  # T H W 3


OVERLAY_PRESET = "veryfast"  # x264 preset of overlay videos: 3-4x faster to encode than "medium", a preview
