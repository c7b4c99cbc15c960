"""vidcolor: tracking emerges by colorizing videos (Vondrick et al., ECCV 2018).

The public API (`vidcolor.api`; its docstring has the conventions and an example):

    import vidcolor
    model = vidcolor.load()                          # the shipped model; or a checkpoint, an export, "random"
    masks = model.track("video.mp4", "mask.png")     # np.uint8 T H W object ids; model.stream(...) frame by frame
    masks = model.track("video.mp4", {0: "m0.png", 40: "m40.png"})   # masks on any frames (corrections)
    t = model.tracker(); mask = t.step(frame, mask=None)  # frame by frame; t.suggest_frames(k): what to fix next
    tracks = model.track_points("video.mp4", [[x, y]])   # PointTracks: xy float32 T J 2 (x, y) pixels
    colors = model.colorize("video.mp4", [0])        # np.uint8 T H W 3
    feats = model.embed(frames)                      # torch.float32 T D h w

``load``, ``Model`` and ``PointTracks`` are imported on first use (PEP 562), so ``import vidcolor`` loads neither
torch nor Hydra; the errors are plain exceptions, imported at once.

Conventions used everywhere in the package:
- tensors carry shape comments such as ``# B T C H W``; ``D`` is the embedding size (64), ``K`` a number of
  label channels (colors, instances incl. background, keypoints), ``h w`` the feature grid (stride 8).
- keypoints are ``(x, y)`` in pixels of the image as read, 0-based; readers convert their dataset's convention.
- gray network input is L/100 scaled to [-1, 1]; color targets are Lab ``ab``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from vidcolor.errors import CheckpointError, InputError, VidcolorError

if TYPE_CHECKING:
    from vidcolor.api import Model, PointTracks, load, suggest_frames

__version__ = "0.1.0"
__all__ = ["CheckpointError", "InputError", "Model", "PointTracks", "VidcolorError", "load", "suggest_frames"]
_LAZY = {"load", "Model", "PointTracks", "suggest_frames"}  # from vidcolor.api, on first use


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from vidcolor import api

        return getattr(api, name)
    raise AttributeError(f"module 'vidcolor' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _LAZY)
