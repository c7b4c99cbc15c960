"""Video reading by timestamps (PyAV seek + decode forward), probing and writing.

A "video" is a file (mp4/avi/mkv/webm/mov) or a folder of frame images (sorted by name, shown at `folder_fps`).

Time convention: ``t = 0`` is the presentation time of the stream's first frame (the stream's ``start_time``);
a frame's time is ``(pts - start_time) * time_base`` in seconds, taken from the container itself, never from
an assumed frame rate. ``read_frames_at`` returns, for each wanted time, the frame whose time is nearest
(ties go to the earlier frame), decoding only from the keyframe before the first wanted time up to the last one.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from fractions import Fraction
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path

VIDEO_EXTS = (".mp4", ".avi", ".mkv", ".webm", ".mov")
FRAME_EXTS = (".jpg", ".jpeg", ".png", ".bmp")
DEFAULT_FOLDER_FPS = 30.0


@dataclass(frozen=True)
class VideoInfo:
    """What the index needs of a video. ``num_frames`` frames at times ``i / fps`` (i = 0 .. num_frames-1)."""

    path: str
    fps: float
    num_frames: int
    duration_sec: float
    width: int
    height: int

    @property
    def last_frame_sec(self) -> float:
        """Time of the last frame: the latest time a clip may ask for."""
        return (self.num_frames - 1) / self.fps

    def to_dict(self) -> dict:
        return asdict(self)


def is_video_path(path: str | os.PathLike) -> bool:
    """True for a video file with a known extension or a folder holding frame images."""
    path = Path(path)
    if path.is_dir():
        return bool(list_frames(path))
    return path.suffix.lower() in VIDEO_EXTS


def list_frames(folder: str | os.PathLike) -> list[Path]:
    """Frame images of a frame folder, sorted by name (zero-padded names sort in time order)."""
    return sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in FRAME_EXTS and not p.name.startswith("."))


def _read_image(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise InputError(f"{path}: cannot read this frame image; replace or remove it")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)  # H W 3


def _open(path: Path):
    import av

    try:
        container = av.open(str(path))
    except Exception as err:  # PyAV raises many error types for a bad file
        raise InputError(f"{path}: not a readable video ({type(err).__name__}: {err}); re-encode or remove it") from err
    if not container.streams.video:
        container.close()
        raise InputError(f"{path}: has no video stream; remove it from the dataset")
    return container


def _stream_fps(stream) -> float:
    rate = stream.average_rate or stream.guessed_rate or stream.base_rate
    return float(rate) if rate else 0.0


def probe(path: str | os.PathLike, folder_fps: float = DEFAULT_FOLDER_FPS) -> VideoInfo:
    """Frame rate, frame count, duration and size from the container (one frame is decoded to check it decodes).

    Raises InputError for an unreadable, corrupt or empty video.
    """
    path = Path(path)
    if path.is_dir():
        frames = list_frames(path)
        if not frames:
            raise InputError(f"{path}: frame folder holds no images ({'/'.join(FRAME_EXTS)}); add frames or remove it")
        h, w = _read_image(frames[0]).shape[:2]
        return VideoInfo(str(path), float(folder_fps), len(frames), len(frames) / folder_fps, w, h)
    if not path.is_file():
        raise InputError(f"{path}: no such video file")
    container = _open(path)
    try:
        stream = container.streams.video[0]
        fps = _stream_fps(stream)
        if fps <= 0:
            raise InputError(f"{path}: the container gives no frame rate; re-encode it with a constant frame rate")
        if stream.duration is not None:
            duration = float(stream.duration * stream.time_base)
        elif container.duration is not None:
            duration = container.duration / 1_000_000  # AV_TIME_BASE
        else:
            duration = 0.0
        # mp4/avi store the frame count; mkv/webm often do not, so estimate it from the duration.
        num_frames = int(stream.frames) if stream.frames else int(round(duration * fps))
        try:
            first = next(container.decode(stream), None)
        except Exception as err:
            raise InputError(f"{path}: cannot decode ({type(err).__name__}: {err}); re-encode or remove it") from err
        if first is None or num_frames <= 0:
            raise InputError(f"{path}: video holds no frames; remove it")
        return VideoInfo(str(path), fps, num_frames, duration or num_frames / fps, first.width, first.height)
    finally:
        container.close()


def _nearest_index(t: float, fps: float, num_frames: int) -> int:
    """Index of the frame nearest to time t for frames at i / fps; ties go to the earlier frame."""
    return int(min(max(math.ceil(t * fps - 0.5), 0), num_frames - 1))


def _read_folder_at(path: Path, times_sec: Sequence[float], folder_fps: float) -> np.ndarray:
    frames = list_frames(path)
    if not frames:
        raise InputError(f"{path}: frame folder holds no images; add frames or remove it")
    images = [_read_image(frames[_nearest_index(t, folder_fps, len(frames))]) for t in times_sec]
    if len({im.shape for im in images}) > 1:
        raise InputError(f"{path}: frame images differ in size; resize them to one size")
    return np.stack(images)  # T H W 3


def _frame_sec(frame, start_pts: int, time_base) -> float | None:
    pts = frame.pts if frame.pts is not None else frame.dts
    return None if pts is None else float((pts - start_pts) * time_base)


def _decode_nearest(container, stream, wanted: list[float], seek_sec: float, tol_sec: float):
    """Seek to the keyframe at or before seek_sec, decode forward and pick the nearest frame for each wanted time.

    ``wanted`` is sorted. Returns (list of av.VideoFrame, time of first decoded frame or None).
    """
    start_pts = stream.start_time or 0
    time_base = stream.time_base
    if seek_sec > 0:
        container.seek(start_pts + int(seek_sec / time_base), stream=stream, backward=True, any_frame=False)
    else:
        container.seek(start_pts, stream=stream, backward=True, any_frame=False)
    picked: list = []
    prev, prev_sec, first_sec = None, None, None
    for frame in container.decode(stream):
        sec = _frame_sec(frame, start_pts, time_base)
        if sec is None:
            continue
        if first_sec is None:
            first_sec = sec
        while len(picked) < len(wanted) and sec >= wanted[len(picked)]:
            w = wanted[len(picked)]
            # nearest of (prev, frame); a tie goes to the earlier frame
            picked.append(prev if prev is not None and (w - prev_sec) <= (sec - w) else frame)
        if len(picked) == len(wanted):
            break
        prev, prev_sec = frame, sec
    # wanted times past the last frame: accept the last frame within tolerance (frame counts can be off by one)
    while len(picked) < len(wanted) and prev is not None and wanted[len(picked)] - prev_sec <= tol_sec:
        picked.append(prev)
    return picked, first_sec


def read_frames_at(path: str | os.PathLike, times_sec: Sequence[float],
                   folder_fps: float = DEFAULT_FOLDER_FPS) -> np.ndarray:
    """Frames nearest to the given times (seconds from the first frame), in the order asked: ``np.uint8 T H W 3``.

    Seeks to the keyframe before min(times_sec) and decodes forward to max(times_sec) only.
    Raises InputError for an unreadable video or a time beyond its end.
    """
    path = Path(path)
    times = [float(t) for t in times_sec]
    if not times:
        raise ValueError("read_frames_at needs at least one time")
    if path.is_dir():
        return _read_folder_at(path, times, folder_fps)
    order = sorted(range(len(times)), key=times.__getitem__)
    wanted = [times[i] for i in order]
    container = _open(path)
    try:
        stream = container.streams.video[0]
        fps = _stream_fps(stream) or DEFAULT_FOLDER_FPS
        tol = 1.5 / fps
        try:
            # seek a little before the first time: the nearest frame may lie half a frame earlier
            seek_sec = max(wanted[0] - 1.0 / fps, 0.0)
            picked, first_sec = _decode_nearest(container, stream, wanted, seek_sec, tol)
            if seek_sec > 0 and (first_sec is None or first_sec > wanted[0] + 0.5 / fps or len(picked) < len(wanted)):
                # the demuxer landed after the wanted time (possible with B-frames): decode from the start instead
                picked, first_sec = _decode_nearest(container, stream, wanted, 0.0, tol)
        except InputError:
            raise
        except Exception as err:
            raise InputError(f"{path}: decoding failed ({type(err).__name__}: {err}); re-encode or remove it") from err
        if len(picked) < len(wanted):
            raise InputError(f"{path}: no frame at {wanted[len(picked)]:.3f} s (video is shorter); "
                              "check the clip length against the video's duration")
        rgb = {id(f): f.to_ndarray(format="rgb24") for f in picked}  # convert each distinct frame once
        out = [None] * len(times)
        for slot, frame in zip(order, picked):
            out[slot] = rgb[id(frame)]
        return np.stack(out)  # T H W 3
    finally:
        container.close()


def read_video(path: str | os.PathLike, folder_fps: float = DEFAULT_FOLDER_FPS) -> tuple[np.ndarray, float]:
    """Every frame of a video: (``np.uint8 T H W 3``, fps)."""
    path = Path(path)
    if path.is_dir():
        frames = list_frames(path)
        if not frames:
            raise InputError(f"{path}: frame folder holds no images; add frames or remove it")
        return _read_folder_at(path, [i / folder_fps for i in range(len(frames))], folder_fps), float(folder_fps)
    container = _open(path)
    try:
        stream = container.streams.video[0]
        try:
            frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        except Exception as err:
            raise InputError(f"{path}: decoding failed ({type(err).__name__}: {err}); re-encode or remove it") from err
        if not frames:
            raise InputError(f"{path}: video holds no frames; remove it")
        return np.stack(frames), _stream_fps(stream)
    finally:
        container.close()


def write_video(path: str | os.PathLike, frames: np.ndarray, fps: float, codec: str = "libx264",
                crf: int = 18) -> Path:
    """Write ``np.uint8 T H W 3`` RGB frames with PyAV (atomic). Odd sizes use yuv444p with libx264
    (yuv420p needs even sizes); mpeg4 needs even sizes."""
    import av

    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise InputError(f"{path}: write_video needs uint8 T H W 3 frames, got {frames.dtype} {frames.shape}")
    t, h, w, _ = frames.shape
    odd = h % 2 or w % 2
    if odd and codec != "libx264":
        raise InputError(f"{path}: codec {codec} needs even width and height, got {w}x{h}; crop or pad the frames")
    path = Path(path)
    rate = Fraction(fps).limit_denominator(1001)
    with atomic_path(path) as tmp:
        with av.open(str(tmp), mode="w") as container:
            stream = container.add_stream(codec, rate=rate)
            stream.width, stream.height = w, h
            stream.pix_fmt = "yuv444p" if odd else "yuv420p"
            if codec == "libx264":
                stream.options = {"crf": str(crf)}
            else:
                stream.bit_rate = 8_000_000
            for image in frames:
                container.mux(stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")))
            container.mux(stream.encode())
    return path
