"""Build the trackers every entry point uses (eval command, `track`, training callbacks) from one place.

A *method* names where the embeddings come from, or a baseline that needs none:
- ``pointer``: the colorization-trained net from ``ckpt`` (``ckpt=random`` = the same net with random weights,
  the paper's no-learning reference), propagated by the shared `vidcolor.propagate.Propagator`;
- ``identity``: the first-frame labels repeated (Table 1);
- ``flow``: OpenCV dense optical flow warping the labels (Table 1).
"""

from __future__ import annotations

from typing import Any

import torch

from vidcolor.errors import InputError

METHODS = ("pointer", "identity", "flow")


def load_embedder(ckpt: str | None, random_seed: int = 0, net: dict | None = None, device: str = "cpu",
                  random_weights: bool = False):
    """(embedder, centroids or None) from a checkpoint path, or ``"random"`` for random weights.

    ``ckpt="random"`` builds the net from `net` (EmbeddingNet arguments; empty = the paper's net);
    ``random_weights=True`` with a checkpoint builds *that checkpoint's* architecture with random weights
    (the no-learning reference of exactly the trained model; its centroids are kept).
    """
    from vidcolor.checkpoint import load_checkpoint, random_embedder

    if ckpt in (None, "", "none"):
        raise InputError("method=pointer needs ckpt=PATH (a .ckpt from `vidcolor train`) or ckpt=random")
    if str(ckpt) == "random":
        return random_embedder(seed=random_seed, **(net or {})).to(device), None
    from vidcolor.export import is_exported, load_exported

    if is_exported(ckpt):  # a folder written by `vidcolor export`: the exported programs, no training code
        if random_weights:
            raise InputError(f"{ckpt}: random_weights needs a checkpoint, not an exported embedder")
        return load_exported(ckpt).to(device), None
    loaded = load_checkpoint(ckpt)
    if random_weights:
        return random_embedder(seed=random_seed, **loaded.net.config).to(device), loaded.centroids
    return loaded.net.to(device), loaded.centroids


def pick_device(device: str = "auto") -> str:
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return device


def segment_tracker(method: str, propagator=None, embedder=None, flow: dict | None = None, progress: bool = False):
    """A SegmentTracker: ``(frames uint8 T H W 3, first_mask int H W) -> uint8 T H W``."""
    if method == "pointer":
        from vidcolor.tasks.segments import PointerSegmentTracker

        return PointerSegmentTracker(embedder, propagator, progress=progress)
    if method == "identity":
        from vidcolor.baselines.identity import IdentitySegmentTracker

        return IdentitySegmentTracker()
    if method == "flow":
        from vidcolor.baselines.flow import FlowSegmentTracker

        return FlowSegmentTracker(**(flow or {}))
    raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def keypoint_tracker(method: str, propagator=None, embedder=None, keypoints: dict[str, Any] | None = None,
                     flow: dict | None = None):
    """A KeypointTracker: ``(frames uint8 T H W 3, keypoints0 J 2 (x, y), visible0 bool J) -> float T J 2``."""
    from vidcolor.tasks import keypoints as kp

    if method == "pointer":
        return kp.PointerKeypointTracker(embedder, propagator, **(keypoints or {}))
    if method == "identity":
        return kp.IdentityKeypointTracker()
    if method == "flow":
        from vidcolor.baselines.flow_keypoints import FlowKeypointTracker

        return FlowKeypointTracker(method=(flow or {}).get("method", "farneback"))
    raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
