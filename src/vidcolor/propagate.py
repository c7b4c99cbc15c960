"""The recursive label propagator of Section 3.3 (inference): context policy, embeddings, label resolution.

For each target frame t the labels are copied from the context frames with the pointer of Eq. 1-2,

    A_ij = softmax over ALL positions i of ALL context frames of f_i . f_j / T,     y_j = sum_i A_ij c_i,

with the inference temperature T = 0.5 and a window of the N = 3 previous frames (paper, "Variable Length
Videos"): the context holds the ground truth at first and the model's own (soft) predictions later.

Context policy (`Propagator.context`), decided once:
  * the context of target t is the `window` previous frames t-N .. t-1, in temporal order;
  * early in a video (t < N) only the frames that exist are used: frames 0 .. t-1. No padding with copies of
    frame 0 (CRW pads, which weights the ground truth N times more; we do not);
  * `keep_first`: frame 0 is always in the context, in addition to the N previous frames (CRW: "first + 20
    previous"); it appears once when it is also one of the previous frames.
Options beyond the paper (all off in conf/propagator/paper.yaml): `topk` (keep the k largest logits per target
position over the whole context, softmax among them), `radius` (a target position attends only to context positions
within a square |dy| <= r, |dx| <= r of the feature grid, or a disc dy^2 + dx^2 <= r^2 with radius_shape="disc";
CRW uses a disc, Euclidean distance < r), `radius_first` (False: the kept frame 0 is exempt from the radius, as
CRW's "long memory"), `normalize` (L2-normalize embeddings first, as CRW; the paper uses raw inner products).

Inference embeddings, decided once. The head is 3D over time (kernels of 3 frames), so a frame's embedding depends
on its neighbours in the clip it is embedded in:
  * embed_mode="clip" (paper default, as in training where the clip is 3 references + the target): for target t
    the 2D backbone runs once per frame (features cached), then the 3D head runs on the clip
    [context frames in temporal order..., t] and the context and target embeddings are taken from that clip. With
    keep_first the clip is [0, t-N, ..., t-1, t] (a jump in time after frame 0, which the head sees as adjacent).
  * embed_mode="causal": every frame s is embedded once, as the last frame of the clip [s-3 .. s] (its up-to-3
    previous frames and itself, the training clip length), and cached; for long contexts where a (N+2)-frame clip
    per target is too dear. Frame 0 is then embedded alone, frame 1 in [0, 1], ...
  * embed_mode="frame": every frame is embedded alone (the 3D head over a 1-frame clip), once, cached: for nets
    trained on single frames (the single-image colorization baseline, `objective: single_image`).
  * a "2D embedder" (anything with `embed_frames(x N C H W) -> N D h w` and `stride`, e.g. an external
    backbone) embeds each frame alone, once, cached; embed_mode does not apply.

Inference input, decided once (`embedder_input`): an embedder declares what it is fed, by attributes
`input_kind` ("gray", the default: L/50 - 1 in [-1, 1], ``T 1 H W``, as in training; or "rgb": (RGB/255 - mean) /
std with `input_mean` / `input_std`, ``T 3 H W``) and `stride` (default 8); frames are resized to the propagator's
`input_size` first (area). Every task (segments, keypoints, colors, PCA) builds its input with it.

Resolution: `labels_to_grid` (area: the mean over each cell's stride x stride pixel block) and `grid_to_image`
(bilinear, cell centres at stride*j + (stride-1)/2) are the ONE place labels change resolution. The network
rounds up (every stride-2 layer of the ResNet has padding so out = ceil(in / 2)), so a 854x480 frame gives a 107x60
grid (`feature_grid`); the image is treated as padded at the bottom/right to grid*stride and cropped back.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence

import torch
import torch.nn.functional as F

from vidcolor.errors import InputError
from vidcolor.pointer import (RADIUS_SHAPES, copy_labels, copy_labels_chunked, copy_labels_local, masked_pointer,
                              radius_mask)

EMBED_MODES = ("clip", "causal", "frame")
CAUSAL_CLIP = 4          # frames per clip in causal mode: 3 references + the frame itself, as in training


class Propagator:
    """Context policy + one propagation step (Eq. 1-2 with temperature T over N context frames)."""

    def __init__(self, window: int = 3, temperature: float = 0.5, keep_first: bool = False,
                 topk: int | None = None, radius: int | None = None, chunk_size: int | None = None,
                 embed_mode: str = "clip", radius_shape: str = "square", radius_first: bool = True,
                 normalize: bool = False, dense: bool = False, tile: int = 8,
                 input_size: Sequence[int] | None = None):
        """chunk_size: target positions per chunk of the non-local path (None: ~16 MiB of logits per chunk);
        tile: target tile side of the local path; dense: use the dense reference (tests, benchmarks);
        input_size: ``[H, W]`` the frames are resized to before embedding (None: as read). Labels still come
        in and go out at the image size; only the feature grid changes (see `network_input`)."""
        if int(window) < 1:
            raise InputError(f"propagator config: window must be >= 1, got {window}")
        if not temperature > 0:
            raise InputError(f"propagator config: temperature must be > 0, got {temperature}")
        if topk is not None and int(topk) < 1:
            raise InputError(f"propagator config: topk must be >= 1 or null, got {topk}")
        if radius is not None and int(radius) < 0:
            raise InputError(f"propagator config: radius must be >= 0 or null, got {radius}")
        if embed_mode not in EMBED_MODES:
            raise InputError(f"propagator config: embed_mode must be one of {EMBED_MODES}, got {embed_mode!r}")
        if radius_shape not in RADIUS_SHAPES:
            raise InputError(f"propagator config: radius_shape must be one of {RADIUS_SHAPES}, got {radius_shape!r}")
        self.window, self.temperature, self.keep_first = int(window), float(temperature), bool(keep_first)
        self.topk = None if topk is None else int(topk)
        self.radius = None if radius is None else int(radius)
        self.chunk_size, self.embed_mode, self.radius_shape = chunk_size, embed_mode, radius_shape
        self.radius_first, self.normalize, self.dense, self.tile = bool(radius_first), bool(normalize), dense, tile
        if input_size is not None and (len(input_size) != 2 or min(int(v) for v in input_size) < 8):
            raise InputError(f"propagator config: input_size must be [H, W] (>= 8 px) or null, got {input_size}")
        self.input_size = None if input_size is None else (int(input_size[0]), int(input_size[1]))

    def __repr__(self) -> str:
        keys = ("window", "temperature", "keep_first", "topk", "radius", "embed_mode", "radius_shape", "dense",
                "input_size")
        return f"Propagator({', '.join(f'{k}={getattr(self, k)!r}' for k in keys)})"

    def context(self, t: int) -> list[int]:
        """Indices of the context frames of target t, in temporal order: [0?] + [t-N .. t-1], clipped at 0."""
        ctx = list(range(max(0, t - self.window), t))
        if self.keep_first and t > 0 and ctx[0] != 0:
            ctx.insert(0, 0)
        return ctx

    def _num_global(self, ctx: Sequence[int]) -> int:
        """Leading context frames exempt from the radius: the kept frame 0 when radius_first is False."""
        return int(self.keep_first and not self.radius_first and len(ctx) > 0 and ctx[0] == 0)

    def step(self, feats_ctx: torch.Tensor, labels_ctx: torch.Tensor, feat_tgt: torch.Tensor,
             num_global: int = 0) -> torch.Tensor:
        """Labels of the target: ``K h w``.

        feats_ctx ``N D h w`` (context embeddings), labels_ctx ``N K h w`` (any K), feat_tgt ``D h w``.
        num_global: the first that many context frames ignore the radius (see `radius_first`).
        """
        N, D, h, w = feats_ctx.shape
        K = labels_ctx.shape[1]
        if self.normalize:
            feats_ctx, feat_tgt = F.normalize(feats_ctx, dim=1), F.normalize(feat_tgt, dim=0)
        if self.dense:
            mask = None if self.radius is None else radius_mask((h, w), N, self.radius, self.radius_shape,
                                                                 num_global)
            f_ref = feats_ctx.permute(1, 0, 2, 3).reshape(1, D, N * h * w)          # 1 D M
            A = masked_pointer(f_ref, feat_tgt.reshape(1, D, h * w), self.temperature, self.topk, mask)  # 1 Q M
            return copy_labels(A, labels_ctx.permute(1, 0, 2, 3).reshape(1, K, -1))[0].reshape(K, h, w)
        if self.radius is not None:
            return copy_labels_local(feats_ctx, labels_ctx, feat_tgt, self.temperature, self.radius, self.topk,
                                     self.radius_shape, num_global, self.tile)
        f_ref = feats_ctx.permute(1, 0, 2, 3).reshape(1, D, N * h * w)              # 1 D M
        y = copy_labels_chunked(f_ref, feat_tgt.reshape(1, D, h * w),
                                labels_ctx.permute(1, 0, 2, 3).reshape(1, K, -1),
                                self.temperature, self.topk, self.chunk_size)       # 1 K Q
        return y[0].reshape(K, h, w)


# ---------------------------------------------------------------------------------------------------------------
# Embeddings at inference
# ---------------------------------------------------------------------------------------------------------------

class _Embeddings:
    """Per-frame embeddings for targets of one video, computed lazily and cached (rules in the module docstring)."""

    def __init__(self, embedder, gray: torch.Tensor | dict[int, torch.Tensor], mode: str):
        """gray: ``T 1 H W``, or a dict s -> ``1 H W`` that the caller fills as frames arrive (streaming)."""
        self.embedder, self.gray, self.mode = embedder, gray, mode
        self.is_3d = hasattr(embedder, "backbone") and hasattr(embedder, "head")
        if not self.is_3d and not hasattr(embedder, "embed_frames"):
            raise InputError(f"embedder {type(embedder).__name__} has neither backbone/head nor embed_frames")
        self.device = _device_of(embedder)
        self.backbone_cache: dict[int, torch.Tensor] = {}                           # s -> C h w
        self.embed_cache: dict[int, torch.Tensor] = {}                              # s -> D h w

    def _frame(self, s: int) -> torch.Tensor:
        """Network input of frame s: ``1 1 H W``."""
        return self.gray[s][None] if isinstance(self.gray, dict) else self.gray[s:s + 1]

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
                self.embed_cache[s] = self.embedder.head(clip[None])[0, -1]          # T C h w -> D h w
            else:
                self.embed_cache[s] = self.embedder.embed_frames(self._frame(s).to(self.device))[0]
        return self.embed_cache[s]

    def for_target(self, ctx: list[int], t: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(context embeddings ``N D h w``, target embedding ``D h w``)."""
        if self.is_3d and self.mode == "clip":
            clip = torch.stack([self._backbone(s) for s in ctx + [t]])              # N+1 C h w
            emb = self.embedder.head(clip[None])[0]                                   # N+1 D h w
            return emb[:-1], emb[-1]
        return torch.stack([self._single(s) for s in ctx]), self._single(t)

    def forget_before(self, keep: set[int]) -> None:
        """Drop cached frames that no later target needs (bounded memory on long videos)."""
        caches = (self.backbone_cache, self.embed_cache) + ((self.gray,) if isinstance(self.gray, dict) else ())
        for cache in caches:
            for s in [s for s in cache if s not in keep]:
                del cache[s]


