"""The recursive label propagator of Section 3.3 (inference): context policy, propagation step, label resolution.

For each target frame t the labels are copied from the context frames with the pointer of Eq. 1-2,

    A_ij = softmax over ALL positions i of ALL context frames of f_i . f_j / T,     y_j = sum_i A_ij c_i,

with the inference temperature T = 0.5 and a window of the N = 3 previous frames (paper, "Variable Length
Videos"): the context holds the ground truth at first and the model's own (soft) predictions later.

Context policy (`Propagator.context`), decided once:
  * the context of target t is the `window` previous frames t-N .. t-1, in temporal order;
  * early in a video (t < N) only the frames that exist are used: frames 0 .. t-1. No padding with copies of
    frame 0 (CRW pads, which weights the ground truth N times more; we do not, unless `pad_first`);
  * `keep_first`: frame 0 is always in the context, in addition to the N previous frames (CRW: "first + 20
    previous"); it appears once when it is also one of the previous frames;
  * `dilation` d (1 in the paper): the N context frames are t-d, t-2d, .., t-Nd instead (clipped at 0, each frame
    once), so references lie as far apart as the training clips' frames do (d = 4 at DAVIS's 24 fps is the 6 fps of
    training) and a label passes through ~t/d predictions instead of t (MAST's dilated memory, a later tracker);
  * annotated frames (labels given on any frames, not only frame 0: a user's corrections): the window restarts at
    the latest annotation, and every annotation after the first stays in context for the rest of the video (as
    keep_first keeps frame 0; the first follows keep_first, so one annotation on frame 0 is the paper's policy).
Options beyond the paper (all off in conf/propagator/paper.yaml): `topk` (keep the k largest logits per target
position over the whole context, softmax among them), `radius` (a target position attends only to context positions
within a square |dy| <= r, |dx| <= r of the feature grid, or a disc dy^2 + dx^2 <= r^2 with radius_shape="disc";
CRW uses a disc, Euclidean distance < r), `radius_first` (False: the kept frame 0 is exempt from the radius, as
CRW's "long memory"), `normalize` (L2-normalize embeddings first, as CRW; the paper uses raw inner products),
`pad_first` (CRW: the window is filled up to N frames with copies of frame 0 early in a video; off: no padding).

The published protocols' other rules, each an option that is off by default (conf/propagator/dino.yaml sets them
all to DINO's eval_video_segmentation.py):
  * input: `input_short_side` S with `input_multiple` m (frames resized so the short side is S and the long side
    floor(S * long / short / m) * m, DINO: 480 and 64), `input_interpolation` ("area", ours, or "linear",
    OpenCV's bilinear as DINO's cv2.resize);
  * labels to the grid: `labels_down` ("area": the mean of each cell's pixels, ours; "nearest": the mask resized
    to the grid by nearest neighbour, as DINO's read_seg with PIL);
  * labels back to the frame: `labels_up` ("image": bilinear straight to the frame size, ours; "stride": bilinear
    by the feature stride to grid * stride, then the arg-max resized to the frame size by nearest neighbour, DINO)
    and `minmax` (each object channel min-max normalized over the frame before the arg-max, DINO's norm_mask);
  * top-k: `topk_ties` (every logit equal to the k-th kept too, DINO's ``aff[aff < kth] = 0``; the logits then
    formed as (f_i . f_j) / T, as DINO forms them, so that its float ties are ours).
Annotations given ahead (a batch or streaming track with masks of several frames): `backward` ("none": forward only,
the paper's; "distance" / "confidence") also propagates back from each later annotation over the frames before it
and merges the two directions (`vidcolor.tasks.segments.merge_directions`). The frame-by-frame tracker is causal:
it ignores it.

The plan of each target (`Propagator.plan(t, num_frames)`): its context frames, how many of them are exempt from
the radius, and which frames any later target can still use (everything else is dropped: bounded memory).
Inference embeddings and input (which frames form the clip the 3D head sees, gray or RGB, input_size) are decided
once in `vidcolor.inference`; this module holds pure tensors and imports no image or Lab code.

Resolution: `labels_to_grid` (area: the mean over each cell's stride x stride pixel block) and `grid_to_image`
(bilinear, cell centres at stride*j + (stride-1)/2) are the ONE place labels change resolution; `cell_strides_yx` is
their geometry (the keypoint task reads points on and off the grid with it). The network rounds up (every
stride-2 layer of the ResNet has padding so out = ceil(in / 2)), so a 854x480 frame gives a 107x60 grid
(`vidcolor.inference.feature_grid`); the image is treated as padded at the bottom/right to grid*stride and cropped
back.
"""

