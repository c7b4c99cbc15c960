"""Optical-flow keypoint baseline (paper Table 2, "Optical Flow"): move each keypoint along dense flow, recursively.

Forward flow from frame t-1 to t (OpenCV, the same estimator as the segment baseline) is sampled bilinearly at
the keypoint: p_t = p_{t-1} + flow_{t-1 -> t}(p_{t-1}). Keypoints are (x, y) image pixels; a keypoint invisible in
frame 0, or one that leaves the image, is NaN from then on.
"""

from __future__ import annotations

import cv2
import numpy as np

from vidcolor.flow import DenseFlow


def sample_flow(flow: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear flow `H W 2` at points `J 2` (x, y) -> `J 2` (dx, dy); NaN points give NaN."""
    ok = np.isfinite(xy).all(-1)
    out = np.full_like(xy, np.nan, dtype=np.float32)
    if ok.any():
        pts = xy[ok].astype(np.float32)
        sampled = cv2.remap(
            flow, pts[:, 0][None], pts[:, 1][None], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )  # 1 J' 2
        out[ok] = sampled[0]
    return out


class FlowKeypointTracker:
    """KeypointTracker by dense optical flow: ``(frames T H W 3, keypoints0 J 2 (x, y), visible0 J) -> T J 2``."""

    def __init__(self, method: str = "farneback", **_ignored):
        self.flow = DenseFlow(method)

    def __call__(self, frames: np.ndarray, keypoints0: np.ndarray, visible0: np.ndarray | None = None) -> np.ndarray:
        frames = np.asarray(frames, dtype=np.uint8)
        kp = np.asarray(keypoints0, dtype=np.float32).copy()
        vis = np.ones(len(kp), bool) if visible0 is None else np.asarray(visible0, bool)
        kp[~vis] = np.nan
        height, width = frames.shape[1:3]
        gray = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames]
        out = np.empty((len(frames), *kp.shape), np.float32)  # T J 2
        out[0] = kp
        for t in range(1, len(frames)):
            kp = kp + sample_flow(self.flow(gray[t - 1], gray[t]), kp)
            outside = (kp[:, 0] < 0) | (kp[:, 1] < 0) | (kp[:, 0] > width - 1) | (kp[:, 1] > height - 1)
            kp[outside] = np.nan
            out[t] = kp
        return out
