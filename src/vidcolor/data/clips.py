"""Kinetics-style clips: the video index (probed once, cached on disk) and 4-frame 6 fps sampling by timestamps.

Layout: ``<root>/<split>/<class>/<video>``, a video being a file (mp4/avi/mkv/webm/mov) or a folder of frames.
A clip is ``num_frames`` frames at ``fps`` (paper: 4 frames at 6 fps, Sec. 3.4) from a random start time; the
times are turned into frames by the container's own timestamps (io.video.read_frames_at), so a 24 fps and a
30 fps video give clips spanning the same 0.5 s.
"""

# Function-local imports: OpenCV only for the flow teacher.

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import random
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

import cv2
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from vidcolor.data.color import ab_at_resolution, lab_to_input, lightness_to_input, rgb_to_lab, rgb_to_lab_tensor
from vidcolor.data.flow_teacher import FlowTeacher, input_to_uint8
from vidcolor.data.layered import layered_clip, load_photos, read_photo
from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path
from vidcolor.io.video import DEFAULT_FOLDER_FPS, VIDEO_EXTS, VideoInfo, list_frames, probe, read_frames_at

INDEX_VERSION = 1


class SkippedVideoWarning(UserWarning):
    """A video left out of the index (corrupt, empty or shorter than a clip), or one that failed to decode."""


# ---------------------------------------------------------------------------------------------------- index


