"""Inference embeddings, decided once: frames -> what an embedder declares it is fed -> embeddings, cached.

Every task (segments, keypoints, colors, PCA) and the propagator go through this module; nothing else reads what
an embedder declares.

What an embedder declares, by attributes (`input_kind`, `stride`, `is_clipwise`):
  * ``input_kind``: "gray" (the default: L/50 - 1 in [-1, 1], ``T 1 H W``, as in training), "lab" (L/50 - 1,
    a/50, b/50, ``T 3 H W``: nets trained with ``model.net.input=lab``) or "rgb" ((RGB/255 - input_mean) /
    input_std per channel, ``T 3 H W``);
  * ``stride``: feature-grid stride (default 8; the grid is ceil(H / stride) x ceil(W / stride), `feature_grid`);
  * 2D frame-wise (``embed_frames(x N C H W) -> N D h w``) or clip-wise 3D (``backbone(x N C H W) -> N C' h w``
    and ``head(B T C' h w) -> B T D h w``).
Frames are resized to the propagator's ``input_size`` first (area), see `embedder_input`.

How frames are embedded (`Embeddings`, per target of `vidcolor.propagate.propagate_video`). The head is 3D over time
(kernels of 3 frames), so a frame's embedding depends on its neighbours in the clip it is embedded in:
  * embed_mode="clip" (paper default, as in training where the clip is 3 references + the target): for target t
    the 2D backbone runs once per frame (features cached), then the 3D head runs on the clip
    [context frames in temporal order..., t] and the context and target embeddings are taken from that clip. With
    keep_first the clip is [0, t-N, ..., t-1, t] (a jump in time after frame 0, which the head sees as adjacent).
  * embed_mode="causal": every frame s is embedded once, as the last frame of the clip [s-3 .. s] (its up-to-3
    previous frames and itself, the training clip length), and cached; for long contexts where a (N+2)-frame clip
    per target is too dear. Frame 0 is then embedded alone, frame 1 in [0, 1], ...
  * embed_mode="frame": every frame is embedded alone (the 3D head over a 1-frame clip), once, cached: for nets
    trained on single frames (the single-image colorization baseline, `objective: single_image`).
  * a 2D embedder embeds each frame alone, once, cached; embed_mode does not apply.
Whole videos for pictures (`embed_video`, PCA): consecutive non-overlapping clips of the training length.
"""

# Function-local imports: OpenCV, tqdm and vidcolor.data.color only on the paths that resize, show progress or make
# Lab input.

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F

from vidcolor.errors import InputError

INPUT_KINDS = ("gray", "lab", "rgb")
EMBED_MODES = ("clip", "causal", "frame")
INTERPOLATIONS = ("area", "linear")  # how frames are resized to the input size: OpenCV INTER_AREA / INTER_LINEAR
CAUSAL_CLIP = 4  # frames per clip in causal mode: 3 references + the frame itself, as in training


# ---------------------------------------------------------------------------------------------------------------
# What an embedder declares
# ---------------------------------------------------------------------------------------------------------------


def input_kind(embedder) -> str:
    """The input an embedder declares: "gray" (when it declares none), "lab" or "rgb"."""
    return getattr(embedder, "input_kind", "gray")


def stride(embedder) -> int:
    """The feature-grid stride an embedder declares (8 when it declares none)."""
    return int(getattr(embedder, "stride", 8))


def is_clipwise(embedder) -> bool:
    """True for a clip-wise 3D embedder (``backbone`` + ``head``), False for a 2D one (``embed_frames``)."""
    if hasattr(embedder, "backbone") and hasattr(embedder, "head"):
        return True
    if not hasattr(embedder, "embed_frames"):
        raise InputError(f"embedder {type(embedder).__name__} has neither backbone/head nor embed_frames")
    return False


def device_of(embedder) -> torch.device:
    """Where the embedder's parameters live (cpu when it has none)."""
    try:
        return next(embedder.parameters()).device
    except (AttributeError, StopIteration, TypeError):
        return torch.device("cpu")


# ---------------------------------------------------------------------------------------------------------------
# Frames -> network input
# ---------------------------------------------------------------------------------------------------------------


def feature_grid(image_hw: tuple[int, int], stride: int = 8) -> tuple[int, int]:
    """(h, w) of the feature grid of an H x W image: ceil(H / stride), ceil(W / stride) (480x854 -> 60x107)."""
    return math.ceil(image_hw[0] / stride), math.ceil(image_hw[1] / stride)


