"""Segment tracking (Section 3.3): instance masks as label distributions, propagated by the pointer.

Objects are ids 1..max(first_mask) (0 = background, "just another category"); ids absent in between are fine: their
channel is all zero on frame 0 and can never gain mass. The soft labels are propagated on the feature grid,
up-sampled to the image size (`grid_to_image`) and only then arg-maxed (`probs_to_mask`; DINO's rule, the
propagator's labels_up="stride" and minmax: up by the stride, channels min-max normalized, arg-max, nearest resize).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator

import numpy as np
import torch

from vidcolor.adapt import NONE, Adaptation, adapt_stream
from vidcolor.errors import InputError
from vidcolor.inference import propagator_input, stride
from vidcolor.propagate import (Propagator, first_argmax, grid_to_image, labels_to_grid, nearest_resize,
                                propagate_video, upsample_by_stride)


def mask_to_onehot(mask, num_objects: int) -> torch.Tensor:
    """int ``H W`` object ids -> float32 ``K H W`` one-hot, K = num_objects + 1 (channel 0 = background)."""
    mask = torch.as_tensor(np.asarray(mask)).long()
    if mask.numel() and (mask.min() < 0 or mask.max() > num_objects):
        raise InputError(f"mask ids must lie in 0..{num_objects}, got {int(mask.min())}..{int(mask.max())}")
    return torch.nn.functional.one_hot(mask, num_objects + 1).permute(2, 0, 1).float()


class PointerSegmentTracker:
    """SegmentTracker: ``__call__(frames uint8 T H W 3, first_mask int H W) -> np.uint8 T H W`` (object ids).

    adaptation: a step before each video (`vidcolor.adapt`): a copy of the embedder trained on that video (with the
    model's color bins `centroids`) tracks it; the loaded embedder is never changed. `last_adapted` holds what
    the last video's adaptation did (None when off)."""

    def __init__(self, embedder, propagator: Propagator, progress: bool = False, adaptation: Adaptation = NONE,
                 centroids=None):
        self.embedder, self.propagator, self.progress = embedder, propagator, progress
        self.adaptation, self.centroids = adaptation, centroids
        self.last_adapted = None

    def __call__(self, frames: np.ndarray, first_mask: np.ndarray) -> np.ndarray:
        """The whole video in, all masks out: `stream` over the stacked frames (one path, one arg-max rule)."""
        frames, first_mask = np.asarray(frames), np.asarray(first_mask)
        check_frames_and_mask(frames, first_mask)
        out = np.empty(frames.shape[:3], np.uint8)                                               # T H W
        for t, (_, mask) in enumerate(self.stream(frames, first_mask, num_frames=len(frames))):
            out[t] = mask
        return out

    def stream(self, frames: Iterable[np.ndarray], first_mask: np.ndarray, num_frames: int | None = None,
               times: dict[str, float] | None = None,
               reread: Callable[[], Iterable[np.ndarray]] | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Streaming form of `__call__`: RGB frames ``uint8 H W 3`` one at a time in, ``(frame, mask uint8 H W)``
        out as soon as each mask exists; only the propagator's context is held, so memory does not grow with the
        video's length (`__call__` is this over the stacked frames). num_frames (if known) sizes the
        progress bar; times (optional) accumulates seconds of the stages done here: "input" (resize + Lab) and
        "upsample" (up-sampling + arg-max) and "adapt". reread (optional): a fresh iterator over the same frames
        from the first, for an adaptation that reads frames ahead (`vidcolor.adapt.adapt_stream`; without it the
        frames read ahead are held until tracked)."""
        frames = iter(frames)
        frame0 = next(frames, None)
        first_mask = np.asarray(first_mask)
        if frame0 is None:
            raise InputError("the video holds no frames")
        check_frames_and_mask(np.asarray(frame0)[None], first_mask)
        num_objects = int(first_mask.max())
        image_hw = first_mask.shape
        times = {} if times is None else times
        pending: deque[np.ndarray] = deque()                                     # frames read, masks not yet out

        def to_gray(frame: np.ndarray):
            pending.append(frame)
            t0 = time.perf_counter()
            x, grid_hw = propagator_input(self.embedder, frame[None], self.propagator)              # 1 C H' W'
            times["input"] = times.get("input", 0.0) + time.perf_counter() - t0
            return x[0], grid_hw                                                 # C H' W'

        gray0, grid_hw = to_gray(frame0)
        labels0 = labels_to_grid(mask_to_onehot(first_mask, num_objects), grid_hw,
                                 self.propagator.labels_down)                                 # K h w
        t0 = time.perf_counter()
        embedder, frames, self.last_adapted = adapt_stream(self.embedder, self.adaptation, frame0, frames, labels0,
                                                           self.propagator, self.centroids, reread, self.progress)
        if self.last_adapted is not None:
            times["adapt"] = times.get("adapt", 0.0) + time.perf_counter() - t0
        rest = (to_gray(frame)[0] for frame in frames)
        stream = propagate_video(embedder, _chain_first(gray0, rest), labels0, self.propagator, self.progress,
                                 num_frames)
        next(stream)                                                             # frame 0: the given mask
        yield pending.popleft(), first_mask.astype(np.uint8)
        for probs in stream:                                                     # K h w
            t0 = time.perf_counter()
            mask = probs_to_mask(probs, image_hw, self.propagator, stride(embedder)).numpy().astype(np.uint8)  # H W
            times["upsample"] = times.get("upsample", 0.0) + time.perf_counter() - t0
            yield pending.popleft(), mask


def probs_to_mask(probs: torch.Tensor, image_hw: tuple[int, int], propagator: Propagator,
                  stride: int = 8) -> torch.Tensor:
    """Soft labels ``K h w`` on the grid -> object ids ``long H W`` at the frame size, by the propagator's rule.

    labels_up="image" (ours): bilinear to the frame size, arg-max. labels_up="stride" (DINO): bilinear by the feature
    stride to ``K h*s w*s``, arg-max there, then the ids resized to the frame size by nearest neighbour. minmax:
    before the arg-max each channel whose maximum is > 0 becomes (x - min) / max(x - min) over the frame (DINO's
    norm_mask; a constant positive channel is 0 / 0 there, which wins DINO's torch.max: here it wins too).
    """
    if propagator.labels_up == "stride":
        scores = upsample_by_stride(probs, stride)                               # K h*s w*s
    else:
        scores = grid_to_image(probs, image_hw)                                  # K H W
    if propagator.minmax:
        scores = minmax_channels(scores)
    ids = first_argmax(scores)                                                   # h*s w*s or H W
    return nearest_resize(ids, image_hw) if propagator.labels_up == "stride" else ids


def minmax_channels(scores: torch.Tensor) -> torch.Tensor:
    """``K H W``: each channel with max > 0 min-max normalized over H W as DINO's norm_mask computes it ((x - min),
    then divided by its max); the others as they are. A constant positive channel (0 / 0 in DINO: NaN, which its
    arg-max picks) becomes +inf, which `first_argmax` picks likewise."""
    flat = scores.flatten(1)                                                     # K HW
    positive = flat.amax(dim=1) > 0                                              # K
    shifted = flat - flat.amin(dim=1, keepdim=True)
    normed = shifted / shifted.amax(dim=1, keepdim=True)
    normed = normed.masked_fill(normed.isnan(), float("inf"))
    return torch.where(positive[:, None], normed, flat).view_as(scores)


def _chain_first(first, rest: Iterator):
    yield first
    yield from rest


def check_frames_and_mask(frames: np.ndarray, first_mask: np.ndarray) -> None:
    """frames ``uint8 T H W 3`` and a first mask ``int H W`` of the same size, at most 255 objects."""
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise InputError(f"frames must be uint8 T H W 3 RGB, got {frames.dtype} {frames.shape}")
    if first_mask.shape != frames.shape[1:3]:
        raise InputError(f"first mask is {first_mask.shape}, frames are {frames.shape[1:3]}: sizes must match")
    if int(first_mask.max(initial=0)) > 255:
        raise InputError(f"first mask has object id {int(first_mask.max())}: at most 255 objects fit the uint8 output")
