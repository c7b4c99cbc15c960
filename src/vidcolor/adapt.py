"""Test-time adaptation: a copy of the embedder trained on the video it is about to track, then handed to the tracker.

The video being tracked is unlabelled video, and the protocol also gives its first frame's labels. Two signals, each
built from training terms the project already has, on data of that video only:

  * ``colorize``: the paper's objective (Eq. 3, `vidcolor.model.loss.ColorizationLoss`, temperature 1) on clips of
    the video's own frames: `clip_len` frames `clip_stride` frames apart (4 at DAVIS's 24 fps: the 6 fps of
    training), the first clip_len - 1 the references, the last the target; `clips_per_step` clips a step, drawn
    from the first `max_frames` frames. The color bins are the loaded model's (k-means bins of those frames when it
    has none: random weights, modules). The gray input only: a net fed color would see the answer.
  * ``first_mask``: frame 0 and a copy of it moved by a known (dy, dx) of whole feature cells (|dy|, |dx| <=
    `shift_cells`) with its lightness changed (contrast and brightness within `jitter`): the pointer from the moved
    copy to frame 0, at the tracker's temperature (and its unit vectors when it normalizes), carries frame 0's labels
    (the mask's, or the keypoints' maps); the loss is their cross-entropy against the labels the moved copy has
    there, plus `match_weight` x the pointer's cross-entropy at the known match (`first_mask_pair` builds the
    pair; its matches are exact).
  * ``both``: each step one colorize batch and one first-mask batch, losses added (the latter x `mask_weight`).

What adapts (`params`): ``all`` layers, the ``head`` only (a clip-wise net), or the normalization layers' affine
weights only (``norm``). BatchNorm statistics never change (the copy runs in eval mode). Adam at `lr`, `steps`
steps at most; `time_limit_sec` stops earlier and tracking goes on with what was learned. `seed` fixes every draw:
the same seed gives the same weights and so the same masks. The loaded embedder is never changed: each video starts
from the loaded weights (`adapt_embedder` returns a new module).

Frames are fed as the tracker feeds them (`vidcolor.inference.propagator_input`: the propagator's input size),
so the copy learns on the grid it tracks on.
"""

# Function-local imports: tqdm only when a progress bar is shown.

from __future__ import annotations

import copy
import dataclasses
import itertools
import logging
import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from vidcolor.data.bins import fit_colors_from_frames
from vidcolor.data.color import rgb_to_lab
from vidcolor.errors import InputError
from vidcolor.inference import device_of, input_kind, is_clipwise, propagator_input, stride
from vidcolor.model.loss import ColorizationLoss
from vidcolor.propagate import labels_to_grid

log = logging.getLogger(__name__)

KINDS = ("none", "colorize", "first_mask", "both")
PARAMS = ("all", "head", "norm")
NORM_LAYERS = (
    torch.nn.modules.batchnorm._BatchNorm,
    torch.nn.GroupNorm,
    torch.nn.LayerNorm,
    torch.nn.modules.instancenorm._InstanceNorm,
)


@dataclass(frozen=True)
class Adaptation:
    """How a copy of the embedder is trained on each video before tracking it (module docstring); kind "none":
    not at all (the tracker then runs the loaded embedder itself, as before)."""

    kind: str = "none"
    steps: int = 100
    lr: float = 1e-4
    params: str = "all"
    clip_len: int = 4
    clip_stride: int = 4
    clips_per_step: int = 2
    max_frames: int = 100
    radius: int | None = 6
    shift_cells: int = 4
    jitter: float = 0.1
    match_weight: float = 1.0
    mask_weight: float = 1.0
    seed: int = 0
    time_limit_sec: float | None = None

    def __post_init__(self):
        def bad(key: str, allowed: str):
            raise InputError(f"adapt.{key}={getattr(self, key)!r}: {allowed}")

        if self.kind not in KINDS:
            bad("kind", f"choose one of {', '.join(KINDS)}")
        if self.params not in PARAMS:
            bad("params", f"choose one of {', '.join(PARAMS)}")
        for key, low in (
            ("steps", 0),
            ("clip_len", 2),
            ("clip_stride", 1),
            ("clips_per_step", 1),
            ("max_frames", 1),
            ("shift_cells", 1),
            ("seed", 0),
        ):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < low:
                bad(key, f"must be a whole number >= {low}")
            object.__setattr__(self, key, int(value))
        for key in ("lr", "jitter", "match_weight", "mask_weight"):
            value = getattr(self, key)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0
                or (key == "lr" and value == 0)
            ):
                bad(key, "must be a finite number " + ("> 0" if key == "lr" else ">= 0"))
            object.__setattr__(self, key, float(value))
        if self.radius is not None:
            if isinstance(self.radius, bool) or not isinstance(self.radius, (int, np.integer)) or self.radius < 0:
                bad("radius", "must be null (the full softmax) or a whole number of cells >= 0")
            object.__setattr__(self, "radius", int(self.radius))
        if self.time_limit_sec is not None:
            limit = self.time_limit_sec
            if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit >= 0:
                bad("time_limit_sec", "must be null (no limit) or seconds >= 0")
            object.__setattr__(self, "time_limit_sec", float(limit))

    @property
    def active(self) -> bool:
        """True when a video is adapted to before tracking (kind not none and at least one step)."""
        return self.kind != "none" and self.steps > 0

    @property
    def uses_frames(self) -> bool:
        """True when the adaptation reads frames beyond the first (colorize, both)."""
        return self.active and self.kind in ("colorize", "both")

    def describe(self) -> str:
        if not self.active:
            return "none"
        return f"{self.kind} ({self.steps} steps, lr {self.lr:g}, {self.params})"


