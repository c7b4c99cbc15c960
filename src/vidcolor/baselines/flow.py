"""Optical-flow baseline (paper Table 1, Sec. 4.3): warp the first-frame labels with dense flow.

The paper estimates flow between frames, warps the initial (soft) labels, and labels a pixel with a category when
its warped score is above a threshold. We use OpenCV dense flow (Farneback or DIS) on gray frames. Backward warping:
the flow is computed from the target frame t to the source frame s (t-1 when recursive, 0 otherwise), so each target
pixel (x, y) reads the source labels at (x + u, y + v) with bilinear interpolation (cv2.remap). With masks given on
several frames (annotations), each one restarts the warping from its own labels (the source is then the nearest
earlier annotation, not frame 0).
"""

from __future__ import annotations

import cv2
import numpy as np

from vidcolor.flow import DenseFlow
from vidcolor.tasks.annotations import as_annotations


def one_hot(mask: np.ndarray, num_objects: int) -> np.ndarray:
    """`int H W` ids -> `float32 H W K` soft labels for objects 1..K (background implicit)."""
    return (mask[..., None] == np.arange(1, num_objects + 1)).astype(np.float32)


def decode(scores: np.ndarray, threshold: float) -> np.ndarray:
    """`float32 H W K` -> `uint8 H W`: the best object where its score is above `threshold`, else background."""
    best = scores.argmax(-1)
    keep = np.take_along_axis(scores, best[..., None], -1)[..., 0] > threshold
    return np.where(keep, best + 1, 0).astype(np.uint8)


def warp(labels: np.ndarray, flow: np.ndarray) -> np.ndarray:
    """Backward-warp `float32 H W K` with `float32 H W 2` flow (dx, dy) from target to source -> `H W K`.

    Pixels that read from outside the source frame get score 0 (background).
    """
    height, width = flow.shape[:2]
    xs, ys = np.meshgrid(np.arange(width, dtype=np.float32), np.arange(height, dtype=np.float32))
    map_x, map_y = xs + flow[..., 0], ys + flow[..., 1]
    out = np.empty_like(labels)
    for start in range(0, labels.shape[-1], 4):  # cv2.remap takes at most 4 channels at once
        chunk = np.ascontiguousarray(labels[..., start : start + 4])
        warped = cv2.remap(chunk, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        out[..., start : start + 4] = warped.reshape(chunk.shape)
    return out


class FlowSegmentTracker:
    """SegmentTracker by dense optical flow.

    method: "farneback" or "dis" (OpenCV). threshold: score above which a pixel takes the object (paper's rule).
    recursive: warp the previous frame's soft labels with flow t -> t-1 (errors accumulate but motion stays small);
    else warp the first frame's labels with flow t -> 0 directly.
    """

    def __init__(self, method: str = "farneback", threshold: float = 0.5, recursive: bool = True):
        self.flow = DenseFlow(method)
        self.method = method
        self.threshold = threshold
        self.recursive = recursive

    def __call__(self, frames: np.ndarray, masks) -> np.ndarray:
        frames = np.asarray(frames, dtype=np.uint8)  # T H W 3 RGB
        return np.stack([mask for _, mask in self.stream(frames, masks)])  # T H W

    def stream(
        self,
        frames,
        masks,
        num_frames: int | None = None,
        times: dict | None = None,
        reread=None,
        confidence: list | None = None,
    ):
        """Frames ``uint8 H W 3`` one at a time in, ``(frame, mask uint8 H W)`` out (memory: two frames); masks:
        the first frame's or ``{t: mask}`` (each restarts the warping; background before the first); reread (a
        second pass for adaptation) and confidence (the pointer's) are not used."""
        annotations = as_annotations(masks)
        num_objects = max(int(np.asarray(m).max(initial=0)) for m in annotations.values())
        labels0 = labels = gray0 = prev = None  # labels, labels0: H W K
        for t, frame in enumerate(frames):
            frame = np.asarray(frame, dtype=np.uint8)  # H W 3 RGB
            gray = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
            if t in annotations:
                mask = np.asarray(annotations[t]).astype(np.uint8)
                gray0, labels0 = gray, one_hot(mask, num_objects)
                labels = labels0
            elif labels0 is None or num_objects == 0:  # nothing to track (yet)
                mask = np.zeros(gray.shape, np.uint8)
            elif self.recursive:
                labels = warp(labels, self.flow(gray, prev))  # soft scores carried, not re-thresholded
                mask = decode(labels, self.threshold)
            else:
                mask = decode(warp(labels0, self.flow(gray, gray0)), self.threshold)
            prev = gray
            yield frame, mask