def find_videos(split_dir: str | os.PathLike) -> list[Path]:
    """Videos under ``<split_dir>/<class>/``, sorted: files with a video extension and folders holding frames."""
    split_dir = Path(split_dir)
    if not split_dir.is_dir():
        raise InputError(f"{split_dir}: no such split folder; expected <root>/<split>/<class>/<video>")
    found = []
    for class_dir in sorted(p for p in split_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for entry in sorted(class_dir.iterdir()):
            if entry.name.startswith("."):
                continue
            if entry.is_file() and entry.suffix.lower() in VIDEO_EXTS:
                found.append(entry)
            elif entry.is_dir() and list_frames(entry):
                found.append(entry)
    return found


def default_cache_path(root: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> Path:
    """``<cache_dir>/index-<hash>.json`` if given, else ``<root>/.vidcolor_index.json`` when the root is writable,
    else ``$XDG_CACHE_HOME/vidcolor/index-<hash of root>.json`` (``~/.cache`` by default)."""
    root = Path(root).resolve()
    name = f"index-{hashlib.sha1(str(root).encode()).hexdigest()[:12]}.json"
    if cache_dir is not None:
        return Path(cache_dir) / name
    if os.access(root, os.W_OK):
        return root / ".vidcolor_index.json"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vidcolor" / name


def _stat_key(path: Path, folder_fps: float) -> dict:
    """What invalidates a cached probe: modification time and size (for a frame folder: its frame count and fps)."""
    st = path.stat()
    if path.is_dir():
        return {"mtime_ns": st.st_mtime_ns, "size": len(list_frames(path)), "folder_fps": folder_fps}
    return {"mtime_ns": st.st_mtime_ns, "size": st.st_size}


def _load_cache(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
        if data.get("version") == INDEX_VERSION and isinstance(data.get("entries"), dict):
            return data["entries"]
    except (OSError, ValueError, AttributeError):
        pass  # a missing or unreadable cache is rebuilt, never an error
    return {}


@dataclass
class VideoIndex:
    """The usable videos of one split and the ones left out (path, reason)."""

    videos: list[VideoInfo]
    skipped: list[tuple[str, str]] = field(default_factory=list)
    cache_path: Path | None = None

    @property
    def num_skipped(self) -> int:
        return len(self.skipped)


def build_index(split_dir: str | os.PathLike, min_span_sec: float = 0.0, folder_fps: float = DEFAULT_FOLDER_FPS,
                cache_path: str | os.PathLike | None = None) -> VideoIndex:
    """Probe every video of a split once (cached by path + mtime + size) and keep those long enough for a clip.

    A video is usable when its last frame lies at least ``min_span_sec`` after its first. Each left-out video
    gives ONE SkippedVideoWarning naming it. ``cache_path=None`` uses `default_cache_path` of the split's root.
    """
    split_dir = Path(split_dir).resolve()
    cache_path = Path(cache_path) if cache_path is not None else default_cache_path(split_dir.parent)
    cache = _load_cache(cache_path)
    changed = False
    videos, skipped = [], []
    for path in find_videos(split_dir):
        key = _stat_key(path, folder_fps)
        entry = cache.get(str(path))
        if entry is None or entry.get("key") != key:
            try:
                entry = {"key": key, "info": probe(path, folder_fps).to_dict(), "error": None}
            except InputError as err:
                entry = {"key": key, "info": None, "error": str(err)}
            cache[str(path)] = entry
            changed = True
        if entry["info"] is None:
            reason = entry["error"]
        else:
            info = VideoInfo(**entry["info"])
            if info.last_frame_sec + 1e-6 >= min_span_sec:
                videos.append(info)
                continue
            reason = (f"{path}: too short for a clip ({info.num_frames} frames at {info.fps:g} fps span "
                      f"{info.last_frame_sec:.3f} s < {min_span_sec:.3f} s)")
        skipped.append((str(path), reason))
        warnings.warn(f"skipping video {reason}", SkippedVideoWarning, stacklevel=2)
    if changed:
        try:
            with atomic_path(cache_path) as tmp:
                tmp.write_text(json.dumps({"version": INDEX_VERSION, "entries": cache}, indent=0))
        except OSError as err:  # a read-only cache place only costs a re-probe next time
            warnings.warn(f"{cache_path}: cannot write the video index cache ({err})", RuntimeWarning, stacklevel=2)
    return VideoIndex(videos, skipped, cache_path)


# ------------------------------------------------------------------------------------------------- sampling


def clip_span_sec(num_frames: int, fps: float) -> float:
    """Time from the first to the last frame of a clip: (num_frames - 1) / fps (0.5 s for 4 frames at 6 fps)."""
    return (num_frames - 1) / fps


def clip_times(start_sec: float, num_frames: int, fps: float) -> list[float]:
    """Wanted frame times of a clip: start + i / fps, i = 0 .. num_frames-1 (seconds from the video's first frame)."""
    return [start_sec + i / fps for i in range(num_frames)]


def sample_clip_times(info: VideoInfo, num_frames: int, fps: float, rng: np.random.Generator) -> list[float]:
    """A clip at a start time uniform over all starts that keep the whole clip inside the video."""
    latest_start = max(info.last_frame_sec - clip_span_sec(num_frames, fps), 0.0)
    return clip_times(float(rng.uniform(0.0, latest_start)), num_frames, fps)


def _resize(frame: np.ndarray, size: int) -> np.ndarray:
    # area averaging when shrinking (no aliasing), bilinear when enlarging small clips (176x144 -> 256)
    interp = cv2.INTER_AREA if frame.shape[0] >= size and frame.shape[1] >= size else cv2.INTER_LINEAR
    return cv2.resize(frame, (size, size), interpolation=interp)


Box = tuple[int, int, int, int]  # x0, y0, width, height in pixels of the frame as read


def random_crop_box(h: int, w: int, rng: np.random.Generator, min_area: float = 0.4,
                    max_aspect: float = 4 / 3, side: int | None = None) -> Box:
    """A random box covering min_area..1 of an h x w frame, aspect (width / height) within 1/max_aspect..max_aspect.
    side: a square box of side x side pixels instead (capped at the frame), at a random place."""
    if side is not None:
        cw, ch = min(int(side), w), min(int(side), h)
        return int(rng.integers(0, w - cw + 1)), int(rng.integers(0, h - ch + 1)), cw, ch
    area = rng.uniform(min_area, 1.0) * h * w
    aspect = np.exp(rng.uniform(-np.log(max_aspect), np.log(max_aspect)))  # width / height
    cw = int(round(min(np.sqrt(area * aspect), w)))
    ch = int(round(min(np.sqrt(area / aspect), h)))
    x0, y0 = int(rng.integers(0, w - cw + 1)), int(rng.integers(0, h - ch + 1))
    return x0, y0, cw, ch


def moved_box(box: Box, h: int, w: int, shift_xy_px: tuple[float, float] = (0.0, 0.0), scale: float = 1.0) -> Box:
    """`box` with its centre moved by ``(dx, dy)`` pixels and its sides multiplied by `scale` (capped at the frame),
    then pushed back inside the h x w frame where it sticks out (its size is kept, its move is cut short)."""
    x0, y0, cw, ch = box
    nw, nh = min(max(int(round(cw * scale)), 1), w), min(max(int(round(ch * scale)), 1), h)
    cx, cy = x0 + cw / 2 + shift_xy_px[0], y0 + ch / 2 + shift_xy_px[1]
    nx = int(np.clip(round(cx - nw / 2), 0, w - nw))
    ny = int(np.clip(round(cy - nh / 2), 0, h - nh))
    return nx, ny, nw, nh


def jittered_box(box: Box, h: int, w: int, rng: np.random.Generator, shift: float, scale: float) -> Box:
    """`box` moved by up to ``shift`` of its width / height in x / y (uniform) and scaled by a factor drawn
    log-uniformly in [1 / (1 + scale), 1 + scale]: the target frame's own crop against its references' `box`."""
    dx, dy = rng.uniform(-shift, shift, size=2) * (box[2], box[3])
    s = float(np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale))))
    return moved_box(box, h, w, (float(dx), float(dy)), s)


