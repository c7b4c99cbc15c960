"""Identity baselines (paper Tables 1 and 2): the first-frame labels (mask, keypoints) are the prediction for every
frame."""

from __future__ import annotations

import numpy as np

from vidcolor.tasks.keypoints import check_keypoint_inputs


class IdentitySegmentTracker:
    """SegmentTracker: `(frames uint8 T H W 3, first_mask int H W) -> uint8 T H W`, the first mask repeated."""

    def __call__(self, frames: np.ndarray, first_mask: np.ndarray) -> np.ndarray:
        first_mask = np.asarray(first_mask).astype(np.uint8)
        return np.repeat(first_mask[None], len(frames), axis=0)

    def stream(self, frames, first_mask: np.ndarray, num_frames: int | None = None, times: dict | None = None,
               reread=None):
        """Frames ``uint8 H W 3`` one at a time in, ``(frame, the first mask)`` out; reread (a second pass for
        adaptation) is not used."""
        first_mask = np.asarray(first_mask).astype(np.uint8)
        for frame in frames:
            yield frame, first_mask


class IdentityKeypointTracker:
    """Baseline: the first-frame keypoints repeated on every frame (NaN where not visible in frame 0)."""

    def __call__(self, frames: np.ndarray, keypoints0: np.ndarray, visible0: np.ndarray | None = None) -> np.ndarray:
        frames, kp0, vis0 = check_keypoint_inputs(frames, keypoints0, visible0)
        xy = np.where(vis0[:, None], kp0, np.nan).astype(np.float32)
        return np.broadcast_to(xy, (len(frames), *xy.shape)).copy()
