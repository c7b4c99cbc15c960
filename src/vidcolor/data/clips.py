"""Kinetics-style clips: 4-frame 6 fps sampling by timestamps, the clip tensors, and the training dataset.

A clip is ``num_frames`` frames at ``fps`` (paper: 4 frames at 6 fps, Sec. 3.4) from a random start time; the
times are turned into frames by the container's own timestamps (io.video.read_frames_at), so a 24 fps and a
30 fps video give clips spanning the same 0.5 s. The videos come from `data.index`, the pixel augmentation from
`data.augment`, the order and resume position from `data.loader`.
"""

from __future__ import annotations

import multiprocessing
import warnings
from collections.abc import Sequence

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from vidcolor.data.augment import (
    augment_clip,
    box_correspondence,
    crop_frames,
    jitter_lightness,
    jittered_box,
    photo_clip,
    rescale_frames,
)
from vidcolor.data.color import ab_at_resolution, lab_to_input, lightness_to_input, rgb_to_lab, rgb_to_lab_tensor
from vidcolor.data.flow_teacher import FlowTeacher, input_to_uint8
from vidcolor.data.index import SkippedVideoWarning
from vidcolor.data.layered import layered_clip, load_photos, read_photo
from vidcolor.errors import InputError
from vidcolor.io.video import DEFAULT_FOLDER_FPS, VideoInfo, read_frames_at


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


def clip_tensors(
    frames: np.ndarray | Sequence[np.ndarray],
    size: int = 256,
    stride: int = 8,
    gray_jitter: float = 0.0,
    rng: np.random.Generator | None = None,
    input: str = "gray",
    channel_dropout: float = 0.0,
) -> dict[str, torch.Tensor]:
    """RGB ``uint8 T H W 3`` (or T frames of any sizes) -> {"gray": ``float32 T 1 size size`` in [-1, 1], "ab":
    ``float32 T 2 h w``}, h = size/stride.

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

    def __init__(
        self,
        videos: Sequence[VideoInfo],
        num_clips: int,
        num_frames: int = 4,
        fps: float = 6.0,
        size: int = 256,
        stride: int = 8,
        seed: int = 0,
        augment: bool = False,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        order: str = "random",
        max_retries: int = 10,
        target_shift: float = 0.0,
        target_scale: float = 0.0,
        photo_prob: float = 0.0,
        photo_shift: float = 0.05,
        photo_scale: float = 0.05,
        gray_jitter: float = 0.0,
        rescale: Sequence[float] | None = None,
        input: str = "gray",
        channel_dropout: float = 0.0,
        flow_teacher: str | None = None,
        layered_prob: float = 0.0,
        layered_photos: str | None = None,
        color_on_device: bool = False,
    ):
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
        for name, value in (
            ("target_shift", target_shift),
            ("target_scale", target_scale),
            ("photo_shift", photo_shift),
            ("photo_scale", photo_scale),
        ):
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
            raise InputError(
                f"data.rescale={list(rescale)}: must be null or [min, max] short sides in pixels with "
                f"data.size ({self.size}) <= min <= max"
            )
        self.rescale = None if rescale is None else (float(rescale[0]), float(rescale[1]))
        self.target_shift, self.target_scale = float(target_shift), float(target_scale)
        self.photo_prob, self.photo_shift, self.photo_scale = float(photo_prob), float(photo_shift), float(photo_scale)
        self.teacher = None if flow_teacher is None else FlowTeacher(str(flow_teacher), self.stride)
        self.color_on_device = bool(color_on_device)
        if self.color_on_device:
            needs = [
                name
                for name, on in (
                    ("gray_jitter", gray_jitter > 0),
                    ("input=lab", input != "gray"),
                    ("flow_teacher", flow_teacher is not None),
                )
                if on
            ]
            if needs:
                raise InputError(
                    f"data.color_on_device=true sends RGB to the device, but {', '.join(needs)} needs "
                    "the Lab of the loader workers: set data.color_on_device=false"
                )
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
        raise InputError(
            f"{self.max_retries + 1} frame decodes failed in a row (last: {info.path}); check the "
            "videos of this dataset"
        )

    def count_failure(self, path: str, err: Exception) -> None:
        """One failed decode: counted over all workers, warned about once per video and process."""
        with self._failures.get_lock():
            self._failures.value += 1
        if path not in self._warned:
            self._warned.add(path)
            warnings.warn(f"clip decode failed, using another video: {err}", SkippedVideoWarning, stacklevel=2)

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
            raise InputError(
                f"{self.max_retries + 1} clip decodes failed in a row (last: "
                f"{self.videos[video_idx].path}); check the videos of this dataset"
            )
        match, side = None, None
        if self.rescale is not None:  # the clip at a random scale, then square crops of the input size (no resize)
            frames = rescale_frames(frames, rng.uniform(*self.rescale))
            side = self.size
        if self.layered_prob > 0 and rng.random() < self.layered_prob:  # segments moving over a frame of the clip
            background = frames[int(rng.integers(len(frames)))]
            frames, match = layered_clip(
                background, self.foreground_photo(rng), self.num_frames, self.size, self.stride, rng
            )
        elif self.photo_prob > 0 and rng.random() < self.photo_prob:  # one frame of the clip under a known motion
            frames, boxes, mirror = photo_clip(
                frames[int(rng.integers(len(frames)))],
                self.num_frames,
                rng,
                self.photo_shift,
                self.photo_scale,
                side=side,
            )
            match = box_correspondence(boxes[-1], boxes[-2], self.size, self.stride, mirror)
        elif self.augment:
            frames = augment_clip(
                frames, rng, target_shift=self.target_shift, target_scale=self.target_scale, side=side
            )
        elif self.target_shift > 0 or self.target_scale > 0:  # references: the whole frame; the target moves
            _, h, w, _ = frames.shape
            boxes = [(0, 0, w, h)] * (len(frames) - 1)
            boxes.append(jittered_box(boxes[0], h, w, rng, self.target_shift, self.target_scale))
            frames = crop_frames(frames, boxes)
        if self.color_on_device:  # uint8 RGB; Lab, gray and ab are made after the transfer (tensors_from_rgb)
            item = clip_rgb(frames, self.size)
        else:
            item = clip_tensors(frames, self.size, self.stride, self.gray_jitter, rng, self.input, self.channel_dropout)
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