def _device_of(embedder) -> torch.device:
    try:
        return next(embedder.parameters()).device
    except (AttributeError, StopIteration, TypeError):
        return torch.device("cpu")


def _needed_later(propagator: Propagator, t: int, num_frames: int | None = None) -> set[int]:
    """Frames that the context (and causal clips) of targets after t can still use (num_frames None: unknown)."""
    keep = set(range(max(0, t + 1 - max(propagator.window, CAUSAL_CLIP)), t + 1))
    if propagator.keep_first:
        keep.add(0)
    return keep if num_frames is None or t + 1 < num_frames else set()


@torch.no_grad()
def propagate_video(embedder, gray: torch.Tensor | Iterable[torch.Tensor], labels0: torch.Tensor,
                    propagator: Propagator, progress: bool = False,
                    num_frames: int | None = None) -> Iterator[torch.Tensor]:
    """Yield one label map ``K h w`` per frame of gray ``T 1 H W`` (network input in [-1, 1]); frame 0 = labels0.

    gray may also be an iterable of ``1 H W`` frames (streaming): frame t is taken from it when target t comes and
    dropped when no later target needs it, so memory is bounded by the context, not by the video's length
    (num_frames, if known, only sizes the progress bar). The labels are the same as for the stacked tensor.
    labels0 ``K h w`` lies on the embedder's feature grid (`labels_to_grid`). Predictions are fed back as the
    context of later frames (recursive, Section 3.3).
    """
    from tqdm.auto import tqdm

    T = gray.shape[0] if isinstance(gray, torch.Tensor) else num_frames
    frames = iter(gray)                                                              # each 1 H W
    buffer: dict[int, torch.Tensor] = {}                                             # s -> 1 H W
    emb = _Embeddings(embedder, buffer, propagator.embed_mode)
    labels = {0: labels0.float()}                                                    # s -> K h w
    first = next(frames, None)
    if first is None:
        return
    buffer[0] = first
    yield labels[0]
    bar = tqdm(desc="propagate", disable=not progress, initial=1, total=T)
    for t, frame in enumerate(frames, start=1):
        buffer[t] = frame
        ctx = propagator.context(t)
        feats_ctx, feat_tgt = emb.for_target(ctx, t)                                 # N D h w, D h w
        if t == 1 and feat_tgt.shape[-2:] != labels0.shape[-2:]:
            raise InputError(f"labels0 grid {tuple(labels0.shape[-2:])} != embedding grid "
                             f"{tuple(feat_tgt.shape[-2:])}: pass labels through labels_to_grid(labels, grid)")
        labels_ctx = torch.stack([labels[s] for s in ctx]).to(feats_ctx.device)      # N K h w
        labels[t] = propagator.step(feats_ctx, labels_ctx, feat_tgt, propagator._num_global(ctx)).cpu()
        bar.update()
        yield labels[t]
        keep = _needed_later(propagator, t, T)
        emb.forget_before(keep)
        for s in [s for s in labels if s not in keep]:
            del labels[s]
    bar.close()