def embedder_input(embedder, frames, input_size: Sequence[int] | None = None, interpolation: str = "area"):
    """RGB frames ``uint8 T H W 3`` -> (what `embedder` declares it is fed ``T C H' W'``, feature grid ``(h, w)``).

    THE inference input rule of every task: the embedder's `input_kind`, `input_mean` / `input_std` (rgb) and
    `stride`, through `network_input`; input_size is the propagator's (`propagator_input` asks it).
    """
    return network_input(
        frames,
        input_size,
        stride(embedder),
        input_kind(embedder),
        getattr(embedder, "input_mean", None),
        getattr(embedder, "input_std", None),
        interpolation,
    )


def propagator_input(embedder, frames, propagator):
    """`embedder_input` at the size and with the interpolation the propagator asks for (`Propagator.input_hw`:
    its input_size, or its short-side rule on these frames' size)."""
    import numpy as np

    frames_hw = tuple(np.shape(frames)[1:3])
    return embedder_input(embedder, frames, propagator.input_hw(frames_hw), propagator.input_interpolation)


def network_input(
    frames,
    input_size: Sequence[int] | None = None,
    stride: int = 8,
    kind: str = "gray",
    mean: Sequence[float] | None = None,
    std: Sequence[float] | None = None,
    interpolation: str = "area",
):
    """RGB frames ``uint8 T H W 3`` -> (network input ``T C H' W'``, feature grid ``(h, w)``).

    The inference input transform: kind "gray" is `gray_input` (L/50 - 1 in [-1, 1], ``T 1 H' W'``, as in
    training); kind "lab" is `lab_input` (``T 3 H' W'``, as in training); kind "rgb" is (RGB/255 - mean) / std
    per channel (``T 3 H' W'``, e.g. ImageNet statistics for an
    ImageNet backbone). Frames are first resized to `input_size` ``[H', W']`` when given (area interpolation, or
    interpolation="linear": OpenCV's bilinear, as DINO's script; the paper feeds the network 256x256 frames). The grid
    is that of the network input; labels reach it with
    `labels_to_grid` from any image size and come back with `grid_to_image`, so callers keep working at the
    image size.
    """
    import cv2
    import numpy as np

    from vidcolor.data.color import gray_input, lab_input

    if kind not in INPUT_KINDS:
        raise InputError(
            f"embedder input kind {kind!r} is not known: choose gray (L in [-1, 1]), lab or rgb (mean/std)"
        )
    frames = np.asarray(frames)
    if input_size is not None and tuple(frames.shape[1:3]) != tuple(input_size):
        size_wh = (int(input_size[1]), int(input_size[0]))
        if interpolation not in INTERPOLATIONS:
            raise InputError(f"input interpolation {interpolation!r} is not known: choose one of {INTERPOLATIONS}")
        flag = cv2.INTER_AREA if interpolation == "area" else cv2.INTER_LINEAR
        frames = np.stack([cv2.resize(f, size_wh, interpolation=flag) for f in frames])
    if kind == "gray":
        x = gray_input(frames)  # T 1 H' W'
    elif kind == "lab":
        x = lab_input(frames)  # T 3 H' W'
    else:
        x = rgb_input(frames, mean, std)  # T 3 H' W'
    return x, feature_grid(tuple(x.shape[-2:]), stride)


def rgb_input(frames, mean: Sequence[float] | None, std: Sequence[float] | None) -> torch.Tensor:
    """RGB ``uint8 T H W 3`` -> ``float32 T 3 H W``: (RGB/255 - mean) / std per channel (None: 0 and 1)."""
    import numpy as np

    x = torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float() / 255.0  # T 3 H W
    m = torch.tensor(list(mean) if mean is not None else [0.0] * 3).view(1, 3, 1, 1)
    s = torch.tensor(list(std) if std is not None else [1.0] * 3).view(1, 3, 1, 1)
    return (x - m) / s  # T 3 H W


# ---------------------------------------------------------------------------------------------------------------
# Network input -> embeddings
# ---------------------------------------------------------------------------------------------------------------