# Function-local imports: tqdm only when a progress bar is shown.

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import torch
import torch.nn.functional as F

from vidcolor import options
from vidcolor.errors import InputError
from vidcolor.inference import CAUSAL_CLIP, EMBED_MODES, INTERPOLATIONS, Embeddings
from vidcolor.pointer import (
    RADIUS_SHAPES,
    copy_labels,
    copy_labels_chunked,
    copy_labels_local,
    masked_pointer,
    radius_mask,
)


@dataclass(frozen=True)
class Plan:
    """What target t needs: `context` (frame indices, temporal order), `num_global` (the leading context frames
    exempt from the radius), `keep` (frames that any later target can still use; empty after the last target)."""

    context: list[int]
    num_global: int
    keep: frozenset[int]


@dataclass(frozen=True)
class Propagator:
    """Context policy + one propagation step (Eq. 1-2 with temperature T over N context frames).

    chunk_size: target positions per chunk of the non-local path (None: ~16 MiB of logits per chunk);
    tile: target tile side of the local path; dense: use the dense reference (tests, benchmarks);
    input_size: ``[H, W]`` the frames are resized to before embedding (None: as read). Labels still come in and go
    out at the image size; only the feature grid changes (see `vidcolor.inference.embedder_input`).
    input_short_side / input_multiple / input_interpolation, labels_down, labels_up, minmax, pad_first: the
    protocol rules of the module docstring (`input_hw` says the size a frame is embedded at).
    """

    window: int = 3
    temperature: float = 0.5
    keep_first: bool = False
    topk: int | None = None
    radius: int | None = None
    chunk_size: int | None = None
    embed_mode: str = "clip"
    radius_shape: str = "square"
    radius_first: bool = True
    normalize: bool = False
    dense: bool = False
    tile: int = 8
    input_size: tuple[int, int] | None = None
    dilation: int = 1
    pad_first: bool = False
    input_short_side: int | None = None
    input_multiple: int = 1
    input_interpolation: str = "area"
    labels_down: str = "area"
    labels_up: str = "image"
    minmax: bool = False
    topk_ties: bool = False
    backward: str = "none"

    def __post_init__(self):
        # each value's type first: temperature='hot' is one line, not a TypeError from a comparison
        for key, minimum in (
            ("window", 1),
            ("dilation", 1),
            ("topk", 1),
            ("radius", 0),
            ("chunk_size", 1),
            ("tile", 1),
        ):
            options.integer(
                f"propagator config: {key}",
                getattr(self, key),
                minimum=minimum,
                none=key in ("topk", "radius", "chunk_size"),
            )
        options.number("propagator config: temperature", self.temperature, above=0)
        if int(self.window) < 1:
            raise InputError(f"propagator config: window must be >= 1, got {self.window}")
        if int(self.dilation) < 1:
            raise InputError(f"propagator config: dilation must be >= 1 (1: the previous frames), got {self.dilation}")
        if not self.temperature > 0:
            raise InputError(f"propagator config: temperature must be > 0, got {self.temperature}")
        if self.topk is not None and int(self.topk) < 1:
            raise InputError(f"propagator config: topk must be >= 1 or null, got {self.topk}")
        if self.radius is not None and int(self.radius) < 0:
            raise InputError(f"propagator config: radius must be >= 0 or null, got {self.radius}")
        if self.embed_mode not in EMBED_MODES:
            raise InputError(f"propagator config: embed_mode must be one of {EMBED_MODES}, got {self.embed_mode!r}")
        if self.radius_shape not in RADIUS_SHAPES:
            raise InputError(
                f"propagator config: radius_shape must be one of {RADIUS_SHAPES}, got {self.radius_shape!r}"
            )
        size = self.input_size
        if size is not None and (len(size) != 2 or min(int(v) for v in size) < 8):
            raise InputError(f"propagator config: input_size must be [H, W] (>= 8 px) or null, got {size}")
        if self.input_short_side is not None and int(self.input_short_side) < 8:
            raise InputError(
                f"propagator config: input_short_side must be >= 8 px or null, got {self.input_short_side}"
            )
        if self.input_short_side is not None and size is not None:
            raise InputError("propagator config: give input_size or input_short_side, not both")
        if self.topk_ties and self.radius is not None and self.keep_first and not self.radius_first:
            raise InputError(
                "propagator config: topk_ties needs every context frame inside the radius (radius_first=true)"
            )
        if int(self.input_multiple) < 1:
            raise InputError(f"propagator config: input_multiple must be >= 1, got {self.input_multiple}")
        for key, allowed in (
            ("input_interpolation", INTERPOLATIONS),
            ("labels_down", LABELS_DOWN),
            ("labels_up", LABELS_UP),
            ("backward", BACKWARD),
        ):
            if getattr(self, key) not in allowed:
                raise InputError(f"propagator config: {key} must be one of {allowed}, got {getattr(self, key)!r}")
        normal = dict(
            window=int(self.window),
            temperature=float(self.temperature),
            keep_first=bool(self.keep_first),
            topk=None if self.topk is None else int(self.topk),
            radius=None if self.radius is None else int(self.radius),
            chunk_size=None if self.chunk_size is None else int(self.chunk_size),
            embed_mode=str(self.embed_mode),
            radius_shape=str(self.radius_shape),
            radius_first=bool(self.radius_first),
            normalize=bool(self.normalize),
            dense=bool(self.dense),
            tile=int(self.tile),
            input_size=None if size is None else (int(size[0]), int(size[1])),
            dilation=int(self.dilation),
            pad_first=bool(self.pad_first),
            input_short_side=None if self.input_short_side is None else int(self.input_short_side),
            input_multiple=int(self.input_multiple),
            input_interpolation=str(self.input_interpolation),
            labels_down=str(self.labels_down),
            labels_up=str(self.labels_up),
            minmax=bool(self.minmax),
            topk_ties=bool(self.topk_ties),
            backward=str(self.backward),
        )
        for key, value in normal.items():
            object.__setattr__(self, key, value)

    def context(self, t: int, annotated: Iterable[int] = (0,)) -> list[int]:
        """Indices of the context frames of target t, in temporal order: [0?] + [t-N .. t-1], clipped at 0
        (with dilation d: [t-Nd, .., t-2d, t-d], each clipped at 0, each frame once); with `annotated` frames (the
        frames whose labels were given, see `plan`) the window is clipped at the latest annotation instead, and
        every annotation after the first is also context.

        pad_first (CRW's test.py): the N frames are always N, those before the latest annotation (frame 0 in the
        paper) copies of it, so it may appear several times; the frames `memory` keeps (frame 0 with keep_first:
        CRW's long memory) then lead the context once more."""
        return self.plan(t, annotated=annotated).context

    def memory(self, t: int, annotated: Iterable[int] = (0,)) -> list[int]:
        """The frames before t kept in context for the rest of the video, whatever the window: every annotated
        frame after the first (a correction), and the first annotated one (frame 0 in the paper) with keep_first."""
        given = sorted(s for s in set(annotated) if s < t)
        return given if self.keep_first else given[1:]

    def input_hw(self, image_hw: tuple[int, int]) -> tuple[int, int] | None:
        """(H', W') a frame of ``image_hw`` is embedded at, None: as read. `input_size` if given; else with
        `input_short_side` S: the short side S and the long side floor(S * long / short / m) * m, m the
        `input_multiple` (DINO: 854x480 -> 832x480; a square frame is taken as landscape, as DINO does)."""
        if self.input_size is not None:
            return self.input_size
        if self.input_short_side is None:
            return None
        H, W = int(image_hw[0]), int(image_hw[1])
        S, m = self.input_short_side, self.input_multiple
        if H > W:
            return int((S * H / W) // m * m), S
        return S, int((S * W / H) // m * m)

    def plan(self, t: int, num_frames: int | None = None, annotated: Iterable[int] = (0,)) -> Plan:
        """The plan of target t in a video of num_frames (None: unknown, e.g. a stream).

        annotated: the frames whose labels were given (the paper: frame 0 only). The window starts again at each
        of them (the frames propagated before the latest annotation are not its context: tracking goes forward
        from every annotated frame, and frames before the first have no labels at all); every annotation after
        the first stays in context for the rest of the video (`memory`), as keep_first keeps frame 0. With
        annotated = (0,) this is the paper's policy exactly.
        num_global: the leading context frames kept by `memory` are exempt from the radius when radius_first is
        False (the kept frame 0: CRW's long memory). keep: the frames the context (and causal clips) of targets
        after t can still use."""
        before = sorted(set(int(s) for s in annotated if s < t))
        d = self.dilation
        memory = self.memory(t, annotated)
        if self.pad_first and before:
            # CRW: always N window frames, clipped at the latest annotation (copies of it), after the memory
            ctx = memory + [max(before[-1], t - k * d) for k in range(self.window, 0, -1)]
            num_global = 0 if self.radius_first else len(memory)
        else:
            window = {max(before[-1], t - k * d) for k in range(1, self.window + 1)} if before else set()
            ctx = sorted(window | set(memory))
            num_global = 0
            if not self.radius_first:
                while num_global < len(ctx) and ctx[num_global] in memory:
                    num_global += 1
        keep = set(range(max(0, t + 1 - max(self.window * self.dilation, CAUSAL_CLIP)), t + 1))
        keep |= set(self.memory(t + 1, annotated))
        last = num_frames is not None and t + 1 >= num_frames
        return Plan(ctx, num_global, frozenset() if last else frozenset(keep))

    def step(
        self, feats_ctx: torch.Tensor, labels_ctx: torch.Tensor, feat_tgt: torch.Tensor, num_global: int = 0
    ) -> torch.Tensor:
        """Labels of the target: ``K h w``.

        feats_ctx ``N D h w`` (context embeddings), labels_ctx ``N K h w`` (any K), feat_tgt ``D h w``.
        num_global: the first that many context frames ignore the radius (`Plan.num_global`).
        """
        N, D, h, w = feats_ctx.shape
        K = labels_ctx.shape[1]
        if self.normalize:
            feats_ctx, feat_tgt = F.normalize(feats_ctx, dim=1), F.normalize(feat_tgt, dim=0)
        if self.dense:
            mask = None if self.radius is None else radius_mask((h, w), N, self.radius, self.radius_shape, num_global)
            f_ref = feats_ctx.permute(1, 0, 2, 3).reshape(1, D, N * h * w)  # 1 D M
            A = masked_pointer(
                f_ref, feat_tgt.reshape(1, D, h * w), self.temperature, self.topk, mask, self.topk_ties
            )  # 1 Q M
            return copy_labels(A, labels_ctx.permute(1, 0, 2, 3).reshape(1, K, -1))[0].reshape(K, h, w)
        if self.radius is not None:
            return copy_labels_local(
                feats_ctx,
                feat_tgt,
                labels_ctx,
                self.temperature,
                self.radius,
                self.topk,
                self.radius_shape,
                num_global,
                self.tile,
                self.topk_ties,
            )
        f_ref = feats_ctx.permute(1, 0, 2, 3).reshape(1, D, N * h * w)  # 1 D M
        y = copy_labels_chunked(
            f_ref,
            feat_tgt.reshape(1, D, h * w),
            labels_ctx.permute(1, 0, 2, 3).reshape(1, K, -1),
            self.temperature,
            self.topk,
            self.chunk_size,
            self.topk_ties,
        )  # 1 K Q
        return y[0].reshape(K, h, w)


class Propagation:
    """The recursive tracker with state: one frame at a time in, that frame's label map out (`step`).

    It holds what the context of later frames needs and nothing else (`Propagator.plan`'s `keep`): the network
    input and embeddings of the window (and of every annotated frame kept by `Propagator.memory`) and their labels.
    A frame given with labels (an annotation) is output as given and joins the references; the number of label
    channels may grow on any annotation (a new object): the held labels get empty channels, which can never gain
    mass. `propagate_video` and every tracker of `vidcolor.tasks` are loops over `step`.
    """

    def __init__(self, embedder, propagator: Propagator, num_frames: int | None = None):
        """num_frames (if known) lets the last frame drop everything; None: a stream of unknown length."""
        self.propagator, self.num_frames = propagator, num_frames
        self.buffer: dict[int, torch.Tensor] = {}  # s -> C H W
        self.embeddings = Embeddings(embedder, self.buffer, propagator.embed_mode, propagator.normalize)
        # unit vectors are made once per embedding (Embeddings), so the step itself does not normalize again
        self._step = replace(propagator, normalize=False).step if propagator.normalize else propagator.step
        self.labels: dict[int, torch.Tensor] = {}  # s -> K h w (held ones)
        self.annotated: list[int] = []  # frames given labels
        self.num_labels = 0  # K so far
        self.t = -1  # the last frame stepped

    @torch.no_grad()
    def step(self, x: torch.Tensor, labels: torch.Tensor | None = None) -> torch.Tensor | None:
        """Frame t+1's network input ``C H W`` (`vidcolor.inference`) in; its labels ``K h w`` out: the given
        `labels` ``K' h w`` (on the embedder's feature grid, `labels_to_grid`) when it is annotated, else the
        propagated ones; None before the first annotation (nothing to propagate yet)."""
        t = self.t = self.t + 1
        self.buffer[t] = x
        if labels is not None:
            self.annotated.append(t)
            out = self._widen((labels if labels.is_floating_point() else labels.float()).cpu())  # float64 kept
        elif not self.annotated:
            out = None
        else:
            plan = self.propagator.plan(t, self.num_frames, self.annotated)
            feats_ctx, feat_tgt = self.embeddings.for_target(plan.context, t)  # N D h w, D h w
            grid = tuple(self.labels[plan.context[0]].shape[-2:])
            if tuple(feat_tgt.shape[-2:]) != grid:
                raise InputError(
                    f"labels grid {grid} != embedding grid {tuple(feat_tgt.shape[-2:])}: pass labels "
                    "through labels_to_grid(labels, grid)"
                )
            labels_ctx = torch.stack([self.labels[s] for s in plan.context]).to(feats_ctx.device)  # N K h w
            out = self._step(feats_ctx, labels_ctx, feat_tgt, plan.num_global).cpu()  # K h w
        if out is not None:
            self.labels[t] = out
        keep = self.propagator.plan(t, self.num_frames, self.annotated).keep
        self.embeddings.keep_only(keep)
        for s in [s for s in self.labels if s not in keep]:
            del self.labels[s]
        return out

    def _widen(self, labels: torch.Tensor) -> torch.Tensor:
        """Give the held labels and `labels` the same number of channels (the larger; new ones empty)."""
        K = max(self.num_labels, labels.shape[0])
        if self.num_labels < K:
            for s, held in self.labels.items():
                self.labels[s] = F.pad(held, (0, 0, 0, 0, 0, K - held.shape[0]))
            self.num_labels = K
        return F.pad(labels, (0, 0, 0, 0, 0, K - labels.shape[0])) if labels.shape[0] < K else labels


@torch.no_grad()
def propagate_video(
    embedder,
    x: torch.Tensor | Iterable[torch.Tensor],
    labels0: torch.Tensor,
    propagator: Propagator,
    progress: bool = False,
    num_frames: int | None = None,
) -> Iterator[torch.Tensor]:
    """Yield one label map ``K h w`` per frame of the network input x ``T C H W`` (`vidcolor.inference`);
    frame 0 = labels0.

    x may also be an iterable of ``C H W`` frames (streaming): frame t is taken from it when target t comes and
    dropped when no later target needs it, so memory is bounded by the context, not by the video's length
    (num_frames, if known, only sizes the progress bar). The labels are the same as for the stacked tensor.
    labels0 ``K h w`` lies on the embedder's feature grid (`labels_to_grid`). Predictions are fed back as the
    context of later frames (recursive, Section 3.3): a loop over `Propagation.step`. With the propagator's
    `normalize`, each embedding is made a unit vector once, as it is made (`Embeddings`).
    """
    from tqdm.auto import tqdm

    T = x.shape[0] if isinstance(x, torch.Tensor) else num_frames
    state = Propagation(embedder, propagator, T)
    bar = None
    for t, frame in enumerate(x):  # each C H W
        labels = state.step(frame, labels0 if t == 0 else None)  # K h w
        if t == 0:
            bar = tqdm(desc="propagate", disable=not progress, initial=1, total=T)
        else:
            bar.update()
        yield labels
    if bar is not None:
        bar.close()


# ---------------------------------------------------------------------------------------------------------------
# Resolution: the one place labels change resolution
# ---------------------------------------------------------------------------------------------------------------

LABELS_DOWN = ("area", "nearest")
LABELS_UP = ("image", "stride")
BACKWARD = ("none", "distance", "confidence")  # how frames before a later annotation merge the two directions


def cell_strides_yx(image_hw: tuple[int, int], grid_hw: tuple[int, int]) -> tuple[int | None, int | None]:
    """Per axis (sy, sx): the integer stride s with ceil(n / s) == g (n px on g cells), or None on an axis that has
    none (the sizes are then related by the plain scale n / g)."""
    out = []
    for n, g in zip(image_hw, grid_hw):
        s = math.ceil(n / g)
        out.append(s if math.ceil(n / s) == g else None)
    return out[0], out[1]


def labels_to_grid(labels: torch.Tensor, grid_hw: tuple[int, int], mode: str = "area") -> torch.Tensor:
    """Area down-sampling ``K H W -> K h w``: each cell is the mean of its stride x stride pixel block.

    The image is padded at the bottom/right by edge replication up to grid*stride (the network's ceil rounding);
    when the sizes are not related by an integer stride, plain area interpolation. mode="nearest": each cell takes
    the pixel `nearest_resize` picks (DINO's first mask, PIL's nearest resize to the grid).
    """
    labels = labels.float()
    if mode == "nearest":
        return nearest_resize(labels, grid_hw)
    s = cell_strides_yx(tuple(labels.shape[-2:]), tuple(grid_hw))
    if None in s:
        return F.interpolate(labels[None], size=tuple(grid_hw), mode="area")[0]
    H, W = labels.shape[-2:]
    padded = F.pad(labels[None], (0, grid_hw[1] * s[1] - W, 0, grid_hw[0] * s[0] - H), mode="replicate")
    return F.avg_pool2d(padded, kernel_size=s, stride=s)[0]


def grid_to_image(probs: torch.Tensor, image_hw: tuple[int, int]) -> torch.Tensor:
    """Bilinear up-sampling ``K h w -> K H W`` (exactly the image size), the inverse geometry of `labels_to_grid`."""
    s = cell_strides_yx(tuple(image_hw), tuple(probs.shape[-2:]))
    if None in s:
        return F.interpolate(probs[None].float(), size=tuple(image_hw), mode="bilinear", align_corners=False)[0]
    h, w = probs.shape[-2:]
    up = F.interpolate(probs[None].float(), size=(h * s[0], w * s[1]), mode="bilinear", align_corners=False)[0]
    return up[:, : image_hw[0], : image_hw[1]]


def upsample_by_stride(probs: torch.Tensor, stride: int) -> torch.Tensor:
    """Bilinear up-sampling ``K h w -> K h*s w*s`` by the feature stride s (align_corners=False: DINO's
    ``F.interpolate(scale_factor=s)``, the same pixel centres as `grid_to_image`), not cropped to any image."""
    h, w = probs.shape[-2:]
    probs = probs if probs.is_floating_point() else probs.float()  # float64 stays float64
    return F.interpolate(probs[None], size=(h * stride, w * stride), mode="bilinear", align_corners=False)[0]


@functools.lru_cache(maxsize=64)
def nearest_index(n_in: int, n_out: int) -> torch.Tensor:
    """The source index of each of n_out samples when n_in are resized by nearest neighbour: the pixel whose area
    holds the output pixel's centre, (i + 0.5) * n_in / n_out truncated, computed as PIL's ``Image.resize(NEAREST)``
    does (its ImagingScaleAffine: a double started at scale / 2 and stepped by the scale, so where the centre falls
    exactly on a pixel border the rounding of the running sum decides, as there)."""
    scale, pos, out = n_in / n_out, 0.5 * (n_in / n_out), []
    for _ in range(n_out):
        out.append(min(n_in - 1, int(pos)))
        pos += scale
    return torch.tensor(out, dtype=torch.long)


def nearest_resize(maps: torch.Tensor, size_hw: tuple[int, int]) -> torch.Tensor:
    """Nearest-neighbour resize of the last two axes ``... H W -> ... H' W'`` (any dtype: label maps or object ids),
    PIL's ``Image.resize(size, NEAREST)`` (`nearest_index`)."""
    H, W = maps.shape[-2:]
    if tuple(size_hw) == (H, W):
        return maps
    rows, cols = nearest_index(H, int(size_hw[0])), nearest_index(W, int(size_hw[1]))
    return maps.index_select(-2, rows).index_select(-1, cols)


def first_argmax(scores: torch.Tensor) -> torch.Tensor:
    """``K H W`` -> ``long H W``: the same as ``scores.argmax(0)`` (the first maximal channel wins), a running
    maximum over the K channels: on CPU an order of magnitude faster for a few channels over many pixels."""
    best, idx = scores[0].clone(), torch.zeros(scores.shape[1:], dtype=torch.long)
    for k in range(1, scores.shape[0]):
        better = scores[k] > best  # H W
        best = torch.where(better, scores[k], best)
        idx.masked_fill_(better, k)
    return idx