# ---------------------------------------------------------------------------------------------------------------
# Resolution: the one place labels change resolution
# ---------------------------------------------------------------------------------------------------------------

INPUT_KINDS = ("gray", "rgb")


def embedder_input(embedder, frames, input_size: Sequence[int] | None = None):
    """RGB frames ``uint8 T H W 3`` -> (what `embedder` declares it is fed ``T C H' W'``, feature grid ``(h, w)``).

    THE inference input rule of every task: the embedder's `input_kind` ("gray" when it declares none),
    `input_mean` / `input_std` (rgb) and `stride` (8 when it declares none), through `network_input`.
    """
    return network_input(frames, input_size, int(getattr(embedder, "stride", 8)),
                         getattr(embedder, "input_kind", "gray"), getattr(embedder, "input_mean", None),
                         getattr(embedder, "input_std", None))


def network_input(frames, input_size: Sequence[int] | None = None, stride: int = 8, kind: str = "gray",
                  mean: Sequence[float] | None = None, std: Sequence[float] | None = None):
    """RGB frames ``uint8 T H W 3`` -> (network input ``T C H' W'``, feature grid ``(h, w)``).

    The inference input transform: kind "gray" is `gray_input` (L/50 - 1 in [-1, 1], ``T 1 H' W'``, as in
    training); kind "rgb" is (RGB/255 - mean) / std per channel (``T 3 H' W'``, e.g. ImageNet statistics for an
    ImageNet backbone). Frames are first resized to `input_size` ``[H', W']`` when given (area interpolation; the
    paper feeds the network 256x256 frames). The grid is that of the network input; labels reach it with
    `labels_to_grid` from any image size and come back with `grid_to_image`, so callers keep working at the
    image size.
    """
    import cv2
    import numpy as np

    from vidcolor.data.color import gray_input

    if kind not in INPUT_KINDS:
        raise InputError(f"embedder input kind {kind!r} is not known: choose gray (L in [-1, 1]) or rgb (mean/std)")
    frames = np.asarray(frames)
    if input_size is not None and tuple(frames.shape[1:3]) != tuple(input_size):
        size_wh = (int(input_size[1]), int(input_size[0]))
        frames = np.stack([cv2.resize(f, size_wh, interpolation=cv2.INTER_AREA) for f in frames])
    if kind == "gray":
        x = gray_input(frames)                                                           # T 1 H' W'
    else:
        x = rgb_input(frames, mean, std)                                                 # T 3 H' W'
    return x, feature_grid(tuple(x.shape[-2:]), stride)