class Embeddings:
    """Per-frame embeddings for the targets of one video, computed lazily and cached (rules in the module
    docstring)."""

    def __init__(self, embedder, x: torch.Tensor | dict[int, torch.Tensor], mode: str, normalize: bool = False):
        """x: ``T C H W``, or a dict s -> ``C H W`` that the caller fills as frames arrive (streaming).
        normalize: unit-length embeddings over D (a propagator's `normalize`), made as each embedding is made: a
        cached frame is normalized once, not once for every target whose context it is in."""
        self.embedder, self.x, self.mode, self.normalize = embedder, x, mode, normalize
        self.is_3d = is_clipwise(embedder)
        self.device = device_of(embedder)
        self.backbone_cache: dict[int, torch.Tensor] = {}  # s -> C h w
        self.embed_cache: dict[int, torch.Tensor] = {}  # s -> D h w

    def _frame(self, s: int) -> torch.Tensor:
        """Network input of frame s: ``1 C H W``."""
        return self.x[s][None] if isinstance(self.x, dict) else self.x[s : s + 1]

    def _backbone(self, s: int) -> torch.Tensor:
        if s not in self.backbone_cache:
            self.backbone_cache[s] = self.embedder.backbone(self._frame(s).to(self.device))[0]
        return self.backbone_cache[s]

    def _single(self, s: int) -> torch.Tensor:
        """Embedding of frame s alone (2D embedder) or as the last frame of its causal clip: ``D h w``."""
        if s not in self.embed_cache:
            if self.is_3d:
                first = s if self.mode == "frame" else max(0, s - CAUSAL_CLIP + 1)
                clip = torch.stack([self._backbone(u) for u in range(first, s + 1)])
                emb = self.embedder.head(clip[None])[0, -1]  # T C h w -> D h w
            else:
                emb = self.embedder.embed_frames(self._frame(s).to(self.device))[0]
            emb = F.normalize(emb, dim=0) if self.normalize else emb
            self.embed_cache[s] = emb.permute(1, 2, 0).contiguous().permute(2, 0, 1)  # D h w, h w D memory
        return self.embed_cache[s]

    def for_target(self, ctx: list[int], t: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(context embeddings ``N D h w``, target embedding ``D h w``).

        Cached embeddings are held position-major (``h w D`` in memory) and a context is stacked into ``h w N D``
        memory; the tensors are ``N D h w`` / ``D h w`` views of it, so the local pointer (`copy_labels_local`),
        which works position-major, reads them without a transposing copy."""
        if self.is_3d and self.mode == "clip":
            clip = torch.stack([self._backbone(s) for s in ctx + [t]])  # N+1 C h w
            emb = self.embedder.head(clip[None])[0]  # N+1 D h w
            emb = F.normalize(emb, dim=1) if self.normalize else emb
            return emb[:-1], emb[-1]
        ctx_f = torch.stack([self._single(s).permute(1, 2, 0) for s in ctx], dim=2)  # h w N D
        return ctx_f.permute(2, 3, 0, 1), self._single(t)

    def keep_only(self, keep: set[int]) -> None:
        """Drop cached frames that no later target needs (bounded memory on long videos)."""
        caches = (self.backbone_cache, self.embed_cache) + ((self.x,) if isinstance(self.x, dict) else ())
        for cache in caches:
            for s in [s for s in cache if s not in keep]:
                del cache[s]


@torch.no_grad()
def embed_video(embedder, x: torch.Tensor, clip_len: int = 4, progress: bool = False) -> torch.Tensor:
    """Embeddings of every frame, ``x T C H W -> T D h w``, in consecutive clips of `clip_len` frames (the
    training clip length: the 3D head sees the same temporal extent as in training; clips do not overlap) through
    the embedder's clip forward ``B T C H W -> B T D h w``. A 2D embedder (``embed_frames``) embeds each frame
    alone."""
    from tqdm.auto import tqdm

    device = device_of(embedder)
    if hasattr(embedder, "embed_frames"):
        return torch.cat(
            [
                embedder.embed_frames(x[s : s + 1].to(device)).float().cpu()
                for s in tqdm(range(len(x)), desc="embed", disable=not progress, unit="frame")
            ]
        )
    feats = [
        embedder(x[s : s + clip_len][None].to(device))[0].float().cpu()
        for s in tqdm(range(0, len(x), clip_len), desc="embed", disable=not progress, unit="clip")
    ]
    return torch.cat(feats)  # T D h w
