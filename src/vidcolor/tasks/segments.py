"""Segment tracking (Section 3.3): instance masks as label distributions, propagated by the pointer.

Objects are ids 1..max(first_mask) (0 = background, "just another category"); ids absent in between are fine: their
channel is all zero on frame 0 and can never gain mass. The soft labels are propagated on the feature grid,
up-sampled to the image size (`grid_to_image`) and only then arg-maxed (`probs_to_mask`; DINO's rule, the
propagator's labels_up="stride" and minmax: up by the stride, channels min-max normalized, arg-max, nearest resize).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import replace
from typing import Literal, overload

import numpy as np
import torch
import torch.nn.functional as F

from vidcolor.adapt import NONE, Adaptation, adapt_stream
from vidcolor.errors import InputError
from vidcolor.inference import propagator_input, stride
from vidcolor.io.davis import split_void
from vidcolor.propagate import (
    Propagation,
    Propagator,
    first_argmax,
    grid_to_image,
    labels_to_grid,
    nearest_resize,
    upsample_by_stride,
)
from vidcolor.tasks.annotations import as_annotations, suggest_frames


def mask_to_onehot(mask, num_objects: int) -> torch.Tensor:
    """int ``H W`` object ids -> float32 ``K H W`` one-hot, K = num_objects + 1 (channel 0 = background)."""
    mask = torch.as_tensor(np.asarray(mask)).long()
    if mask.numel() and (mask.min() < 0 or mask.max() > num_objects):
        raise InputError(f"mask ids must lie in 0..{num_objects}, got {int(mask.min())}..{int(mask.max())}")
    return torch.nn.functional.one_hot(mask, num_objects + 1).permute(2, 0, 1).float()


def label_confidence(probs: torch.Tensor, reference_mass: torch.Tensor | None = None) -> float:
    """How sure propagated soft labels ``K h w`` (channel 0 = background) are of the objects, in [0, 1]: the
    sharpness 1 - (the label mass not on each cell's winning label) / (the object mass) (a boundary cell split 50/50
    costs half a cell per object cell), times how much of each object's mass is kept, min over the objects of
    min(m / m_a, m_a / m) with m_a its mass ``K-1`` on the latest annotated frame (`reference_mass`; objects absent
    there do not count). An object that lost its mass gives 0; labels with no object at all give 1.

    Chosen on davis-tune (never on the reported sequences), by the rank correlation with the per-frame J of the
    shipped model within each sequence: 0.76 for the product, 0.44 for the sharpness alone, 0.57 for the mass
    kept alone (docs/annotations.md)."""
    probs = probs.float()
    if probs.shape[0] < 2:
        return 1.0
    objects = float((1.0 - probs[0]).clamp_min(0).sum())
    if objects < 1e-6:
        return 0.0
    doubt = float((1.0 - probs.max(0).values).clamp_min(0).sum())
    sharp = min(1.0, max(0.0, 1.0 - doubt / objects))
    if reference_mass is None:
        return sharp
    ref = reference_mass.float()
    mass = probs[1 : 1 + len(ref)].sum((1, 2))  # K-1
    there = ref > 1e-6
    if not bool(there.any()):
        return sharp
    kept = torch.minimum(mass[there] / ref[there], ref[there] / mass[there].clamp_min(1e-12))
    return float(sharp * float(kept.min().clamp(0, 1)))


class StepTracker:
    """The frame-by-frame segment tracker (as Cutie's ``InferenceCore.step(image, mask)``): ``step(frame uint8
    H W 3, mask=None) -> uint8 H W`` object ids.

    A frame given with a mask (``int H W`` ids, 0 = background) is output as given and becomes a reference: the
    first stays as long as the window (or for the whole video with the propagator's keep_first), every later one
    (a correction) for the rest of the video (`vidcolor.propagate.Propagator.plan`); a new object id may start on
    any annotated frame. Frames before the first mask are background. Only the context is held
    (`vidcolor.propagate.Propagation`). `confidence` holds each frame's `label_confidence` (against the objects'
    mass on the latest annotated frame; 1 on annotated frames, NaN before the first), `annotated` the frames given a
    mask; `suggest_frames(k)` the frames to annotate next.
    Every batch call (`PointerSegmentTracker`, the API, `vidcolor track`, eval) is a loop over `step`.
    """

    def __init__(
        self,
        embedder,
        propagator: Propagator,
        num_frames: int | None = None,
        times: dict[str, float] | None = None,
        void_as_background: bool = False,
    ):
        """num_frames (if known) lets the last frame drop the context; times (optional) accumulates seconds of
        "input" (resize + Lab) and "upsample" (up-sampling + arg-max); void_as_background: 255 (DAVIS void) in a
        given mask is background (the API's rule; the trackers take ids as given, as they always did)."""
        self.embedder, self.propagator, self.void_as_background = embedder, propagator, void_as_background
        self.state = Propagation(embedder, propagator, num_frames)
        self.times = {} if times is None else times
        self.confidence: list[float] = []
        self.annotated: list[int] = []
        self.image_hw: tuple[int, int] | None = None
        self.num_objects = 0
        self.reference_mass: torch.Tensor | None = None  # K-1, latest given
        self.probs: torch.Tensor | None = None  # K h w: the last frame's soft labels (None: given or before any)

    @overload
    def step(self, frame: np.ndarray, mask: np.ndarray | None = None, output: Literal[True] = True) -> np.ndarray: ...

    @overload
    def step(self, frame: np.ndarray, mask: np.ndarray | None = None, *, output: Literal[False]) -> None: ...

    def step(self, frame: np.ndarray, mask: np.ndarray | None = None, output: bool = True) -> np.ndarray | None:
        """The mask ``uint8 H W`` of the next frame ``uint8 H W 3`` RGB: `mask` itself when given (checked: the
        frame's size, ids 0..255), else the propagated one (`probs_to_mask`: the propagator's output rule).
        output=False: a propagated frame's mask is not made (None; its soft labels are `probs`), for a caller that
        merges them first (`PointerSegmentTracker`'s backward pass)."""
        frame = np.asarray(frame)
        if self.image_hw is None:
            self.image_hw = tuple(frame.shape[:2])
        if frame.shape != (*self.image_hw, 3) or frame.dtype != np.uint8:
            raise InputError(
                f"frame {len(self.confidence)}: frames must be uint8 {self.image_hw[0]} "
                f"{self.image_hw[1]} 3 RGB as the first, got {frame.dtype} {frame.shape}"
            )
        if mask is not None:
            check_frames_and_mask(frame[None], np.asarray(mask))
        t0 = time.perf_counter()
        x, grid_hw = propagator_input(self.embedder, frame[None], self.propagator)  # 1 C H' W'
        self.times["input"] = self.times.get("input", 0.0) + time.perf_counter() - t0
        if mask is not None:
            mask = split_void(np.asarray(mask))[0] if self.void_as_background else np.asarray(mask)
            self.num_objects = max(self.num_objects, int(mask.max(initial=0)))
            labels = labels_to_grid(
                mask_to_onehot(mask, self.num_objects), grid_hw, self.propagator.labels_down
            )  # K h w
            self.state.step(x[0], labels)
            self.probs = None
            self.reference_mass = labels[1:].sum((1, 2))  # K-1
            self.annotated.append(len(self.confidence))
            self.confidence.append(1.0)
            return mask.astype(np.uint8)
        probs = self.probs = self.state.step(x[0])  # K h w
        if probs is None:  # no mask yet
            self.confidence.append(float("nan"))
            return np.zeros(self.image_hw, np.uint8)
        self.confidence.append(label_confidence(probs, self.reference_mass))
        if not output:
            return None
        t0 = time.perf_counter()
        out = self.to_mask(probs)
        self.times["upsample"] = self.times.get("upsample", 0.0) + time.perf_counter() - t0
        return out

    def to_mask(self, probs: torch.Tensor) -> np.ndarray:
        """Soft labels ``K h w`` of this tracker's grid -> ``uint8 H W`` ids at the frame size (`probs_to_mask`)."""
        assert self.image_hw is not None, "to_mask before the first step"
        return probs_to_mask(probs, self.image_hw, self.propagator, stride(self.embedder)).numpy().astype(np.uint8)

    def suggest_frames(self, k: int = 1) -> list[int]:
        """The k frames seen so far to annotate next (`vidcolor.tasks.annotations.suggest_frames`)."""
        return suggest_frames(self.confidence, k, self.annotated)


class PointerSegmentTracker:
    """SegmentTracker: ``__call__(frames uint8 T H W 3, masks) -> np.uint8 T H W`` (object ids); masks: the first
    frame's ``int H W`` or ``{frame index: int H W}`` (annotations on any frames, `StepTracker`).

    adaptation: a step before each video (`vidcolor.adapt`): a copy of the embedder trained on that video (with the
    model's color bins `centroids`, from the mask of frame 0) tracks it; the loaded embedder is never changed.
    `last_adapted` holds what the last video's adaptation did (None when off); adapt_progress: show the
    adaptation's bar ("adapting 40/100"; None: as `progress`)."""

    def __init__(
        self,
        embedder,
        propagator: Propagator,
        progress: bool = False,
        adaptation: Adaptation = NONE,
        centroids=None,
        adapt_progress: bool | None = None,
    ):
        self.embedder, self.propagator, self.progress = embedder, propagator, progress
        self.adaptation, self.centroids = adaptation, centroids
        self.adapt_progress = progress if adapt_progress is None else adapt_progress
        self.last_adapted = None

    def __call__(self, frames: np.ndarray, masks) -> np.ndarray:
        """The whole video in, all masks out: `stream` over the stacked frames (one path, one arg-max rule)."""
        frames = np.asarray(frames)
        annotations = as_annotations(masks)
        for mask in annotations.values():
            check_frames_and_mask(frames, mask)
        out = np.empty(frames.shape[:3], np.uint8)  # T H W
        for t, (_, mask) in enumerate(self.stream(frames, annotations, num_frames=len(frames))):
            out[t] = mask
        return out

    def tracker(
        self, embedder=None, num_frames: int | None = None, times: dict[str, float] | None = None
    ) -> StepTracker:
        """A fresh `StepTracker` with this tracker's propagator (and `embedder`, e.g. an adapted copy; None: its
        own)."""
        return StepTracker(self.embedder if embedder is None else embedder, self.propagator, num_frames, times)

    def stream(
        self,
        frames: Iterable[np.ndarray],
        masks,
        num_frames: int | None = None,
        times: dict[str, float] | None = None,
        reread: Callable[[], Iterable[np.ndarray]] | None = None,
        confidence: list[float] | None = None,
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Streaming form of `__call__`: RGB frames ``uint8 H W 3`` one at a time in, ``(frame, mask uint8 H W)``
        out as soon as each mask exists, a loop over `StepTracker.step`; only the propagator's context is held,
        so memory does not grow with the video's length. masks: the first frame's or ``{t: mask}``. num_frames
        (if known) sizes the progress bar; times (optional) accumulates seconds of "input", "upsample" and
        "adapt"; confidence (optional): a list that gets each frame's `label_confidence`. reread (optional): a
        fresh iterator over the same frames from the first, for an adaptation that reads frames ahead
        (`vidcolor.adapt.adapt_stream`; without it the frames read ahead are held until tracked)."""
        from tqdm.auto import tqdm

        annotations = as_annotations(masks)
        frames = iter(frames)
        frame0 = next(frames, None)
        if frame0 is None:
            raise InputError("the video holds no frames")
        frame0 = np.asarray(frame0)
        for mask in annotations.values():
            check_frames_and_mask(frame0[None], mask)
        if num_frames is not None and max(annotations) >= num_frames:
            raise InputError(f"annotations: frame {max(annotations)} is given, the video has {num_frames} frames")
        times = {} if times is None else times
        t0 = time.perf_counter()
        embedder, frames, self.last_adapted = self._adapt(frame0, frames, annotations, reread)
        if self.last_adapted is not None:
            times["adapt"] = times.get("adapt", 0.0) + time.perf_counter() - t0
        step = self.tracker(embedder, num_frames, times)
        bar = tqdm(desc="propagate", disable=not self.progress, total=num_frames)
        pairs = _chain_first(frame0, frames)
        if self.propagator.backward != "none":
            pairs = self._both_ways(step, pairs, annotations, embedder, times)
        else:
            pairs = ((frame, step.step(frame, annotations.get(t))) for t, frame in enumerate(pairs))
        for pair in pairs:
            yield pair
            bar.update()
        bar.close()
        if confidence is not None:
            confidence.extend(step.confidence)
        if max(annotations) >= len(step.confidence):
            raise InputError(
                f"annotations: frame {max(annotations)} is given, the video has {len(step.confidence)} frames"
            )

    def _both_ways(
        self,
        step: StepTracker,
        frames: Iterator[np.ndarray],
        annotations: dict[int, np.ndarray],
        embedder,
        times: dict[str, float],
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """`stream`'s loop with the propagator's `backward` on: frames after the last annotation as forward only;
        the frames before an annotation b (back to the annotation a before it, or to frame 0) are held (frames
        and their forward soft labels) until b is reached, then propagated back from b alone (a fresh tracker,
        b's mask, the frames in reverse order) and merged (`merge_directions`); the confidence of a merged frame
        is the merge of the two. Memory: the frames between two annotations; nothing after the last one."""
        last = max(annotations)
        held: list[tuple[int, np.ndarray, torch.Tensor | None]] = []  # (t, frame, forward K h w)
        for t, frame in enumerate(frames):
            if t in annotations:
                out = step.step(frame, annotations[t])
                if held:
                    yield from self._merged(step, held, t, frame, annotations[t], embedder, times)
                    held = []
                yield frame, out
            elif t > last:
                yield frame, step.step(frame)
            else:
                step.step(frame, output=False)  # its mask waits for the merge
                held.append((t, frame, step.probs))

    def _merged(
        self,
        step: StepTracker,
        held: list,
        b: int,
        frame_b: np.ndarray,
        mask_b: np.ndarray,
        embedder,
        times: dict[str, float],
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """The held frames (forward labels, the annotation a = held[0][0] - 1 before them or none) merged with the
        labels propagated back from annotation b."""
        back = StepTracker(embedder, replace(self.propagator, backward="none"), None, times)
        back.step(frame_b, mask_b)
        a = held[0][0] - 1 if held[0][2] is not None else None
        merged: dict[int, torch.Tensor] = {}
        for t, frame, forward in reversed(held):
            back.step(frame, output=False)
            assert back.probs is not None  # a propagated frame's soft labels
            c_back = back.confidence[-1]
            c_fwd = step.confidence[t] if forward is not None else 0.0
            merged[t], step.confidence[t] = merge_directions(
                forward, back.probs, t, a, b, c_fwd, c_back, self.propagator.backward
            )
        for t, frame, _ in held:
            yield frame, step.to_mask(merged[t])

    def _adapt(
        self, frame0: np.ndarray, frames: Iterator[np.ndarray], annotations: dict[int, np.ndarray], reread
    ) -> tuple:
        """The adaptation step (`vidcolor.adapt.adapt_stream`) from frame 0's mask: (embedder, frames, adapted)."""
        if not self.adaptation.active:
            return self.embedder, frames, None
        if 0 not in annotations:
            raise InputError(f"adapt={self.adaptation.kind}: adaptation starts from the mask of frame 0; give it")
        first_mask = annotations[0]
        _, grid_hw = propagator_input(self.embedder, frame0[None], self.propagator)
        labels0 = labels_to_grid(
            mask_to_onehot(first_mask, int(first_mask.max(initial=0))), grid_hw, self.propagator.labels_down
        )  # K h w
        return adapt_stream(
            self.embedder,
            self.adaptation,
            frame0,
            frames,
            labels0,
            self.propagator,
            self.centroids,
            reread,
            self.adapt_progress,
        )


def merge_directions(
    forward: torch.Tensor | None,
    backward: torch.Tensor,
    t: int,
    a: int | None,
    b: int,
    c_forward: float,
    c_backward: float,
    rule: str,
) -> tuple[torch.Tensor, float]:
    """Frame t's soft labels from the two directions -> (``K h w`` merged, its confidence). forward ``K_f h w``
    came from annotation a < t (None: t lies before the first annotation: the backward labels alone), backward
    ``K_b h w`` from annotation b > t; the fewer channels are padded with zeros (an object given first at b).
    rule "distance": weights (b - t) / (b - a) forward and (t - a) / (b - a) backward (the nearer annotation
    counts more); "confidence": weights c / (c_forward + c_backward) of the two frames' `label_confidence`
    (distance's when both are 0). The merged confidence is the same weighted mean of the two."""
    if forward is None or a is None:
        return backward, c_backward
    k = max(forward.shape[0], backward.shape[0])
    forward, backward = (F.pad(p, (0, 0, 0, 0, 0, k - p.shape[0])) for p in (forward, backward))
    w_back = (t - a) / (b - a)
    if rule == "confidence" and c_forward + c_backward > 0:
        w_back = c_backward / (c_forward + c_backward)
    return (1.0 - w_back) * forward + w_back * backward, (1.0 - w_back) * c_forward + w_back * c_backward


def probs_to_mask(
    probs: torch.Tensor, image_hw: tuple[int, int], propagator: Propagator, stride: int = 8
) -> torch.Tensor:
    """Soft labels ``K h w`` on the grid -> object ids ``long H W`` at the frame size, by the propagator's rule.

    labels_up="image" (ours): bilinear to the frame size, arg-max. labels_up="stride" (DINO): bilinear by the feature
    stride to ``K h*s w*s``, arg-max there, then the ids resized to the frame size by nearest neighbour. minmax:
    before the arg-max each channel whose maximum is > 0 becomes (x - min) / max(x - min) over the frame (DINO's
    norm_mask; a constant positive channel is 0 / 0 there, which wins DINO's torch.max: here it wins too).
    """
    if propagator.labels_up == "stride":
        scores = upsample_by_stride(probs, stride)  # K h*s w*s
    else:
        scores = grid_to_image(probs, image_hw)  # K H W
    if propagator.minmax:
        scores = minmax_channels(scores)
    ids = first_argmax(scores)  # h*s w*s or H W
    return nearest_resize(ids, image_hw) if propagator.labels_up == "stride" else ids


def minmax_channels(scores: torch.Tensor) -> torch.Tensor:
    """``K H W``: each channel with max > 0 min-max normalized over H W as DINO's norm_mask computes it ((x - min),
    then divided by its max); the others as they are. A constant positive channel (0 / 0 in DINO: NaN, which its
    arg-max picks) becomes +inf, which `first_argmax` picks likewise."""
    flat = scores.flatten(1)  # K HW
    positive = flat.amax(dim=1) > 0  # K
    shifted = flat - flat.amin(dim=1, keepdim=True)
    normed = shifted / shifted.amax(dim=1, keepdim=True)
    normed = normed.masked_fill(normed.isnan(), float("inf"))
    return torch.where(positive[:, None], normed, flat).view_as(scores)


def _chain_first(first, rest: Iterable):
    yield first
    yield from rest


def check_frames_and_mask(frames: np.ndarray, first_mask: np.ndarray) -> None:
    """frames ``uint8 T H W 3`` and a first mask ``int H W`` of the same size, at most 255 objects."""
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise InputError(f"frames must be uint8 T H W 3 RGB, got {frames.dtype} {frames.shape}")
    if first_mask.shape != frames.shape[1:3]:
        raise InputError(f"mask is {first_mask.shape}, frames are {frames.shape[1:3]}: sizes must match")
    if int(first_mask.max(initial=0)) > 255:
        raise InputError(f"mask has object id {int(first_mask.max())}: at most 255 objects fit the uint8 output")
