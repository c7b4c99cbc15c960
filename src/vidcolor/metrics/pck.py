"""PCK (percentage of correct keypoints) with named protocols.

A visible ground-truth joint is correct at threshold alpha when ||pred - gt|| <= alpha * ref (boundary counts),
ref being the per-frame reference size of the protocol:

- "crw"   (default; the protocol CRW / UVC / TimeCycle report JHMDB against, their `eval_pck.py`):
          ref = 0.6 * ||(max_x, max_y) - (min_x, min_y)||, the diagonal of the box around that frame's visible
          ground-truth joints, times 0.6. First frame skipped.
- "bbox"  (the paper's wording, after Yang & Ramanan's PCK): ref = max(w, h) of the box around that frame's
          visible ground-truth joints. First frame skipped.
- "badja" (BADJA's convention): ref = sqrt(area of the object's segmentation mask) of that frame, in px^2;
          alpha = 0.2 is the usual threshold. First (given) frame skipped. For BADJA with a box instead, use "bbox".

Averaging ("joint", as CRW): per-joint PCK pooled over all counted frames (and videos), then the mean over joints
that were counted at least once. "all" pools every counted (frame, joint) instead.
Only visible GT joints count; a visible GT joint with no prediction (NaN) counts as a miss.
Coordinates: (x, y) px, any consistent frame of reference.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import torch
from torchmetrics import Metric

PROTOCOLS = ("crw", "bbox", "badja")
DEFAULT_ALPHAS = (0.1, 0.2, 0.3, 0.4, 0.5)


def alpha_key(alpha: float) -> str:
    return f"pck@{alpha:g}"


def reference_size(
    gt: np.ndarray, visible: np.ndarray, protocol: str = "crw", mask_area: np.ndarray | None = None
) -> np.ndarray:
    """Per-frame reference size ref: T (NaN where a frame has no visible joint). gt: T J 2 (x, y); visible: T J."""
    gt = np.asarray(gt, dtype=np.float64)
    visible = np.asarray(visible, dtype=bool) & np.isfinite(gt).all(-1)
    if protocol == "badja":
        if mask_area is None:
            raise ValueError("protocol 'badja' needs mask_area (T,) in px^2")
        ref = np.sqrt(np.asarray(mask_area, dtype=np.float64))
        return np.where(visible.any(-1), ref, np.nan)
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown PCK protocol {protocol!r}; use one of {PROTOCOLS}")
    pts = np.where(visible[..., None], gt, np.nan)  # T J 2
    with warnings.catch_warnings():  # all-NaN frames are expected
        warnings.simplefilter("ignore", RuntimeWarning)
        extent = np.nanmax(pts, axis=1) - np.nanmin(pts, axis=1)  # T 2 (w, h); NaN if no joint
    if protocol == "crw":
        return 0.6 * np.hypot(extent[:, 0], extent[:, 1])
    return np.max(extent, axis=1)


def pck_hits(
    pred: np.ndarray,
    gt: np.ndarray,
    visible: np.ndarray,
    ref: np.ndarray,
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    skip_first: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """(hits bool A T J, counted bool T J). pred, gt: T J 2 (x, y); visible: T J; ref: T."""
    pred, gt, ref = (np.asarray(a, dtype=np.float64) for a in (pred, gt, ref))
    if pred.shape != gt.shape or pred.ndim != 3 or pred.shape[-1] != 2:
        raise ValueError(f"pred {pred.shape} and gt {gt.shape} must both be T J 2")
    counted = np.asarray(visible, dtype=bool) & np.isfinite(gt).all(-1) & (np.isfinite(ref) & (ref > 0))[:, None]
    if skip_first:
        counted[:1] = False
    dist = np.linalg.norm(pred - gt, axis=-1)  # T J (NaN where no prediction)
    with np.errstate(invalid="ignore"):
        hits = np.stack([dist <= a * ref[:, None] for a in alphas]) & counted  # A T J (NaN <= x is False)
    return hits, counted


def pck(
    pred: np.ndarray,
    gt: np.ndarray,
    visible: np.ndarray,
    protocol: str = "crw",
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    mask_area: np.ndarray | None = None,
    skip_first: bool = True,
    average: str = "joint",
) -> dict:
    """PCK of one video: {"protocol": ..., "pck@0.1": float, ...} (fractions in [0, 1]; NaN if nothing counted)."""
    ref = reference_size(gt, visible, protocol, mask_area)
    hits, counted = pck_hits(pred, gt, visible, ref, alphas, skip_first)
    values = _average(hits.sum(1), counted.sum(0), average)
    return {"protocol": protocol, **{alpha_key(a): float(v) for a, v in zip(alphas, values)}}


def _average(hits_aj, counts_j, average: str):
    """hits A J, counts J (numpy or torch) -> A."""
    if average == "all":
        return hits_aj.sum(-1) / counts_j.sum()
    if average != "joint":
        raise ValueError(f"average {average!r}: use 'joint' or 'all'")
    seen = counts_j > 0
    return (hits_aj[:, seen] / counts_j[seen]).mean(-1)


class PCK(Metric):
    """Accumulates per-joint hits and counts (sum states, so DDP reduction is exact) over videos.

    update(pred T J 2, gt T J 2, visible T J, mask_area T | None) per video; compute() -> {"pck@0.1": tensor, ...}.
    The protocol is `self.protocol` (not in the dict: torchmetrics results are tensors).
    """

    full_state_update = False

    def __init__(
        self,
        num_joints: int,
        protocol: str = "crw",
        alphas: Sequence[float] = DEFAULT_ALPHAS,
        skip_first: bool = True,
        average: str = "joint",
        **kwargs,
    ):
        super().__init__(**kwargs)
        if protocol not in PROTOCOLS:
            raise ValueError(f"unknown PCK protocol {protocol!r}; use one of {PROTOCOLS}")
        self.protocol, self.alphas, self.skip_first, self.average = protocol, tuple(alphas), skip_first, average
        self.add_state("hits", torch.zeros(len(self.alphas), num_joints, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("counts", torch.zeros(num_joints, dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, pred, gt, visible, mask_area=None) -> None:
        as_np = lambda a: None if a is None else (a.detach().cpu().numpy() if torch.is_tensor(a) else np.asarray(a))
        gt_np, vis_np = as_np(gt), as_np(visible)
        ref = reference_size(gt_np, vis_np, self.protocol, as_np(mask_area))
        hits, counted = pck_hits(as_np(pred), gt_np, vis_np, ref, self.alphas, self.skip_first)
        self.hits += torch.from_numpy(hits.sum(1).astype(np.float64)).to(self.hits.device)
        self.counts += torch.from_numpy(counted.sum(0).astype(np.float64)).to(self.counts.device)

    def compute(self) -> dict[str, torch.Tensor]:
        values = _average(self.hits, self.counts, self.average)
        return {alpha_key(a): v for a, v in zip(self.alphas, values)}

    def per_joint(self) -> torch.Tensor:
        """A J per-joint PCK (NaN for joints never counted)."""
        return self.hits / self.counts
