"""Keypoint tracking by propagation (paper Sec. 3.3 "Keypoints Tracking").

Each first-frame keypoint becomes one label channel on the feature grid, the shared propagator carries the channels
through the video like segment labels, and each channel is decoded back to one image position per frame.

Labels: K = J + 1 channels, ``J h w`` keypoint maps then one background channel = clamp(1 - sum of the keypoint
maps, 0), so every grid cell holds a distribution-like vector as segment labels do (whatever the propagator does
per cell, e.g. top-k or renormalising, sees the same kind of input). The background channel is ignored at decode.
A keypoint not visible in frame 0 gets an all-zero channel and is predicted as NaN on every frame.

Grid <-> image coordinates: the convention of `vidcolor.propagate.grid_to_image` (bilinear, align_corners=False,
the image padded at the bottom/right to grid * stride): with stride s (8), grid cell (i, j) has its centre at
image px
    x = s * (j + 0.5) - 0.5 = 8 j + 3.5,    y = 8 i + 3.5
(pixel centres at integer coordinates, so a cell centre lies between pixels 3 and 4 of its 8-pixel block; cell j
covers x in [8 j - 0.5, 8 j + 7.5)). A keypoint at image (x, y) sits at continuous grid coordinate
u = (x + 0.5) / s - 0.5, in cell floor(u + 0.5). When image and grid are not related by an integer stride the
scale W / w (H / h) replaces s, as in grid_to_image. Keypoints are `(x, y)` 0-based image px throughout.
Keypoints are points, not maps, so they are put on the grid and read back analytically with that geometry (tested
against grid_to_image) rather than rasterised at image size and area-pooled by labels_to_grid, which would dilute
a one-pixel map to 1/64 of a cell.

encode: "binary" (the paper: 1 at the keypoint's grid cell) or "gaussian" (a Gaussian of `sigma` grid cells centred
at the exact sub-cell position, peak 1).
decode: "argmax" (the centre of the most confident cell: error up to half a cell, 4 px at stride 8) or "soft_topk"
(weighted mean of the centres of the `topk` most confident cells within `radius` cells of the arg-max, weights =
the label values; recovers sub-cell positions from a Gaussian encoding).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from vidcolor.adapt import NONE, Adaptation, adapt_embedder
from vidcolor.errors import InputError
from vidcolor.inference import propagator_input
from vidcolor.propagate import Propagation, cell_strides_yx

Encode = Literal["binary", "gaussian"]
Decode = Literal["argmax", "soft_topk"]


def cell_size_xy(image_hw: tuple[int, int], grid_hw: tuple[int, int]) -> tuple[float, float]:
    """(sx, sy): image px per grid cell, the integer stride when grid = ceil(image / stride), else W / w, H / h."""
    sy, sx = cell_strides_yx(image_hw, grid_hw)
    (H, W), (h, w) = image_hw, grid_hw
    return float(sx) if sx is not None else W / w, float(sy) if sy is not None else H / h


def image_to_grid(xy: torch.Tensor, image_hw: tuple[int, int], grid_hw: tuple[int, int]) -> torch.Tensor:
    """``... 2`` image (x, y) px -> continuous grid (u, v) (cell centres at integers)."""
    return (xy + 0.5) / xy.new_tensor(cell_size_xy(image_hw, grid_hw)) - 0.5


def grid_to_image_xy(uv: torch.Tensor, image_hw: tuple[int, int], grid_hw: tuple[int, int]) -> torch.Tensor:
    """``... 2`` continuous grid (u, v) -> image (x, y) px; the inverse of `image_to_grid`."""
    return (uv + 0.5) * uv.new_tensor(cell_size_xy(image_hw, grid_hw)) - 0.5


def encode_keypoints(
    keypoints: torch.Tensor,
    visible: torch.Tensor,
    image_hw: tuple[int, int],
    grid_hw: tuple[int, int],
    encode: Encode = "binary",
    sigma: float = 1.0,
) -> torch.Tensor:
    """keypoints ``J 2`` (x, y) px, visible ``J`` bool -> labels ``J+1 h w`` (keypoint maps, then background)."""
    h, w = grid_hw
    J = keypoints.shape[0]
    uv = image_to_grid(keypoints.double(), image_hw, grid_hw)  # J 2
    maps = torch.zeros(J, h, w, dtype=torch.float64)
    if encode == "binary":
        cell = torch.floor(uv + 0.5).long()  # J 2 (col, row)
        inside = visible & (cell[:, 0] >= 0) & (cell[:, 0] < w) & (cell[:, 1] >= 0) & (cell[:, 1] < h)
        j = torch.nonzero(inside).flatten()
        maps[j, cell[j, 1], cell[j, 0]] = 1.0
    elif encode == "gaussian":
        if sigma <= 0:
            raise InputError(f"sigma={sigma}: the Gaussian width (grid cells) must be > 0")
        gv, gu = torch.meshgrid(
            torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij"
        )  # h w each
        d2 = (gu[None] - uv[:, 0, None, None]) ** 2 + (gv[None] - uv[:, 1, None, None]) ** 2  # J h w
        maps = torch.exp(-d2 / (2 * sigma**2)) * visible[:, None, None].double()
    else:
        raise InputError(f"encode={encode!r}: use 'binary' or 'gaussian'")
    background = (1.0 - maps.sum(0, keepdim=True)).clamp_min(0.0)  # 1 h w
    return torch.cat([maps, background]).float()


def decode_keypoints(
    labels: torch.Tensor, image_hw: tuple[int, int], decode: Decode = "argmax", topk: int = 5, radius: int = 2
) -> tuple[torch.Tensor, torch.Tensor]:
    """labels ``J h w`` (keypoint channels only) -> (xy ``J 2`` image px, score ``J`` = peak label value)."""
    J, h, w = labels.shape
    flat = labels.reshape(J, -1).float()
    score, idx = flat.max(dim=1)  # J
    peak = torch.stack([idx % w, idx // w], dim=-1).to(torch.float64)  # J 2 (u, v) of the max
    if decode == "argmax":
        uv = peak
    elif decode == "soft_topk":
        gv, gu = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
        grid = torch.stack([gu, gv], dim=-1).reshape(-1, 2).to(torch.float64)  # h*w 2
        # only cells near the arg-max compete, so two separated modes are never averaged into the middle
        near = ((grid[None] - peak[:, None]).abs() <= radius).all(-1)  # J h*w
        local = flat.masked_fill(~near, float("-inf"))
        k = min(topk, (2 * radius + 1) ** 2, h * w)
        vals, sel = local.topk(k, dim=1)  # J k
        wts = vals.clamp_min(0.0).nan_to_num(0.0, neginf=0.0).double()  # J k
        wsum = wts.sum(1, keepdim=True)
        uv = torch.where(wsum > 0, (wts[..., None] * grid[sel]).sum(1) / wsum.clamp_min(1e-300), peak)
    else:
        raise InputError(f"decode={decode!r}: use 'argmax' or 'soft_topk'")
    return grid_to_image_xy(uv, image_hw, (h, w)).float(), score


def progress_steps(num_frames: int, progress: bool):
    """range(num_frames) under a "propagate" bar when `progress`."""
    if not progress:
        return range(num_frames)
    from tqdm.auto import tqdm

    return tqdm(range(num_frames), desc="propagate")


LOST_SCORE = 1e-3  # a point whose label peak fell below this has lost its mass: its arg-max is an arbitrary cell


@dataclass
class KeypointTrack:
    """xy: float32 T J 2 (x, y) image px, NaN where not tracked; visible: bool T J; score: float32 T J (peak value)."""

    xy: np.ndarray
    visible: np.ndarray
    score: np.ndarray

    def without_lost(self, min_score: float = LOST_SCORE) -> KeypointTrack:
        """The rule of `vidcolor track-points` and the API: after frame 0, a point whose score fell below
        `min_score` is not visible and has no position (NaN) in that frame. A new track; this one is unchanged."""
        xy, visible = self.xy.copy(), self.visible.copy()
        lost = self.score < min_score  # T J
        lost[0] = False
        visible[lost], xy[lost] = False, np.nan
        return KeypointTrack(xy, visible, self.score)


def check_keypoint_inputs(frames, keypoints0, visible0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise InputError(f"frames {frames.shape} {frames.dtype}: expected uint8 T H W 3 RGB with T >= 1")
    kp = np.asarray(keypoints0, dtype=np.float64)
    if kp.ndim != 2 or kp.shape[1] != 2:
        raise InputError(f"keypoints0 {kp.shape}: expected J 2 (x, y)")
    vis = np.ones(len(kp), bool) if visible0 is None else np.asarray(visible0, dtype=bool)
    if vis.shape != (len(kp),):
        raise InputError(f"visible0 {vis.shape}: expected ({len(kp)},) to match keypoints0")
    return frames, kp, vis & np.isfinite(kp).all(-1)


class PointerKeypointTracker:
    """KeypointTracker by label propagation with the colorization pointer.

    __call__(frames uint8 T H W 3, keypoints0 float J 2 (x, y), visible0 bool J) -> float32 T J 2 (x, y) px;
    frame 0 returns keypoints0 exactly (NaN where not visible). `track` also gives visibility and scores.
    Visibility is carried from frame 0 (a propagated map always has a maximum, so occlusion is not detected;
    `score` = the channel's peak value is there for callers who want to threshold it).
    adaptation (`vidcolor.adapt`): a copy of the embedder trained on each video first (its first-mask signal on the
    keypoints' label maps); `last_adapted` holds what the last one did.
    """

    def __init__(
        self,
        embedder,
        propagator,
        encode: Encode = "binary",
        sigma: float = 1.0,
        decode: Decode = "argmax",
        topk: int = 5,
        radius: int = 2,
        progress: bool = False,
        adaptation: Adaptation = NONE,
        centroids=None,
    ):
        if encode not in ("binary", "gaussian"):
            raise InputError(f"encode={encode!r}: use 'binary' or 'gaussian'")
        if decode not in ("argmax", "soft_topk"):
            raise InputError(f"decode={decode!r}: use 'argmax' or 'soft_topk'")
        self.embedder, self.propagator = embedder, propagator
        self.encode, self.sigma, self.decode, self.topk, self.radius = encode, sigma, decode, topk, radius
        self.progress = progress
        self.adaptation, self.centroids, self.last_adapted = adaptation, centroids, None

    @torch.no_grad()
    def track(
        self,
        frames: np.ndarray,
        keypoints0: np.ndarray,
        visible0: np.ndarray | None = None,
        annotations: dict | None = None,
    ) -> KeypointTrack:
        """annotations (optional): points given on later frames, ``{t: (xy float J 2, visible bool J)}`` (the same
        J points): on each such frame the points are output as given and re-encoded as that frame's labels, a
        reference for the rest of the video (`vidcolor.propagate.Propagation`, as masks given on any frame);
        visibility is carried from the latest given frame."""
        frames, kp0, vis0 = check_keypoint_inputs(frames, keypoints0, visible0)
        T, H, W = frames.shape[:3]
        J = len(kp0)
        given = {0: (kp0, vis0)}
        for t, (xy_t, vis_t) in sorted((annotations or {}).items()):
            if not 0 < int(t) < T:
                raise InputError(f"points given on frame {t}: the video has frames 0..{T - 1} (frame 0: keypoints0)")
            _, xy_t, vis_t = check_keypoint_inputs(frames[:1], xy_t, vis_t)
            if len(xy_t) != J:
                raise InputError(f"points given on frame {t}: {len(xy_t)} points, frame 0 has {J}")
            given[int(t)] = (xy_t, vis_t)
        x, grid_hw = propagator_input(self.embedder, frames, self.propagator)  # T C H' W'

        def encode(xy_t, vis_t):  # J+1 h w
            return encode_keypoints(
                torch.from_numpy(xy_t), torch.from_numpy(vis_t), (H, W), grid_hw, self.encode, self.sigma
            )

        labels0 = encode(kp0, vis0)  # J+1 h w
        embedder, self.last_adapted = self.embedder, None
        if self.adaptation.active:
            self.last_adapted = adapt_embedder(
                self.embedder,
                self.adaptation,
                frames[0],
                labels0,
                self.propagator,
                self.centroids,
                frames,
                self.progress,
            )
            embedder = self.last_adapted.embedder
        xy = np.full((T, J, 2), np.nan, np.float32)
        score = np.zeros((T, J), np.float32)
        visible = np.zeros((T, J), bool)
        state = Propagation(embedder, self.propagator, T)
        vis = vis0
        for t in progress_steps(T, self.progress):
            labels = state.step(x[t], (labels0 if t == 0 else encode(*given[t])) if t in given else None)  # K h w
            pts, peak = decode_keypoints(labels[:J].cpu(), (H, W), self.decode, self.topk, self.radius)
            xy[t], score[t] = pts.numpy(), peak.numpy()
            if t in given:
                xy[t], vis = given[t]  # the given frame, exactly
            visible[t] = vis
        xy[~visible] = np.nan
        score[~visible] = 0.0
        return KeypointTrack(xy, visible, score)

    def __call__(self, frames: np.ndarray, keypoints0: np.ndarray, visible0: np.ndarray | None = None) -> np.ndarray:
        return self.track(frames, keypoints0, visible0).xy
