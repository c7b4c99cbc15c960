"""Dense optical flow (OpenCV) on gray frames: the one flow routine of the flow baselines
(`vidcolor.baselines.flow`, `vidcolor.baselines.flow_keypoints`) and of the training data's flow teacher
(`vidcolor.data.flow_teacher`). A flow routine, not a baseline: it stands below both, so training data does not
import the baselines."""

from __future__ import annotations

import cv2
import numpy as np

FLOW_METHODS = ("farneback", "dis")


class DenseFlow:
    """THE dense optical flow of both flow baselines (OpenCV, gray ``uint8 H W`` frames): "farneback" or "dis"."""

    def __init__(self, method: str = "farneback"):
        if method not in FLOW_METHODS:
            raise ValueError(f"unknown flow method {method!r}; use 'farneback' or 'dis'")
        self.method = method
        self._dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM) if method == "dis" else None

    def __call__(self, gray_tgt: np.ndarray, gray_src: np.ndarray) -> np.ndarray:
        """Dense flow `float32 H W 2` (dx, dy) such that tgt(x, y) ~ src(x + dx, y + dy)."""
        if self._dis is not None:
            return self._dis.calc(gray_tgt, gray_src, None)
        return cv2.calcOpticalFlowFarneback(gray_tgt, gray_src, None, 0.5, 3, 15, 3, 5, 1.2, 0)