NONE = Adaptation()


def as_adaptation(value: Adaptation | Mapping[str, Any] | str | None, base: Adaptation = NONE) -> Adaptation:
    """An `Adaptation` from what a caller gives: None -> `base`; a kind name ("colorize", ...) -> `base` with that
    kind; a mapping of fields (``{"kind": "colorize", "steps": 50}``; unknown ones refused, naming the known) ->
    `base` with them changed; an Adaptation -> itself."""
    if value is None:
        return base
    if isinstance(value, Adaptation):
        return value
    if isinstance(value, str):
        return dataclasses.replace(base, kind=value)
    if isinstance(value, Mapping):
        known = {f.name for f in dataclasses.fields(Adaptation)}
        unknown = sorted(str(k) for k in value if k not in known)
        if unknown:
            raise InputError(f"adapt fields {unknown} are not known; choose among {', '.join(sorted(known))}")
        return dataclasses.replace(base, **{str(k): v for k, v in value.items()})
    raise InputError(f"adapt={value!r}: give a kind ({', '.join(KINDS)}), a mapping of fields or an Adaptation")


@dataclass
class Adapted:
    """What one adaptation did: the trained copy, the steps it took, its seconds, the loss of each step, and
    whether the time limit stopped it."""

    embedder: Any
    steps: int
    seconds: float
    losses: list[float]
    stopped_by_limit: bool = False
    reused: bool = False  # the copy of an earlier call with the same inputs (`adapt_embedder`)


# ---------------------------------------------------------------------------------------------------------------
# The two signals
# ---------------------------------------------------------------------------------------------------------------


def embed_clips(net, x: torch.Tensor) -> torch.Tensor:
    """``x B T C H W`` -> ``B T D h w`` with gradients: a clip-wise net's backbone then head over each clip, a 2D
    embedder frame by frame (the tracker's own forms, `vidcolor.inference`)."""
    b, t = x.shape[:2]
    if is_clipwise(net):
        feats = net.backbone(x.flatten(0, 1))  # B*T C h w
        return net.head(feats.unflatten(0, (b, t)))  # B T D h w
    return net.embed_frames(x.flatten(0, 1)).unflatten(0, (b, t))  # B T D h w


