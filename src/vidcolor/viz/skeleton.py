"""Skeletons over frames: predicted vs ground-truth keypoints as a PNG strip or an MP4, written atomically.

Keypoints are `(x, y)` 0-based pixels of the frame; NaN or invisible keypoints are not drawn.
Colors are RGB (frames are RGB in memory; converted to BGR only at cv2's writers).
"""

# Function-local imports: the writers only when a file is written.

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from vidcolor.io.images import write_rgb
from vidcolor.viz.tiles import column_indices, join_tiles

GT_COLOR = (40, 220, 40)  # green
PRED_COLOR = (240, 40, 40)  # red


def draw_skeleton(
    frame: np.ndarray,
    keypoints: np.ndarray,
    edges: Sequence[tuple[int, int]] = (),
    color: tuple[int, int, int] = PRED_COLOR,
    visible: np.ndarray | None = None,
    radius: int = 3,
    thickness: int = 2,
) -> np.ndarray:
    """A copy of `frame` (uint8 H W 3 RGB) with keypoints (J 2, (x, y)) as dots and `edges` as lines."""
    out = np.ascontiguousarray(frame, dtype=np.uint8).copy()
    kp = np.asarray(keypoints, dtype=np.float64)
    ok = np.isfinite(kp).all(-1)
    if visible is not None:
        ok &= np.asarray(visible, dtype=bool)
    # cv2 draws at integer pixels; sub-pixel shift (4 bits) keeps the drawing faithful to float positions
    pts = np.round(np.nan_to_num(kp) * 16).astype(np.int64)
    for a, b in edges:
        if ok[a] and ok[b]:
            cv2.line(out, tuple(map(int, pts[a])), tuple(map(int, pts[b])), color, thickness, cv2.LINE_AA, shift=4)
    for j in np.flatnonzero(ok):
        cv2.circle(out, tuple(map(int, pts[j])), radius * 16, color, -1, cv2.LINE_AA, shift=4)
    return out


def draw_frames(
    frames: np.ndarray,
    pred: np.ndarray | None = None,
    gt: np.ndarray | None = None,
    edges: Sequence[tuple[int, int]] = (),
    visible: np.ndarray | None = None,
) -> np.ndarray:
    """frames uint8 T H W 3, pred / gt float T J 2 (NaN rows allowed), visible bool T J for gt -> uint8 T H W 3.

    GT is drawn first (green, thinner), the prediction on top (red).
    """
    out = []
    for t, frame in enumerate(frames):
        img = frame
        if gt is not None:
            img = draw_skeleton(
                img, gt[t], edges, GT_COLOR, None if visible is None else visible[t], radius=2, thickness=1
            )
        if pred is not None:
            img = draw_skeleton(img, pred[t], edges, PRED_COLOR)
        out.append(img)
    return np.stack(out)


def save_strip(
    path: str | Path,
    frames: np.ndarray,
    pred: np.ndarray | None = None,
    gt: np.ndarray | None = None,
    edges: Sequence[tuple[int, int]] = (),
    visible: np.ndarray | None = None,
    max_frames: int = 6,
    indices: Sequence[int] | None = None,
) -> Path:
    """A PNG with up to `max_frames` evenly spaced frames side by side (or the given `indices`); atomic."""
    idx = list(column_indices(len(frames), max_frames) if indices is None else indices)
    drawn = draw_frames(
        frames[idx],
        None if pred is None else pred[idx],
        None if gt is None else gt[idx],
        edges,
        None if visible is None else visible[idx],
    )
    path = Path(path)
    write_rgb(path, join_tiles(list(drawn), gap_px=0))  # H (n W) 3
    return path


def save_video(
    path: str | Path,
    frames: np.ndarray,
    pred: np.ndarray | None = None,
    gt: np.ndarray | None = None,
    edges: Sequence[tuple[int, int]] = (),
    visible: np.ndarray | None = None,
    fps: float = 10.0,
) -> Path:
    """An MP4 of every frame with skeletons, through `vidcolor.io.video.write_video` (atomic)."""
    from vidcolor.io.video import write_video

    path = Path(path)
    write_video(path, draw_frames(frames, pred, gt, edges, visible), fps)
    return path


def draw_tracks(frames: np.ndarray, xy: np.ndarray, trail: int = 12, radius: int = 3) -> np.ndarray:
    """frames uint8 T H W 3, tracks float T J 2 (x, y; NaN = none) -> uint8 T H W 3 with each point as a dot in its
    own color and its last `trail` positions as a fading line."""
    from vidcolor.io.images import DAVIS_PALETTE

    colors = [tuple(int(c) for c in DAVIS_PALETTE[1 + j % 254]) for j in range(xy.shape[1])]
    pts = np.round(np.nan_to_num(np.asarray(xy, np.float64)) * 16).astype(np.int64)  # 4 bits of sub-pixel shift
    ok = np.isfinite(np.asarray(xy)).all(-1)  # T J
    out = []
    for t, frame in enumerate(frames):
        img = np.ascontiguousarray(frame, dtype=np.uint8).copy()
        for j, color in enumerate(colors):
            for s in range(max(1, t - trail + 1), t + 1):
                if ok[s - 1, j] and ok[s, j]:
                    fade = 0.35 + 0.65 * (s - t + trail) / trail
                    c = tuple(int(v * fade + 255 * (1 - fade) * 0.3) for v in color)
                    cv2.line(
                        img, tuple(map(int, pts[s - 1, j])), tuple(map(int, pts[s, j])), c, 1, cv2.LINE_AA, shift=4
                    )
            if ok[t, j]:
                cv2.circle(img, tuple(map(int, pts[t, j])), radius * 16, color, -1, cv2.LINE_AA, shift=4)
                cv2.circle(img, tuple(map(int, pts[t, j])), radius * 16, (255, 255, 255), 1, cv2.LINE_AA, shift=4)
        out.append(img)
    return np.stack(out)
