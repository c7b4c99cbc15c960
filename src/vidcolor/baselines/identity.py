"""Identity baseline (paper Table 1): the first-frame label is the prediction for every frame."""

from __future__ import annotations

import numpy as np


class IdentitySegmentTracker:
    """SegmentTracker: `(frames uint8 T H W 3, first_mask int H W) -> uint8 T H W`, the first mask repeated."""

    def __call__(self, frames: np.ndarray, first_mask: np.ndarray) -> np.ndarray:
        first_mask = np.asarray(first_mask).astype(np.uint8)
        return np.repeat(first_mask[None], len(frames), axis=0)

    def stream(self, frames, first_mask: np.ndarray, num_frames: int | None = None, times: dict | None = None):
        """Frames ``uint8 H W 3`` one at a time in, ``(frame, the first mask)`` out."""
        first_mask = np.asarray(first_mask).astype(np.uint8)
        for frame in frames:
            yield frame, first_mask
