"""Build the trackers every entry point uses from one place: `vidcolor.api.Model.segment_tracker` /
`keypoint_tracker` / `tracker` (so `track`, `track-points`, `eval`, the app and the API), the training callbacks
(`vidcolor.lit.callbacks`) and the failure analysis (`vidcolor.evaluation.failures`).

A *method* names where the embeddings come from, or a baseline that needs none:
- ``pointer``: embeddings from the `embedder` group (`vidcolor.embedders.from_config`, the one loader: the
  colorization-trained net from ``ckpt``, ``ckpt=random`` = the same net with random weights, the paper's
  no-learning reference, an export or your own module), propagated by the shared `vidcolor.propagate.Propagator`;
- ``identity``: the first-frame labels repeated (Table 1);
- ``flow``: OpenCV dense optical flow warping the labels (Table 1).
"""

# Function-local imports: each tracker's module (OpenCV for the flow baselines) only when that method is asked for.

from __future__ import annotations

from typing import Any

from vidcolor.errors import InputError

METHODS = ("pointer", "identity", "flow")


def check_method(method: str) -> str:
    """`method` if it is one of METHODS, else one InputError naming them."""
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    return method


def segment_tracker(
    method: str,
    propagator=None,
    embedder=None,
    flow: dict | None = None,
    progress: bool = False,
    adaptation=None,
    centroids=None,
    adapt_progress: bool | None = None,
):
    """A SegmentTracker: ``(frames uint8 T H W 3, first_mask int H W) -> uint8 T H W``; adaptation (pointer only):
    `vidcolor.adapt.Adaptation` with the model's color bins `centroids`."""
    if method == "pointer":
        from vidcolor.adapt import NONE
        from vidcolor.tasks.segments import PointerSegmentTracker

        return PointerSegmentTracker(
            embedder,
            propagator,
            progress=progress,
            adaptation=adaptation or NONE,
            centroids=centroids,
            adapt_progress=adapt_progress,
        )
    if method == "identity":
        from vidcolor.baselines.identity import IdentitySegmentTracker

        return IdentitySegmentTracker()
    if method == "flow":
        from vidcolor.baselines.flow import FlowSegmentTracker

        return FlowSegmentTracker(**(flow or {}))
    raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def step_tracker(embedder, propagator, num_frames: int | None = None):
    """The frame-by-frame tracker (`vidcolor.tasks.segments.StepTracker`, the pointer only): ``step(frame uint8 H W
    3, mask=None) -> uint8 H W``; void given on a mask is background (as the API takes masks)."""
    from vidcolor.tasks.segments import StepTracker

    return StepTracker(embedder, propagator, num_frames, void_as_background=True)


def keypoint_tracker(
    method: str,
    propagator=None,
    embedder=None,
    keypoints: dict[str, Any] | None = None,
    flow: dict | None = None,
    adaptation=None,
    centroids=None,
    progress: bool = False,
):
    """A KeypointTracker: ``(frames uint8 T H W 3, keypoints0 J 2 (x, y), visible0 bool J) -> float T J 2``."""
    from vidcolor.tasks import keypoints as kp

    if method == "pointer":
        from vidcolor.adapt import NONE

        return kp.PointerKeypointTracker(
            embedder,
            propagator,
            **(keypoints or {}),
            progress=progress,
            adaptation=adaptation or NONE,
            centroids=centroids,
        )
    if method == "identity":
        from vidcolor.baselines.identity import IdentityKeypointTracker

        return IdentityKeypointTracker()
    if method == "flow":
        from vidcolor.baselines.flow_keypoints import FlowKeypointTracker

        return FlowKeypointTracker(method=(flow or {}).get("method", "farneback"))
    raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
