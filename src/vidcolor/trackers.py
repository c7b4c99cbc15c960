"""Build the trackers every entry point uses (eval command, `track`, training callbacks) from one place.

A *method* names where the embeddings come from, or a baseline that needs none:
- ``pointer``: embeddings from the `embedder` group (vidcolor.embedders: the colorization-trained net from ``ckpt``,
  ``ckpt=random`` = the same net with random weights, the paper's no-learning reference, an export or your own
  module), propagated by the shared `vidcolor.propagate.Propagator`;
- ``identity``: the first-frame labels repeated (Table 1);
- ``flow``: OpenCV dense optical flow warping the labels (Table 1).
"""

from __future__ import annotations

from typing import Any

import torch

from vidcolor.errors import InputError

METHODS = ("pointer", "identity", "flow")


def embedder_from_config(cfg, device: str | None = None):
    """(embedder, centroids or None) from a command config's `embedder` group and the short keys mapped onto it
    (ckpt=, random_weights=, net=, random_seed=): see `vidcolor.embedders`. device None: `cfg.device` (auto:
    cuda when available)."""
    from vidcolor.embedders import from_config

    return from_config(cfg, pick_device(cfg.device) if device is None else device)


def embedder_name(cfg) -> str:
    """What embeds, in one line (summaries): the checkpoint, export or module of `cfg`."""
    from vidcolor.embedders import describe, resolve

    return describe(resolve(cfg))


def load_embedder(ckpt: str | None, random_seed: int = 0, net: dict | None = None, device: str = "cpu",
                  random_weights: bool = False):
    """(embedder, centroids or None) from a checkpoint path, an export folder, or ``"random"`` for random weights
    (the short keys without a config; `embedder_from_config` is what the commands use).

    ``ckpt="random"`` builds the net from `net` (EmbeddingNet arguments; empty = the paper's net);
    ``random_weights=True`` with a checkpoint builds *that checkpoint's* architecture with random weights
    (the no-learning reference of exactly the trained model; its centroids are kept).
    """
    from omegaconf import OmegaConf

    from vidcolor.embedders import build, resolve

    spec = {"kind": "vidcolor", "ckpt": ckpt, "random_weights": random_weights, "seed": random_seed, "net": net or {}}
    return build(resolve(OmegaConf.create({"embedder": spec})), device)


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
        from vidcolor.baselines.identity import IdentityKeypointTracker

        return IdentityKeypointTracker()
    if method == "flow":
        from vidcolor.baselines.flow_keypoints import FlowKeypointTracker

        return FlowKeypointTracker(method=(flow or {}).get("method", "farneback"))
    raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