def crop_frames(frames: Sequence[np.ndarray], boxes: Sequence[Box], flip: bool = False) -> list[np.ndarray]:
    """Frame t cropped to boxes[t] (``uint8 h_t w_t 3`` each; sizes may differ), mirrored left-right if `flip`."""
    out = []
    for frame, (x0, y0, cw, ch) in zip(frames, boxes):
        crop = frame[y0:y0 + ch, x0:x0 + cw]
        out.append(np.ascontiguousarray(crop[:, ::-1] if flip else crop))
    return out


def augment_clip(frames: np.ndarray, rng: np.random.Generator, min_area: float = 0.4,
                 max_aspect: float = 4 / 3, flip: bool = True, target_shift: float = 0.0,
                 target_scale: float = 0.0, side: int | None = None) -> list[np.ndarray]:
    """Random resized crop and horizontal flip, the SAME for every frame of the clip (so motion stays intact).

    frames: ``uint8 T H W 3`` -> T crops ``uint8 h' w' 3`` (a box covering min_area..1 of the frame area).
    target_shift / target_scale > 0 (off in the paper): the LAST frame (the target) gets its own box, the
    references' box moved by up to target_shift of its sides and scaled by up to 1 + target_scale
    (`jittered_box`), so copying colors "from the same place" is wrong by a random displacement.
    side: square crops of side x side pixels (`random_crop_box`), i.e. no rescaling by the crop.
    """
    t, h, w, _ = frames.shape
    box = random_crop_box(h, w, rng, min_area, max_aspect, side)
    mirror = bool(flip and rng.random() < 0.5)
    boxes = [box] * t
    if target_shift > 0 or target_scale > 0:
        boxes[-1] = jittered_box(box, h, w, rng, target_shift, target_scale)
    return crop_frames(frames, boxes, mirror)


def photo_clip(image: np.ndarray, num_frames: int, rng: np.random.Generator, shift: float = 0.05,
               scale: float = 0.05, min_area: float = 0.3, max_aspect: float = 4 / 3,
               side: int | None = None) -> tuple[list[np.ndarray], list[Box], bool]:
    """A clip made from ONE real image under a known random motion: a random box (`random_crop_box`) moving at a
    constant velocity of up to `shift` of its sides per frame and zooming by a constant factor of up to
    1 + `scale` per frame (frame t: box moved by t * v, scaled by s ** t), all mirrored or none.

    image ``uint8 H W 3`` -> (`num_frames` crops ``uint8 h_t w_t 3``, their boxes, mirrored).
    """
    h, w, _ = image.shape
    box = random_crop_box(h, w, rng, min_area, max_aspect, side)
    v = rng.uniform(-shift, shift, size=2) * (box[2], box[3])  # px per frame (x, y)
    s = float(np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale))))
    boxes = [moved_box(box, h, w, (float(v[0] * i), float(v[1] * i)), s ** i) for i in range(num_frames)]
    mirror = bool(rng.random() < 0.5)
    return crop_frames([image] * num_frames, boxes, flip=mirror), boxes, mirror


def rescale_frames(frames: np.ndarray, short_side: float) -> np.ndarray:
    """Frames ``uint8 T H W 3`` resized (aspect kept) so that min(H, W) = round(short_side): ``uint8 T H' W' 3``."""
    h, w = frames.shape[1:3]
    f = float(short_side) / min(h, w)
    size_wh = (max(int(round(w * f)), 1), max(int(round(h * f)), 1))
    interp = cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR
    return np.stack([cv2.resize(frame, size_wh, interpolation=interp) for frame in frames])


