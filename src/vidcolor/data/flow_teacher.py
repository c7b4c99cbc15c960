"""Flow-taught matches: a classical optical flow tells each target cell which reference cell it came from.

A recipe option (``data.flow_teacher``, off in the paper): on a real clip, OpenCV dense flow (DIS or Farneback,
`vidcolor.flow.DenseFlow`) between the target (last frame) and the last reference, as the net sees them (the
gray input at the training size), gives every feature cell of the target the reference cell holding the same
surface point. Cells where the flow is unreliable get no match (-1):

- forward-backward check per pixel (Sundaram et al., ECCV 2010): with ``f`` the flow target -> reference and
  ``b`` the flow reference -> target read at ``x + f(x)``, a pixel is consistent when
  ``|f + b|^2 <= fb_alpha * (|f|^2 + |b|^2) + fb_beta`` (px^2): occlusions and mismatches fail it;
- a cell is kept only when all of its pixels are consistent, land inside the reference frame, and move together
  (the range of its pixels' flow at most `spread_px` in x and in y: motion boundaries have no single match);
- its match is the reference cell containing the cell centre moved by the cell's mean flow.

No human label is involved, but the teacher is a hand-made algorithm: runs that use it are named flow-taught,
apart from the paper's pure colorization.
"""

from __future__ import annotations

import cv2
import numpy as np

from vidcolor.errors import InputError
from vidcolor.flow import FLOW_METHODS, DenseFlow

FB_ALPHA, FB_BETA = 0.01, 0.5  # the forward-backward tolerance of Sundaram et al. (px^2 terms)


def fb_consistent(
    flow_tb: np.ndarray, flow_bt: np.ndarray, alpha: float = FB_ALPHA, beta: float = FB_BETA
) -> np.ndarray:
    """Per-pixel forward-backward check: flow_tb ``float32 H W 2`` (dx, dy) target -> reference, flow_bt
    ``float32 H W 2`` reference -> target -> ``bool H W``, True where the flow there is consistent and lands
    inside the reference frame."""
    h, w = flow_tb.shape[:2]
    xs, ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))  # H W each
    map_x, map_y = xs + flow_tb[..., 0], ys + flow_tb[..., 1]  # H W: where each target pixel is in the reference
    back = cv2.remap(
        np.ascontiguousarray(flow_bt, np.float32),
        map_x,
        map_y,
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )  # H W 2, b read at x + f(x)
    err = ((flow_tb + back) ** 2).sum(-1)  # H W, px^2
    tol = alpha * ((flow_tb**2).sum(-1) + (back**2).sum(-1)) + beta  # H W
    inside = (map_x >= 0) & (map_x <= w - 1) & (map_y >= 0) & (map_y <= h - 1)
    return (err <= tol) & inside


def cell_matches(
    flow_tb: np.ndarray,
    flow_bt: np.ndarray,
    stride: int,
    spread_px: float | None = None,
    alpha: float = FB_ALPHA,
    beta: float = FB_BETA,
) -> np.ndarray:
    """Flow fields ``float32 H W 2`` (dx, dy; H, W multiples of `stride`) -> ``int64 h*w`` (row-major cells,
    h = H / stride): for each target cell the index of the reference cell its centre moves to, -1 where any
    pixel of the cell fails `fb_consistent`, or its pixels' flow spans more than `spread_px` (default stride / 2)
    in x or y (max - min), or the moved centre lies outside the frame. The convention of `clips.box_correspondence`."""
    H, W = flow_tb.shape[:2]
    if H % stride or W % stride:
        raise ValueError(f"flow of {H}x{W} is not a multiple of the stride {stride}")
    h, w = H // stride, W // stride
    spread_px = stride / 2 if spread_px is None else float(spread_px)
    ok = fb_consistent(flow_tb, flow_bt, alpha, beta).reshape(h, stride, w, stride).all(axis=(1, 3))  # h w
    cells = flow_tb.reshape(h, stride, w, stride, 2)  # h s w s 2
    mean = cells.mean(axis=(1, 3))  # h w 2
    spread = (cells.max(axis=(1, 3)) - cells.min(axis=(1, 3))).max(axis=-1)  # h w, px
    ys, xs = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")  # h w each
    cx = (xs + 0.5) * stride + mean[..., 0]  # h w, px of the reference
    cy = (ys + 0.5) * stride + mean[..., 1]
    mx, my = np.floor(cx / stride).astype(np.int64), np.floor(cy / stride).astype(np.int64)  # h w cells
    valid = ok & (spread <= spread_px) & (mx >= 0) & (mx < w) & (my >= 0) & (my < h)
    return np.where(valid, my * w + mx, -1).reshape(-1)


class FlowTeacher:
    """Flow-taught matches between two gray frames: ``teacher(gray_tgt, gray_ref)`` with ``uint8 H W`` frames (H, W
    multiples of `stride`) -> ``int64 h*w`` (`cell_matches`). method: "dis" or "farneback" (OpenCV,
    `vidcolor.flow.DenseFlow`). The OpenCV object is made on first use, so the teacher can be sent to spawned
    loader workers."""

    def __init__(self, method: str = "dis", stride: int = 8, spread_px: float | None = None):
        if method not in FLOW_METHODS:
            raise InputError(f"data.flow_teacher={method!r}: choose null or one of {', '.join(FLOW_METHODS)}")
        self.method, self.stride, self.spread_px = method, int(stride), spread_px
        self._flow: DenseFlow | None = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_flow": None}  # OpenCV objects do not pickle

    def __call__(self, gray_tgt: np.ndarray, gray_ref: np.ndarray) -> np.ndarray:
        if self._flow is None:
            self._flow = DenseFlow(self.method)
        flow_tb = self._flow(gray_tgt, gray_ref)  # H W 2: tgt(x) ~ ref(x + f)
        flow_bt = self._flow(gray_ref, gray_tgt)  # H W 2
        return cell_matches(flow_tb, flow_bt, self.stride, self.spread_px)


def input_to_uint8(gray: np.ndarray) -> np.ndarray:
    """The net's gray input (L / 50 - 1, ``float H W`` in [-1, 1]) -> ``uint8 H W`` for OpenCV flow."""
    return np.clip(np.rint((np.asarray(gray, np.float32) + 1.0) * 127.5), 0, 255).astype(np.uint8)
