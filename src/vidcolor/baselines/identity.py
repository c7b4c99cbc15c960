"""Identity baselines (paper Tables 1 and 2): the first-frame labels (mask, keypoints) are the prediction for every
frame; with masks given on several frames (annotations), the nearest earlier one."""

from __future__ import annotations

import numpy as np

from vidcolor.tasks.annotations import as_annotations
from vidcolor.tasks.keypoints import check_keypoint_inputs


class IdentitySegmentTracker:
    """SegmentTracker: `(frames uint8 T H W 3, masks) -> uint8 T H W`, the nearest earlier annotation repeated
    (masks: the first frame's ``int H W`` or ``{t: int H W}``; background before the first)."""

    def __call__(self, frames: np.ndarray, masks) -> np.ndarray:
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
        """Frames ``uint8 H W 3`` one at a time in, ``(frame, the nearest earlier annotation)`` out; reread (a
        second pass for adaptation) and confidence (the pointer's) are not used."""
        annotations = {t: np.asarray(m).astype(np.uint8) for t, m in as_annotations(masks).items()}
        last = None
        for t, frame in enumerate(frames):
            last = annotations.get(t, last)
            yield frame, (np.zeros(np.asarray(frame).shape[:2], np.uint8) if last is None else last)


class IdentityKeypointTracker:
    """Baseline: the first-frame keypoints repeated on every frame (NaN where not visible in frame 0)."""

    def __call__(self, frames: np.ndarray, keypoints0: np.ndarray, visible0: np.ndarray | None = None) -> np.ndarray:
        frames, kp0, vis0 = check_keypoint_inputs(frames, keypoints0, visible0)
        xy = np.where(vis0[:, None], kp0, np.nan).astype(np.float32)
        return np.broadcast_to(xy, (len(frames), *xy.shape)).copy()