def jitter_lightness(L: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """Independent photometric changes of each frame's lightness, so that matching cannot rely on equal
    intensities (a moved photo is otherwise pixel-identical to itself): L ``float T H W`` in [0, 100] -> same.

    Per frame, with s = `strength`: contrast about the frame mean x e^U(-s, s), brightness + U(-s, s) * 25,
    gamma e^U(-s, s), a Gaussian blur of sigma U(0, 5 s) px half of the time, noise of std U(0, 10 s); clipped.
    """
    import cv2

    out = np.empty_like(L, dtype=np.float32)
    for t, frame in enumerate(np.asarray(L, np.float32)):
        c, b, g = np.exp(rng.uniform(-strength, strength)), rng.uniform(-strength, strength) * 25, \
            np.exp(rng.uniform(-strength, strength))
        x = (frame - frame.mean()) * c + frame.mean() + b
        x = 100.0 * (np.clip(x, 0, 100) / 100.0) ** g
        if rng.random() < 0.5:
            x = cv2.GaussianBlur(x, (0, 0), sigmaX=max(float(rng.uniform(0, 5 * strength)), 1e-3))
        x = x + rng.normal(0.0, rng.uniform(0, 10 * strength), size=x.shape)
        out[t] = np.clip(x, 0, 100)
    return out


def box_correspondence(src: Box, dst: Box, size: int, stride: int, flip: bool = False) -> np.ndarray:
    """Where each feature cell of the crop `src` is in the crop `dst` of the same image, both resized to
    size x size (``h = w = size // stride`` cells, row-major; mirrored when `flip`): ``int64 h*w``, the index of
    the `dst` cell holding the image point at the `src` cell's centre, -1 where it falls outside `dst`."""
    n = size // stride
    c = (np.arange(n) + 0.5) * stride  # cell centres, px of the resized crop
    idx = []
    for axis in (0, 1):  # x, then y
        u = size - c if (flip and axis == 0) else c  # un-mirrored coordinate in the resized crop
        world = src[axis] + u * src[2 + axis] / size  # px of the image
        v = (world - dst[axis]) * size / dst[2 + axis]  # in the resized dst crop
        v = size - v if (flip and axis == 0) else v
        cell = np.floor(v / stride).astype(np.int64)
        idx.append(np.where((cell >= 0) & (cell < n), cell, -1))
    cx, cy = np.meshgrid(idx[0], idx[1], indexing="xy")  # n n each, [row = y, col = x]
    return np.where((cx >= 0) & (cy >= 0), cy * n + cx, -1).reshape(-1)


def clip_tensors(frames: np.ndarray | Sequence[np.ndarray], size: int = 256, stride: int = 8,
                 gray_jitter: float = 0.0, rng: np.random.Generator | None = None, input: str = "gray",
                 channel_dropout: float = 0.0) -> dict[str, torch.Tensor]:
    """RGB ``uint8 T H W 3`` (or T frames of any sizes) -> {"gray": ``float32 T 1 size size`` in [-1, 1], "ab": ``float32 T 2 h w``}, h = size/stride.

    The gray input is color.gray_input's formula (L / 50 - 1) on the resized frames; ab is their Lab ab averaged
    over each stride x stride cell (the feature resolution). gray_jitter > 0: the gray input only (never the ab
    targets) goes through `jitter_lightness` first, drawn from rng.
    input="lab" (a recipe option) adds "lab": ``float32 T 3 size size``, color.lab_input's formula; with
    channel_dropout p > 0 each frame, with probability p, has one of its three input channels (drawn uniformly)
    set to 0 (drawn from rng; the ab targets are never touched).
    """
    resized = np.stack([_resize(f, size) for f in frames])  # T S S 3
    lab = rgb_to_lab(resized)  # T S S 3
    L = lab[..., 0] if gray_jitter <= 0 else jitter_lightness(lab[..., 0], rng, gray_jitter)  # T S S
    gray = lightness_to_input(L)[:, None].astype(np.float32)  # T 1 S S
    ab = ab_at_resolution(lab, (size // stride, size // stride))  # T 2 h w
    item = {"gray": torch.from_numpy(np.ascontiguousarray(gray)), "ab": torch.from_numpy(ab)}
    if input == "lab":
        x = lab_to_input(np.concatenate([L[..., None], lab[..., 1:]], axis=-1))  # T 3 S S
        if channel_dropout > 0:
            for t in range(len(x)):
                if rng.random() < channel_dropout:
                    x[t, int(rng.integers(3))] = 0.0
        item["lab"] = x
    elif input != "gray":
        raise InputError(f"model.net.input={input!r}: choose gray or lab")
    return item


def clip_rgb(frames: np.ndarray | Sequence[np.ndarray], size: int = 256) -> dict[str, torch.Tensor]:
    """RGB ``uint8 T H W 3`` (or T frames of any sizes) -> {"rgb": ``uint8 T 3 size size``}: the frames of
    `clip_tensors`, resized the same way, left as RGB for the colour work on the device (`tensors_from_rgb`)."""
    resized = np.stack([_resize(f, size) for f in frames])  # T S S 3
    return {"rgb": torch.from_numpy(np.ascontiguousarray(resized.transpose(0, 3, 1, 2)))}  # T 3 S S


def tensors_from_rgb(rgb: torch.Tensor, stride: int = 8) -> dict[str, torch.Tensor]:
    """`clip_tensors` of the paper's recipe on the device: ``uint8 ... 3 S S`` (e.g. a batch ``B T 3 S S`` of
    `clip_rgb`) -> {"gray": ``float32 ... 1 S S`` = L / 50 - 1, "ab": ``float32 ... 2 h w`` (each stride x stride
    cell's mean ab)}. Lab is bit for bit `rgb_to_lab`'s; ab and so the bins equal to float tolerance."""
    lab = rgb_to_lab_tensor(rgb)  # ... 3 S S
    gray = lightness_to_input(lab[..., :1, :, :])  # ... 1 S S
    ab = lab[..., 1:, :, :]  # ... 2 S S
    lead = ab.shape[:-3]
    ab = torch.nn.functional.avg_pool2d(ab.reshape(-1, *ab.shape[-3:]), stride)  # N 2 h w
    return {"gray": gray.contiguous(), "ab": ab.reshape(*lead, *ab.shape[-3:])}


class EpochSampler(Sampler[int]):
    """Yields clip keys ``epoch * num_clips + i``: a clip's randomness depends only on (seed, key), so clips are the
    same whatever the number of workers, and differ between epochs.

    The sampler counts its own position: each pass yields the rest of the current epoch and moves to the next.
    `seek` sets it (a resume: `ResumableLoader.load_state_dict`). It has no ``set_epoch``: after a resume from a
    checkpoint written at an epoch's last batch Lightning's epoch number lags the clips' epoch by one, and its
    ``set_epoch`` would replay an epoch. Under DDP (torch.distributed initialised when a pass starts) rank r of W
    takes keys ``r, r + W, ...`` of each epoch, ``num_clips // W`` of them (the trainer runs with
    ``use_distributed_sampler=False``: the sampler shards itself, so its position is one number on every rank).
    """

    def __init__(self, num_clips: int, epoch: int = 0):
        self.num_clips, self.epoch, self.offset = int(num_clips), int(epoch), 0

    @staticmethod
    def _shard() -> tuple[int, int]:
        dist = torch.distributed
        if dist.is_available() and dist.is_initialized():
            return dist.get_rank(), dist.get_world_size()
        return 0, 1

    def seek(self, epoch: int, offset: int = 0) -> None:
        """Start the next pass at epoch `epoch`, skipping the first `offset` keys of this rank's share."""
        self.epoch, self.offset = int(epoch), int(offset)

    def __len__(self) -> int:
        return self.num_clips // self._shard()[1]

    def __iter__(self) -> Iterator[int]:
        rank, world = self._shard()
        epoch, offset = self.epoch, self.offset
        self.epoch, self.offset = epoch + 1, 0
        keys = range(epoch * self.num_clips + rank, (epoch + 1) * self.num_clips, world)[:len(self)]
        return iter(keys[offset:])


def worker_init(worker_id: int) -> None:
    """A DataLoader worker's start: one torch thread (workers already run in parallel) and global RNGs seeded from
    the worker seed (PyTorch's base seed, drawn anew whenever workers start: each epoch, or once with persistent
    workers, + worker id). Clip sampling itself does not use global RNGs, so the clips are the same either way.
    Kept here, beside the dataset, so that a spawned worker imports no more than the data code.

    cv2.setNumThreads is NOT called here: in a worker forked after the parent used OpenCV it deadlocks.
    """
    torch.set_num_threads(1)
    seed = torch.utils.data.get_worker_info().seed
    np.random.seed(seed % 2**32)
    random.seed(seed)


class ResumableLoader(DataLoader):
    """A DataLoader over an `EpochSampler` whose position is part of the checkpoint: Lightning stores
    `state_dict()` with its loops and, on resume, calls `load_state_dict` before iterating and then expects only the
    rest of the epoch, which the sampler yields. The position is ``batches_done()`` training batches (the trainer's
    ``global_step`` x gradient accumulation: exact whatever the loader has prefetched); every epoch has ``len(self)``
    batches (``drop_last``), so it maps to (epoch, offset) alone. Without a trainer (``batches_done`` None or
    returning None) the state is the start of the sampler's next epoch. A checkpoint without loader state (written
    before the loader was resumable) is positioned from ``batches_done()`` when the first pass starts."""

    def __init__(self, *args, batches_done=None, **kwargs):
        super().__init__(*args, **kwargs)
        if not isinstance(self.sampler, EpochSampler):
            raise TypeError(f"ResumableLoader needs an EpochSampler, got {type(self.sampler).__name__}")
        self.batches_done = batches_done
        self._positioned = False  # set by load_state_dict or by the first pass

    def _done(self) -> int | None:
        return self.batches_done() if self.batches_done is not None else None

    def __iter__(self):
        if not self._positioned:
            self._positioned = True
            if done := self._done():  # resumed, but no loader state in the checkpoint
                self.sampler.seek(*self._position(done))
        return super().__iter__()

    def _position(self, done: int) -> tuple[int, int]:
        epoch, batches = divmod(int(done), len(self))
        return epoch, batches * self.batch_size

    def state_dict(self) -> dict[str, int]:
        done = self._done()
        done = self.sampler.epoch * len(self) if done is None else done
        return {"batches_done": int(done), "batches_per_epoch": len(self), "batch_size": int(self.batch_size)}

    def load_state_dict(self, state: dict) -> None:
        if (state.get("batches_per_epoch"), state.get("batch_size")) != (len(self), self.batch_size):
            raise InputError(f"resume: the checkpoint's loader had {state.get('batches_per_epoch')} batches of "
                             f"{state.get('batch_size')} per epoch, this run has {len(self)} of {self.batch_size}; "
                             "resume with the same data.clips_per_epoch, data.batch_size and number of processes")
        self.sampler.seek(*self._position(state["batches_done"]))
        self._positioned = True


class ClipDataset(Dataset):
    """Random clips of a list of videos. Item ``key`` -> {"gray" T 1 H W, "ab" T 2 h w, "video_idx" long} (+ "lab"
    T 3 H W with input="lab", + "match" with photo_prob > 0, layered_prob > 0 or a flow_teacher).
    color_on_device (off by default): {"rgb" uint8 T 3 H W, "video_idx"} instead of gray and ab, the same frames
    (`clip_rgb`); the LightningModule makes gray and ab after the transfer (`tensors_from_rgb`, equal results).

    flow_teacher ("dis" | "farneback", off in the paper): every clip that is not a synthetic one (moved photo,
    layered) gets the flow-taught matches of its target cells in the last reference (`flow_teacher.FlowTeacher`,
    computed on the gray input as the net sees it, after augmentation and jitter).
    layered_prob (off in the paper): this fraction of clips is layered synthetic motion (`layered.layered_clip`):
    a frame of the clip as the background, segments of a photo of `layered_photos` (a folder) or, without one,
    of a frame of another random video moving over it, with the exact match; photo_prob then applies to the rest.

    ``order="random"``: each key draws a video uniformly and a start time, from ``np.random.default_rng([seed, key])``
    (training; keys come from `EpochSampler`). ``order="cycle"``: key k uses video ``k % len(videos)`` (a fixed
    preview/validation set, the same clip every epoch). A video that fails to decode is warned about once per
    process, counted in `num_failures` (shared across DataLoader workers) and replaced by another random video.
    """

    def __init__(self, videos: Sequence[VideoInfo], num_clips: int, num_frames: int = 4, fps: float = 6.0,
                 size: int = 256, stride: int = 8, seed: int = 0, augment: bool = False,
                 folder_fps: float = DEFAULT_FOLDER_FPS, order: str = "random", max_retries: int = 10,
                 target_shift: float = 0.0, target_scale: float = 0.0, photo_prob: float = 0.0,
                 photo_shift: float = 0.05, photo_scale: float = 0.05, gray_jitter: float = 0.0,
                 rescale: Sequence[float] | None = None, input: str = "gray", channel_dropout: float = 0.0,
                 flow_teacher: str | None = None, layered_prob: float = 0.0, layered_photos: str | None = None,
                 color_on_device: bool = False):
        if not videos:
            raise InputError("no usable videos for clips: check the dataset root and split (see skipped warnings)")
        if size % stride:
            raise InputError(f"clip size {size} must be a multiple of the feature stride {stride}")
        if order not in ("random", "cycle"):
            raise ValueError(f"order must be 'random' or 'cycle', got {order!r}")
        self.videos = list(videos)
        self.num_clips, self.num_frames, self.fps = int(num_clips), int(num_frames), float(fps)
        self.size, self.stride, self.seed, self.augment = int(size), int(stride), int(seed), bool(augment)
        self.folder_fps, self.order, self.max_retries = float(folder_fps), order, int(max_retries)
        for name, value in (("target_shift", target_shift), ("target_scale", target_scale),
                            ("photo_shift", photo_shift), ("photo_scale", photo_scale)):
            if not 0 <= value < 1:
                raise InputError(f"data.{name}={value}: must be in [0, 1) (a fraction of the crop's side)")
        for name, value in (("photo_prob", photo_prob), ("layered_prob", layered_prob)):
            if not 0 <= value <= 1:
                raise InputError(f"data.{name}={value}: must be a probability in [0, 1]")
        self.layered_prob = float(layered_prob)
        # the layered clips' foreground photos: a folder (scripts/fetch_package_photos.sh) or, if none, frames of
        # another training video
        self.photos = [] if layered_photos is None or self.layered_prob == 0 else load_photos(layered_photos).paths
        if not 0 <= gray_jitter <= 1:
            raise InputError(f"data.gray_jitter={gray_jitter}: must be in [0, 1] (0: off)")
        self.gray_jitter = float(gray_jitter)
        if not 0 <= channel_dropout <= 1:
            raise InputError(f"data.channel_dropout={channel_dropout}: must be a probability in [0, 1]")
        if channel_dropout > 0 and input != "lab":
            raise InputError(f"data.channel_dropout={channel_dropout} needs the Lab input: set model.net.input=lab")
        self.input, self.channel_dropout = str(input), float(channel_dropout)
        if rescale is not None and (len(rescale) != 2 or not self.size <= float(rescale[0]) <= float(rescale[1])):
            raise InputError(f"data.rescale={list(rescale)}: must be null or [min, max] short sides in pixels with "
                             f"data.size ({self.size}) <= min <= max")
        self.rescale = None if rescale is None else (float(rescale[0]), float(rescale[1]))
        self.target_shift, self.target_scale = float(target_shift), float(target_scale)
        self.photo_prob, self.photo_shift, self.photo_scale = float(photo_prob), float(photo_shift), float(photo_scale)
        self.teacher = None if flow_teacher is None else FlowTeacher(str(flow_teacher), self.stride)
        self.color_on_device = bool(color_on_device)
        if self.color_on_device:
            needs = [name for name, on in (("gray_jitter", gray_jitter > 0), ("input=lab", input != "gray"),
                                           ("flow_teacher", flow_teacher is not None)) if on]
            if needs:
                raise InputError(f"data.color_on_device=true sends RGB to the device, but {', '.join(needs)} needs "
                                 "the Lab of the loader workers: set data.color_on_device=false")
        # shared with the DataLoader workers: a lock of the spawn context can be handed to workers started by any
        # method (one of the fork context cannot go to spawned workers)
        self._failures = multiprocessing.get_context("spawn").Value("i", 0)
        self._warned: set[str] = set()

    @property
    def num_failures(self) -> int:
        """Clip decodes that failed (and were replaced), over all worker processes."""
        return int(self._failures.value)

    def __len__(self) -> int:
        return self.num_clips

    def read_clip(self, video_idx: int, rng: np.random.Generator) -> np.ndarray:
        """Frames ``uint8 T H W 3`` of one clip of video ``video_idx`` at a start time drawn from rng."""
        info = self.videos[video_idx]
        return read_frames_at(info.path, sample_clip_times(info, self.num_frames, self.fps, rng), self.folder_fps)

    def foreground_photo(self, rng: np.random.Generator) -> np.ndarray:
        """A layered clip's foreground ``uint8 H W 3`` RGB: a photo of the folder, else a frame of a random video (a
        frame that fails to decode is counted as a decode failure and replaced by a frame of another video)."""
        if self.photos:
            return read_photo(self.photos[int(rng.integers(len(self.photos)))])
        for _ in range(self.max_retries + 1):
            info = self.videos[int(rng.integers(len(self.videos)))]
            try:
                return read_frames_at(info.path, [float(rng.uniform(0.0, info.last_frame_sec))], self.folder_fps)[0]
            except (InputError, OSError, ValueError, RuntimeError) as err:
                self.count_failure(info.path, err)
        raise InputError(f"{self.max_retries + 1} frame decodes failed in a row (last: {info.path}); check the "
                         "videos of this dataset")

    def count_failure(self, path: str, err: Exception) -> None:
        """One failed decode: counted over all workers, warned about once per video and process."""
        with self._failures.get_lock():
            self._failures.value += 1
        if path not in self._warned:
            self._warned.add(path)
            warnings.warn(f"clip decode failed, using another video: {err}", SkippedVideoWarning)

    def __getitem__(self, key: int) -> dict[str, torch.Tensor]:
        rng = np.random.default_rng([self.seed, int(key)])
        n = len(self.videos)
        video_idx = int(key) % n if self.order == "cycle" else int(rng.integers(n))
        for _ in range(self.max_retries + 1):
            try:
                frames = self.read_clip(video_idx, rng)
                break
            except (InputError, OSError, ValueError, RuntimeError) as err:
                self.count_failure(self.videos[video_idx].path, err)
                video_idx = int(rng.integers(n))
        else:
            raise InputError(f"{self.max_retries + 1} clip decodes failed in a row (last: "
                             f"{self.videos[video_idx].path}); check the videos of this dataset")
        match, side = None, None
        if self.rescale is not None:  # the clip at a random scale, then square crops of the input size (no resize)
            frames = rescale_frames(frames, rng.uniform(*self.rescale))
            side = self.size
        if self.layered_prob > 0 and rng.random() < self.layered_prob:  # segments moving over a frame of the clip
            background = frames[int(rng.integers(len(frames)))]
            frames, match = layered_clip(background, self.foreground_photo(rng), self.num_frames, self.size,
                                         self.stride, rng)
        elif self.photo_prob > 0 and rng.random() < self.photo_prob:  # one frame of the clip under a known motion
            frames, boxes, mirror = photo_clip(frames[int(rng.integers(len(frames)))], self.num_frames, rng,
                                               self.photo_shift, self.photo_scale, side=side)
            match = box_correspondence(boxes[-1], boxes[-2], self.size, self.stride, mirror)
        elif self.augment:
            frames = augment_clip(frames, rng, target_shift=self.target_shift, target_scale=self.target_scale,
                                  side=side)
        elif self.target_shift > 0 or self.target_scale > 0:  # references: the whole frame; the target moves
            _, h, w, _ = frames.shape
            boxes = [(0, 0, w, h)] * (len(frames) - 1)
            boxes.append(jittered_box(boxes[0], h, w, rng, self.target_shift, self.target_scale))
            frames = crop_frames(frames, boxes)
        if self.color_on_device:  # uint8 RGB; Lab, gray and ab are made after the transfer (tensors_from_rgb)
            item = clip_rgb(frames, self.size)
        else:
            item = clip_tensors(frames, self.size, self.stride, self.gray_jitter, rng, self.input,
                                self.channel_dropout)
        item["video_idx"] = torch.tensor(video_idx, dtype=torch.long)
        if match is None and self.teacher is not None:  # a real clip: the flow teacher's matches, target -> last ref
            gray = item["gray"][:, 0].numpy()  # T S S, the net's input
            match = self.teacher(input_to_uint8(gray[-1]), input_to_uint8(gray[-2]))
        if self.photo_prob > 0 or self.layered_prob > 0 or self.teacher is not None:  # -1: unknown
            cells = (self.size // self.stride) ** 2
            item["match"] = torch.from_numpy(match) if match is not None else torch.full((cells,), -1)
        return item


def sample_ab_pixels(dataset: ClipDataset, num_clips: int, pixels_per_clip: int, seed: int = 0) -> np.ndarray:
    """ab values ``float32 N 2`` (N = num_clips * pixels_per_clip at most) drawn at the feature resolution from
    `num_clips` clips of the dataset (keys 0..num_clips-1), for fitting the color bins."""
    rng = np.random.default_rng([seed, 2**31 - 1])
    chunks = []
    for key in range(num_clips):
        ab = dataset[key]["ab"].numpy()  # T 2 h w
        pixels = ab.transpose(0, 2, 3, 1).reshape(-1, 2)  # (T h w) 2
        take = rng.choice(len(pixels), size=min(pixels_per_clip, len(pixels)), replace=False)
        chunks.append(pixels[take])
    return np.concatenate(chunks).astype(np.float32)