def clip_starts(num_frames: int, clip_len: int, clip_stride: int) -> tuple[int, int]:
    """(number of possible clip starts, the stride used): the stride shrinks to fit a short video (at least 1);
    (0, 1) when the video has fewer than clip_len frames."""
    if num_frames < clip_len:
        return 0, 1
    used = max(1, min(clip_stride, (num_frames - 1) // (clip_len - 1)))
    return num_frames - (clip_len - 1) * used, used


def first_mask_pair(x0: torch.Tensor, labels0: torch.Tensor, dy: int, dx: int, margin: int, cell_px: int):
    """A reference and a target made from ONE frame, with exact matches.

    x0 ``C H W`` network input, labels0 ``K h w`` its labels on the grid (h = ceil(H / cell_px)), (dy, dx) the
    shift in cells, |dy|, |dx| <= margin. With h', w' the whole cells of the frame (H // cell_px, W // cell_px)
    less 2 x margin, the reference is the crop of cells [margin, margin + h') x [margin, margin + w'); the target
    the same crop moved by (dy, dx) cells. Returns (ref ``C H' W'``, tgt ``C H' W'``,
    labels of the reference ``K h' w'``, labels of the target ``K h' w'``, match ``long h'*w'``: the reference
    position (row-major) showing the target cell's content, -1 where it lies outside the reference crop).
    """
    s = cell_px
    h, w = x0.shape[-2] // s, x0.shape[-1] // s  # whole cells only: a partial last cell is left out
    hh, ww = h - 2 * margin, w - 2 * margin
    if hh < 1 or ww < 1:
        raise InputError(f"adapt.shift_cells={margin}: the frame's grid {h}x{w} is too small for it")
    ref = x0[:, margin * s : (margin + hh) * s, margin * s : (margin + ww) * s]
    tgt = x0[:, (margin + dy) * s : (margin + dy + hh) * s, (margin + dx) * s : (margin + dx + ww) * s]
    ref_labels = labels0[:, margin : margin + hh, margin : margin + ww]
    tgt_labels = labels0[:, margin + dy : margin + dy + hh, margin + dx : margin + dx + ww]
    yy, xx = torch.meshgrid(torch.arange(hh) + dy, torch.arange(ww) + dx, indexing="ij")  # h' w' in the ref crop
    inside = (yy >= 0) & (yy < hh) & (xx >= 0) & (xx < ww)
    match = torch.where(inside, yy * ww + xx, torch.full_like(yy, -1)).reshape(-1)
    return ref, tgt, ref_labels, tgt_labels, match


def _jitter(x: torch.Tensor, strength: float, gen: torch.Generator) -> torch.Tensor:
    """Contrast x e^U(-s, s) about the mean and brightness + U(-s, s) / 2 (a quarter of the L range at s = 1) of a
    network input ``C H W``: the moved copy is not pixel-identical to the frame it is matched to."""
    if strength <= 0:
        return x
    c = math.exp(float(torch.empty(1).uniform_(-strength, strength, generator=gen)))
    b = float(torch.empty(1).uniform_(-strength, strength, generator=gen)) / 2
    mean = x.mean()
    return (x - mean) * c + mean + b


def first_mask_loss(
    net,
    x0: torch.Tensor,
    labels0: torch.Tensor,
    cfg: Adaptation,
    temperature: float,
    normalize: bool,
    gen: torch.Generator,
) -> torch.Tensor:
    """The first-mask signal of one step: `clips_per_step` pairs of `first_mask_pair` with random shifts."""
    s, m = stride(net), cfg.shift_cells
    losses = []
    for _ in range(cfg.clips_per_step):
        dy, dx = (int(v) for v in torch.randint(-m, m + 1, (2,), generator=gen))
        ref, tgt, ref_l, tgt_l, match = first_mask_pair(x0, labels0, dy, dx, m, s)
        tgt = _jitter(tgt, cfg.jitter, gen)
        if is_clipwise(net):  # as the tracker sees a context: references, then the target, in one clip
            emb = embed_clips(net, torch.stack([ref] * (cfg.clip_len - 1) + [tgt])[None])[0, -2:]  # 2 D h' w'
        else:
            emb = embed_clips(net, torch.stack([ref, tgt])[:, None])[:, 0]  # 2 D h' w'
        if normalize:
            emb = F.normalize(emb, dim=1)
        d = emb.shape[1]
        f_ref, f_tgt = emb[0].reshape(d, -1), emb[1].reshape(d, -1)  # D M, D Q
        logits = (f_tgt.t() @ f_ref).float() / temperature  # Q M
        log_a = logits.log_softmax(dim=-1)  # Q M
        k = ref_l.shape[0]
        y = log_a.exp() @ ref_l.reshape(k, -1).t().to(log_a)  # Q K
        truth = tgt_l.reshape(k, -1).t().to(y)  # Q K
        loss = -(truth * y.clamp_min(1e-8).log()).sum(-1).mean()
        known = match >= 0
        if cfg.match_weight > 0 and bool(known.any()):
            loss = loss + cfg.match_weight * F.nll_loss(log_a[known], match[known].to(log_a.device))
        losses.append(loss)
    return torch.stack(losses).mean()


class _Clips:
    """The colorize signal's data: the first `max_frames` frames as network input ``T C H W`` and their Lab ab on
    the grid ``T 2 h w``, and the loss on the loaded model's (or fitted) bins."""

    def __init__(self, net, frames: np.ndarray, propagator, centroids, cfg: Adaptation):
        if input_kind(net) != "gray":
            raise InputError(
                f"adapt={cfg.kind} colorizes gray frames, but this embedder is fed "
                f"{input_kind(net)} (it would see the colors it predicts): use adapt=first_mask"
            )
        self.x, grid_hw = propagator_input(net, frames, propagator)  # T 1 H' W'
        resized = _resized(frames, tuple(self.x.shape[-2:]))  # T H' W' 3
        ab = torch.from_numpy(rgb_to_lab(resized)[..., 1:]).permute(0, 3, 1, 2)  # T 2 H' W'
        self.ab = torch.stack([labels_to_grid(a, grid_hw) for a in ab])  # T 2 h w
        if centroids is None:
            centroids = fit_colors_from_frames([frames], k=16, seed=cfg.seed)
        self.loss = ColorizationLoss(torch.as_tensor(centroids, dtype=torch.float32), cfg.clip_len - 1, 1.0, cfg.radius)
        self.num_starts, self.stride = clip_starts(len(frames), cfg.clip_len, cfg.clip_stride)
        self.cfg = cfg

    def __call__(self, net, gen: torch.Generator) -> torch.Tensor:
        cfg, device = self.cfg, device_of(net)
        starts = torch.randint(0, self.num_starts, (cfg.clips_per_step,), generator=gen)
        idx = starts[:, None] + self.stride * torch.arange(cfg.clip_len)[None]  # B L
        emb = embed_clips(net, self.x[idx].to(device))  # B L D h w
        return self.loss.to(device)(emb.float(), self.ab[idx].to(device)).loss


def _resized(frames: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """Frames ``uint8 T H W 3`` at ``size_hw`` as `vidcolor.inference.network_input` resizes them (area)."""
    if tuple(frames.shape[1:3]) == tuple(size_hw):
        return frames
    return np.stack([cv2.resize(f, (size_hw[1], size_hw[0]), interpolation=cv2.INTER_AREA) for f in frames])


# ---------------------------------------------------------------------------------------------------------------
# The step before tracking
# ---------------------------------------------------------------------------------------------------------------


def trainable(net, params: str) -> list[torch.nn.Parameter]:
    """The parameters of `net` that adapt: all, the head's (a clip-wise net) or the normalization layers'."""
    if params == "all":
        chosen = list(net.parameters())
    elif params == "head":
        if not is_clipwise(net):
            raise InputError("adapt.params=head needs a clip-wise net (backbone + head); use all or norm")
        chosen = list(net.head.parameters())
    else:
        chosen = [p for mod in net.modules() if isinstance(mod, NORM_LAYERS) for p in mod.parameters(recurse=False)]
    if not chosen:
        raise InputError(
            f"adapt.params={params}: {type(net).__name__} has no such trainable parameters (an exported "
            "program cannot be adapted; use a checkpoint or embedder=module)"
        )
    return chosen


def adapt_embedder(
    embedder,
    cfg: Adaptation,
    frame0: np.ndarray,
    labels0: torch.Tensor | None,
    propagator,
    centroids=None,
    frames: Iterable[np.ndarray] | None = None,
    progress: bool = False,
) -> Adapted:
    """Train a copy of `embedder` on one video (module docstring) and return it (eval mode, no gradients).

    frame0 ``uint8 H W 3`` the first frame; labels0 ``K h w`` its labels on the tracker's grid (first_mask, both;
    None: that signal is left out); frames: the video's frames ``uint8 H W 3`` from the first (colorize, both; the
    first `cfg.max_frames` are read); propagator: the tracker's (its input_size, temperature, normalize);
    centroids ``K 2`` the loaded model's color bins or None.

    The last first-mask adaptation is kept (one copy of the net): a call with an embedder of the same class and
    weights (e.g. the same model file loaded again, as each app job does), the same settings,
    propagator, first frame and labels (e.g. `Model.track` then `Model.track_to` of one video) gets that copy
    back (`Adapted.reused`), which is what training again would give (the same seed, the same draws). Not for
    colorize / both (their frames are not compared) nor under a time limit.
    """
    from tqdm.auto import tqdm

    key = _reuse_key(embedder, cfg, frame0, labels0, propagator)
    if key is not None and _LAST and _LAST[0] == key:
        kept = _LAST[1]
        log.info("adapt: the same first frame, mask and settings as the last call: its adapted copy is reused")
        return dataclasses.replace(kept, reused=True)
    start = time.perf_counter()
    net = copy.deepcopy(embedder)
    net.eval()  # BatchNorm statistics stay as loaded
    for p in net.parameters():
        p.requires_grad_(False)
    params = trainable(net, cfg.params)
    for p in params:
        p.requires_grad_(True)
    gen = torch.Generator().manual_seed(cfg.seed)
    color = mask = None
    if cfg.kind in ("colorize", "both"):
        read = [np.asarray(f) for f in _first(frames if frames is not None else [frame0], cfg.max_frames)]
        if len(read) >= cfg.clip_len:
            color = _Clips(net, np.stack(read), propagator, centroids, cfg)
        else:
            log.warning("adapt: %d frames are fewer than a clip of %d: no colorization steps", len(read), cfg.clip_len)
    if cfg.kind in ("first_mask", "both") and labels0 is not None:
        x0 = propagator_input(net, frame0[None], propagator)[0][0].to(device_of(net))  # C H' W'
        mask = (x0, labels0.to(device_of(net)).float())
    optimizer = torch.optim.Adam(params, lr=cfg.lr)
    losses: list[float] = []
    stopped = False
    steps = range(cfg.steps) if (color or mask) else range(0)
    for step in tqdm(steps, desc="adapting", total=cfg.steps, leave=False, disable=not progress):
        if cfg.time_limit_sec is not None and time.perf_counter() - start >= cfg.time_limit_sec:
            stopped = True
            log.info(
                "adapt: time limit %.1f s reached after %d of %d steps; tracking goes on",
                cfg.time_limit_sec,
                step,
                cfg.steps,
            )
            break
        with torch.enable_grad():
            loss = torch.zeros((), device=device_of(net))
            if color is not None:
                loss = loss + color(net, gen)
            if mask is not None:
                loss = loss + (cfg.mask_weight if color is not None else 1.0) * first_mask_loss(
                    net, mask[0], mask[1], cfg, propagator.temperature, propagator.normalize, gen
                )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
        losses.append(float(loss.detach()))
    for p in net.parameters():
        p.requires_grad_(False)
    adapted = Adapted(net, len(losses), time.perf_counter() - start, losses, stopped)
    _LAST[:] = [key, adapted] if key is not None else []
    return adapted


_LAST: list = []  # [key, Adapted] of the last first-mask adaptation (`adapt_embedder`), or empty


def _reuse_key(embedder, cfg: Adaptation, frame0: np.ndarray, labels0: torch.Tensor | None, propagator):
    """What a first-mask adaptation depends on, hashed (None: not kept: other kinds, a time limit, no labels)."""
    import hashlib

    if cfg.kind != "first_mask" or cfg.time_limit_sec is not None or labels0 is None:
        return None
    digest = hashlib.sha256()
    for name, value in itertools.chain(embedder.state_dict().items(), (("labels0", labels0),)):
        digest.update(name.encode())
        if isinstance(value, torch.Tensor):
            value = value.detach().cpu().contiguous()
            digest.update(str((value.dtype, tuple(value.shape))).encode())
            digest.update(value.reshape(-1).view(torch.uint8).numpy().tobytes() if value.numel() else b"")
    digest.update(np.ascontiguousarray(frame0).tobytes())
    return type(embedder).__qualname__, digest.hexdigest(), cfg, repr(propagator), str(device_of(embedder))


def adapt_stream(
    embedder,
    cfg: Adaptation,
    frame0: np.ndarray,
    rest: Iterator[np.ndarray],
    labels0: torch.Tensor | None,
    propagator,
    centroids=None,
    reread: Callable[[], Iterable] | None = None,
    progress: bool = False,
) -> tuple[Any, Iterator[np.ndarray], Adapted | None]:
    """The adaptation step of a streaming tracker: (the embedder to track with, the frames after frame 0 still to
    come, what adaptation did or None when it is off). The colorize signal reads the first `cfg.max_frames`
    frames: from `reread()` (a fresh iterator over the video from its first frame: a file read twice, nothing
    held) when given, else from `rest` itself, whose frames read ahead are then held and handed back in order
    (memory: at most max_frames frames)."""
    if not cfg.active:
        return embedder, rest, None
    frames: Iterable[np.ndarray] = [frame0]
    if cfg.uses_frames:
        if reread is not None:
            frames = reread()
        else:
            ahead = _first(rest, cfg.max_frames - 1)
            rest = itertools.chain(ahead, rest)
            frames = [frame0, *ahead]
    adapted = adapt_embedder(embedder, cfg, frame0, labels0, propagator, centroids, frames, progress)
    log.info("adapt: %s, %d steps in %.1f s", cfg.describe(), adapted.steps, adapted.seconds)
    return adapted.embedder, rest, adapted


def _first(frames: Iterable[np.ndarray], n: int) -> list[np.ndarray]:
    out = []
    for frame in frames:
        out.append(frame)
        if len(out) >= n:
            break
    return out


__all__: Sequence[str] = ("Adaptation", "Adapted", "adapt_embedder", "adapt_stream", "as_adaptation", "first_mask_pair")