def rgb_input(frames, mean: Sequence[float] | None, std: Sequence[float] | None) -> torch.Tensor:
    """RGB ``uint8 T H W 3`` -> ``float32 T 3 H W``: (RGB/255 - mean) / std per channel (None: 0 and 1)."""
    import numpy as np

    x = torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float() / 255.0   # T 3 H W
    m = torch.tensor(list(mean) if mean is not None else [0.0] * 3).view(1, 3, 1, 1)
    s = torch.tensor(list(std) if std is not None else [1.0] * 3).view(1, 3, 1, 1)
    return (x - m) / s                                                                     # T 3 H W


def feature_grid(image_hw: tuple[int, int], stride: int = 8) -> tuple[int, int]:
    """(h, w) of the feature grid of an H x W image: ceil(H / stride), ceil(W / stride) (480x854 -> 60x107)."""
    return math.ceil(image_hw[0] / stride), math.ceil(image_hw[1] / stride)


def _strides(image_hw: tuple[int, int], grid_hw: tuple[int, int]) -> tuple[int, int] | None:
    """Integer strides (sy, sx) with grid = ceil(image / stride), or None when there are none."""
    s = tuple(math.ceil(n / g) for n, g in zip(image_hw, grid_hw))
    if all(math.ceil(n / si) == g for n, si, g in zip(image_hw, s, grid_hw)):
        return s
    return None


