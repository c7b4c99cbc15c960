"""The colorization loss of Eq. 3: copy quantized reference colors through the pointer, cross-entropy on the target.

For a clip of T frames, the first `reference_frames` (3 in the paper) are references and the last frame is the
target. i runs over ALL positions of all reference frames (M = R*h*w), j over the target positions (Q = h*w):

    A_ij = softmax_i(f_i . f_j / T)  with T = 1 in training       (Eq. 2, vidcolor.pointer)
    y_j  = sum_i A_ij c_i,  c_i the one-hot color bin of i        (Eq. 1)
    loss = mean_j -log y_j[bin of target j]                       (Eq. 3, cross-entropy on the k-means bins)
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from vidcolor.data.color import nearest_bin
from vidcolor.pointer import affinity_logits, copy_labels, masked_pointer, pointer, radius_mask


class LossOutput(NamedTuple):
    loss: torch.Tensor  # scalar, mean over target positions and batch
    acc: torch.Tensor  # scalar, fraction of target positions where argmax_k y_j == target bin


def reference_pointer(
    emb: torch.Tensor, reference_frames: int = 3, temperature: float = 1.0, radius: int | None = None
) -> torch.Tensor:
    """The training pointer from the target (the last frame) to all reference positions: emb ``B T D h w`` ->
    A ``B Q M`` (Q = h*w target positions, M = R*h*w reference positions, frame-major), in float32.

    radius (None in the paper): a target position attends only to reference positions within a square of
    |dy|, |dx| <= radius cells in every reference frame (restricted attention, as later colorization trackers
    train): the dense `masked_pointer` with `radius_mask`, the same pointer the propagator's `local` form matches.
    Call it with autocast off: under bf16 the 64-d dot products lose ~3 significant digits.
    """
    b, t, d, h, w = emb.shape
    if not 0 < reference_frames < t:
        raise ValueError(f"need 0 < reference_frames ({reference_frames}) < clip length ({t})")
    emb = emb.float()
    f_ref = emb[:, :reference_frames].permute(0, 2, 1, 3, 4).reshape(b, d, -1)  # B D M (M = R h w)
    f_tgt = emb[:, -1].reshape(b, d, h * w)  # B D Q
    if radius is None:
        return pointer(f_ref, f_tgt, temperature)  # B Q M
    mask = radius_mask((h, w), reference_frames, int(radius)).to(emb.device)  # Q M
    return masked_pointer(f_ref, f_tgt, temperature, mask=mask)  # B Q M


def colorization_loss(
    emb: torch.Tensor,
    bins: torch.Tensor,
    num_colors: int,
    reference_frames: int = 3,
    temperature: float = 1.0,
    eps: float = 1e-8,
    radius: int | None = None,
) -> LossOutput:
    """emb: ``B T D h w`` embeddings; bins: ``B T h w`` long color bin of every position. radius: see
    `reference_pointer`.

    Computed in float32 with autocast off: under bf16 the 64-d dot products lose ~3 significant digits, enough
    to distort the softmax. y is clamped at `eps` before the log so a bin with no mass gives a finite loss.
    """
    b, t, d, h, w = emb.shape
    with torch.autocast(device_type=emb.device.type, enabled=False):
        A = reference_pointer(emb, reference_frames, temperature, radius)  # B Q M
        c_ref = F.one_hot(bins[:, :reference_frames].reshape(b, -1), num_colors)  # B M K
        c_ref = c_ref.transpose(1, 2).float()  # B K M
        y = copy_labels(A, c_ref)  # B K Q
        target = bins[:, -1].reshape(b, h * w)  # B Q
        log_y = y.clamp_min(eps).log()  # B K Q
        loss = F.nll_loss(log_y, target)
        acc = (y.argmax(dim=1) == target).float().mean()
    return LossOutput(loss, acc)


AB_SCALE = 10.0  # ab units per unit of the regression loss (Huber: quadratic within 10 ab units, linear beyond)


def regression_loss(
    emb: torch.Tensor,
    ab: torch.Tensor,
    centroids: torch.Tensor,
    reference_frames: int = 3,
    temperature: float = 1.0,
    radius: int | None = None,
) -> LossOutput:
    """ab regression through the pointer (a recipe option; the paper quantizes): the references' continuous ab
    copied by A (Eq. 1 with c_i = ab_i), Huber loss against the target's ab in units of `AB_SCALE`.

    emb ``B T D h w``; ab ``B T 2 h w`` (Lab a, b at the feature resolution); centroids ``K 2`` only for `acc`
    (nearest bin of the copied ab == the target's bin, comparable with the quantized loss's accuracy).
    """
    b, t, d, h, w = emb.shape
    with torch.autocast(device_type=emb.device.type, enabled=False):
        A = reference_pointer(emb, reference_frames, temperature, radius)  # B Q M
        ab_ref = ab[:, :reference_frames].float().permute(0, 2, 1, 3, 4).reshape(b, 2, -1)  # B 2 M
        y = copy_labels(A, ab_ref)  # B 2 Q
        target = ab[:, -1].float().reshape(b, 2, h * w)  # B 2 Q
        loss = F.smooth_l1_loss(y / AB_SCALE, target / AB_SCALE)
        c = centroids.float()  # K 2
        acc = (nearest_bin(y.transpose(1, 2), c) == nearest_bin(target.transpose(1, 2), c)).float().mean()
    return LossOutput(loss, acc)


def match_loss(
    emb: torch.Tensor, match: torch.Tensor, reference_frames: int = 3, temperature: float = 1.0
) -> torch.Tensor:
    """Cross-entropy of the pointer at a KNOWN correspondence (a recipe option, not in the paper): emb ``B T D h w``,
    match ``B Q`` long, the index of each target position's true match among the h*w positions of the last
    reference frame (-1: unknown). A_ij is softmax_i(f_i . f_j / T) over that frame; the loss is mean -log A at the
    true i over the known j (0 when none is known). Used on clips made from one photo under a known motion."""
    b, t, d, h, w = emb.shape
    known = match >= 0  # B Q
    if not bool(known.any()):
        return emb.sum() * 0.0  # keeps the graph (DDP) with no contribution
    with torch.autocast(device_type=emb.device.type, enabled=False):
        emb = emb.float()
        f_ref = emb[:, reference_frames - 1].reshape(b, d, h * w)  # B D M (M = h w)
        f_tgt = emb[:, -1].reshape(b, d, h * w)  # B D Q
        logits = affinity_logits(f_ref, f_tgt, temperature)  # B Q M
        return F.cross_entropy(logits[known], match[known])


def assign_bins(ab: torch.Tensor, centroids: torch.Tensor) -> torch.Tensor:
    """ab: ``... 2 h w`` Lab (a, b); centroids ``K 2`` -> nearest-centroid bin ``... h w`` long."""
    return nearest_bin(ab.movedim(-3, -1), centroids.float())


class ColorizationLoss(nn.Module):
    """Eq. 3 from embeddings and ab colors: quantizes ``ab`` with the k-means `centroids` (a buffer); or, with
    `regression`, the pointer's copy of the continuous ab (`regression_loss`)."""

    def __init__(
        self,
        centroids: torch.Tensor,
        reference_frames: int = 3,
        temperature: float = 1.0,
        radius: int | None = None,
        regression: bool = False,
    ):
        super().__init__()
        self.register_buffer("centroids", torch.as_tensor(centroids, dtype=torch.float32))  # K 2
        self.reference_frames = reference_frames
        self.temperature = temperature
        self.radius = radius
        self.regression = bool(regression)  # ab regression (`regression_loss`) instead of Eq. 3

    @property
    def num_colors(self) -> int:
        return self.centroids.shape[0]

    def forward(self, emb: torch.Tensor, ab: torch.Tensor) -> LossOutput:
        """emb ``B T D h w``, ab ``B T 2 h w`` (at the feature resolution)."""
        if self.regression:
            return regression_loss(emb, ab, self.centroids, self.reference_frames, self.temperature, self.radius)
        bins = assign_bins(ab, self.centroids)  # B T h w
        return colorization_loss(
            emb, bins, self.num_colors, self.reference_frames, self.temperature, radius=self.radius
        )