def labels_to_grid(labels: torch.Tensor, grid_hw: tuple[int, int]) -> torch.Tensor:
    """Area down-sampling ``K H W -> K h w``: each cell is the mean of its stride x stride pixel block.

    The image is padded at the bottom/right by edge replication up to grid*stride (the network's ceil rounding);
    when the sizes are not related by an integer stride, plain area interpolation.
    """
    labels = labels.float()
    s = _strides(tuple(labels.shape[-2:]), tuple(grid_hw))
    if s is None:
        return F.interpolate(labels[None], size=tuple(grid_hw), mode="area")[0]
    H, W = labels.shape[-2:]
    padded = F.pad(labels[None], (0, grid_hw[1] * s[1] - W, 0, grid_hw[0] * s[0] - H), mode="replicate")
    return F.avg_pool2d(padded, kernel_size=s, stride=s)[0]


def grid_to_image(probs: torch.Tensor, image_hw: tuple[int, int]) -> torch.Tensor:
    """Bilinear up-sampling ``K h w -> K H W`` (exactly the image size), the inverse geometry of `labels_to_grid`."""
    s = _strides(tuple(image_hw), tuple(probs.shape[-2:]))
    if s is None:
        return F.interpolate(probs[None].float(), size=tuple(image_hw), mode="bilinear", align_corners=False)[0]
    h, w = probs.shape[-2:]
    up = F.interpolate(probs[None].float(), size=(h * s[0], w * s[1]), mode="bilinear", align_corners=False)[0]
    return up[:, :image_hw[0], :image_hw[1]]


def first_argmax(scores: torch.Tensor) -> torch.Tensor:
    """``K H W`` -> ``long H W``: the same as ``scores.argmax(0)`` (the first maximal channel wins), a running
    maximum over the K channels: on CPU an order of magnitude faster for a few channels over many pixels."""
    best, idx = scores[0].clone(), torch.zeros(scores.shape[1:], dtype=torch.long)
    for k in range(1, scores.shape[0]):
        better = scores[k] > best                                                       # H W
        best = torch.where(better, scores[k], best)
        idx.masked_fill_(better, k)
    return idx
