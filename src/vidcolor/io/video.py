"""Video reading by timestamps (PyAV seek + decode forward), probing and writing.

A "video" is a file (mp4/avi/mkv/webm/mov) or a folder of frame images (sorted by name, shown at `folder_fps`).

Time convention: ``t = 0`` is the presentation time of the stream's first frame (the stream's ``start_time``);
a frame's time is ``(pts - start_time) * time_base`` in seconds, taken from the container itself, never from
an assumed frame rate. ``read_frames_at`` returns, for each wanted time, the frame whose time is nearest
(ties go to the earlier frame), decoding only from the keyframe before the first wanted time up to the last one.
"""

# Function-local imports: PyAV only when a video is decoded or encoded.

from __future__ import annotations

import heapq
import itertools
import math
import os
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from vidcolor.errors import InputError, WriteError
from vidcolor.io.atomic import atomic_path, remove_stale
from vidcolor.io.paths import input_path  # the readers' path check (also imported from here)
from vidcolor.options import RULES

COUNT_PACKETS_MAX_BYTES = 1 << 30  # files without a stored frame count: count packets up to this size
VIDEO_EXTS = (".mp4", ".avi", ".mkv", ".webm", ".mov", ".mpg", ".mpeg", ".m4v")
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


def frame_limit(max_frames) -> int | None:
    """THE `max_frames` rule of every command and API call: None (every frame) or an integer >= 1, else one
    InputError (0, -1, '3', 2.5 are refused, never read as "every frame" or "one fewer")."""
    return RULES["max_frames"](max_frames)


def one_size(frames: Iterable[np.ndarray], source="video") -> Iterator[np.ndarray]:
    """The frames as they come, each checked to have the first one's size and type (a file whose frames change
    size midway, an iterable of frames of several sizes): else one InputError naming the frame and `source`."""
    first: tuple | None = None
    for t, frame in enumerate(frames):
        form = (np.shape(frame), getattr(frame, "dtype", None))
        if first is None:
            first = form
        elif form != first:
            (shape, dtype), (shape0, dtype0) = form, first
            raise InputError(
                f"{source}: frame {t} is {dtype} {shape}, the first is {dtype0} {shape0}; give frames "
                "of one size (re-encode the video at one size)"
            )
        yield frame


def is_video_path(path: str | os.PathLike) -> bool:
    """True for a video file with a known extension or a folder holding frame images."""
    path = Path(path)
    if path.is_dir():
        return bool(list_frames(path))
    return path.suffix.lower() in VIDEO_EXTS


def list_frames(folder: str | os.PathLike) -> list[Path]:
    """Frame images of a frame folder, sorted by name (zero-padded names sort in time order)."""
    return sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in FRAME_EXTS and not p.name.startswith("."))


# the last bytes of a whole image file: JPEG's end-of-image marker, PNG's IEND chunk (padding after them allowed)
IMAGE_END = {b"\xff\xd8": b"\xff\xd9", b"\x89PNG": b"IEND"}
IMAGE_END_SEARCH_BYTES = 64


def is_truncated_image(path: str | os.PathLike) -> bool:
    """True for a JPEG or PNG file cut short: decoders half-decode such a file with only a warning on stderr
    (libjpeg's "Premature end of JPEG file"). The end marker near the file's end answers at once (only the first
    and last bytes are read); else the file is walked to its end marker (JPEG: the segments and the scan data up to
    EOI; PNG: the chunks up to IEND), so that a whole image with data after it (a phone's motion photo: a video
    appended to the JPEG) is whole."""
    with open(path, "rb") as f:
        head = f.read(8)
        f.seek(max(os.fstat(f.fileno()).st_size - IMAGE_END_SEARCH_BYTES, 0))
        tail = f.read()
        kind = next((start for start in IMAGE_END if head.startswith(start)), None)
        if kind is None or IMAGE_END[kind] in tail:
            return False
        f.seek(0)
        return not (_jpeg_has_end(f.read()) if kind == b"\xff\xd8" else _png_has_end(f))


def _jpeg_has_end(data: bytes) -> bool:
    """True when the JPEG's segments and entropy-coded scans lead to its EOI marker (FF D9) inside `data`."""
    pos, size = 2, len(data)  # after SOI
    while pos + 1 < size:
        if data[pos] != 0xFF:
            return False  # not a marker: damaged
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker == 0xD9:  # EOI
            return True
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # TEM, RSTn: no length
            pos += 2
            continue
        if pos + 4 > size:
            return False
        pos += 2 + int.from_bytes(data[pos + 2 : pos + 4], "big")
        if marker == 0xDA:  # SOS: entropy-coded data follows
            while True:
                pos = data.find(b"\xff", pos)
                if pos < 0 or pos + 1 >= size:
                    return False
                following = data[pos + 1]
                if following == 0x00 or 0xD0 <= following <= 0xD7:  # stuffed byte, restart marker
                    pos += 2
                elif following == 0xFF:
                    pos += 1
                else:
                    break  # the next marker
    return False


def _png_has_end(f) -> bool:
    """True when the PNG's chunks (read from `f` after its 8-byte signature) lead to IEND."""
    f.seek(8)
    while True:
        header = f.read(8)
        if len(header) < 8:
            return False
        if header[4:] == b"IEND":
            return True
        f.seek(int.from_bytes(header[:4], "big") + 4, os.SEEK_CUR)  # the data and the CRC


def _read_image(path: Path) -> np.ndarray:
    try:
        truncated = is_truncated_image(path)
    except OSError as err:
        raise InputError(f"{path}: cannot read this frame image ({err.strerror}); replace or remove it") from err
    if truncated:
        raise InputError(f"{path}: truncated frame image (the file ends before the image does); replace or remove it")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise InputError(f"{path}: cannot read this frame image; replace or remove it")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)  # H W 3


def _open(path: Path):
    import av

    if not path.exists():
        raise InputError(f"{path}: does not exist; give the path of a video file or of a folder of frames")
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
    path = input_path(path)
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
        # mp4/avi store the frame count; mkv/webm and raw MPEG-1/2 streams do not (and the latter's duration is a
        # guess from the first packets): count their packets (demuxed, not decoded; the index caches it), or for
        # very large files estimate the count from the duration.
        if stream.frames:
            num_frames = int(stream.frames)
        elif path.stat().st_size <= COUNT_PACKETS_MAX_BYTES:
            num_frames = _count_packets(path)
            duration = num_frames / fps
        else:
            num_frames = int(round(duration * fps))
        try:
            first = next(container.decode(stream), None)
        except Exception as err:
            raise InputError(f"{path}: cannot decode ({type(err).__name__}: {err}); re-encode or remove it") from err
        if first is None or num_frames <= 0:
            raise InputError(f"{path}: video holds no frames; remove it")
        return VideoInfo(str(path), fps, num_frames, duration or num_frames / fps, first.width, first.height)
    finally:
        container.close()


def _count_packets(path: Path) -> int:
    """Video packets (one frame each) of a file that stores no frame count; InputError if demuxing fails."""
    container = _open(path)
    try:
        stream = container.streams.video[0]
        return sum(1 for packet in container.demux(stream) if packet.size)
    except Exception as err:  # PyAV raises many error types for a damaged file
        raise InputError(
            f"{path}: cannot read its packets ({type(err).__name__}: {err}); re-encode or remove it"
        ) from err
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


LOOKAHEAD_FRAMES = 3  # frames decoded past the last wanted time, so that reordered timestamps can be repaired


def _decode_window(container, stream, seek_sec: float | None, last_sec: float):
    """Decode from the keyframe at or before ``seek_sec`` (None: from the first frame, no seek) until
    LOOKAHEAD_FRAMES frames past ``last_sec`` (``inf``: to the end). Returns (frames, times in seconds).

    Frames leave the decoder in presentation order, so their true timestamps increase. Some files (AVI with
    packed B-frames, e.g. mmaction2's test.avi) attach the timestamps in decode order (1, 2, 4, 3, 5, 7, 6, ...):
    sorting the timestamps of the window and assigning them in output order repairs that, and is a no-op for
    correct files. The lookahead makes the repair exact up to the last wanted frame.
    """
    start_pts = stream.start_time or 0
    time_base = stream.time_base
    if seek_sec is not None:
        container.seek(start_pts + max(int(seek_sec / time_base), 0), stream=stream, backward=True, any_frame=False)
    frames, pts_list, after = [], [], 0
    for frame in container.decode(stream):
        pts = frame.pts if frame.pts is not None else frame.dts
        if pts is None:
            continue
        frames.append(frame)
        pts_list.append(pts)
        if (pts - start_pts) * time_base >= last_sec:
            after += 1
            if after > LOOKAHEAD_FRAMES:
                break
    secs = [float((pts - start_pts) * time_base) for pts in sorted(pts_list)]
    return frames, secs


def _pick_nearest(frames: list, secs: list[float], wanted: list[float], tol_sec: float) -> list:
    """For each wanted time, the frame whose time is nearest (ties to the earlier); None past the end + tol."""
    out = []
    for w in wanted:
        j = int(np.searchsorted(secs, w))  # secs[j-1] < w <= secs[j]
        if j == len(secs):
            out.append(frames[-1] if secs and w - secs[-1] <= tol_sec else None)
        elif j > 0 and w - secs[j - 1] <= secs[j] - w:
            out.append(frames[j - 1])
        else:
            out.append(frames[j])
    return out


def read_frames_at(
    path: str | os.PathLike, times_sec: Sequence[float], folder_fps: float = DEFAULT_FOLDER_FPS, seek: bool = True
) -> np.ndarray:
    """Frames nearest to the given times (seconds from the stream start), in the order asked: ``np.uint8 T H W 3``.

    Seeks to the keyframe before min(times_sec) and decodes forward to max(times_sec) (plus a few frames).
    ``seek=False`` decodes the whole video from its first frame instead: the naive reference (benchmarks,
    tests), same result.
    Raises InputError for an unreadable video or a time beyond its end.
    """
    path = Path(path)
    times = [float(t) for t in times_sec]
    if not times:
        raise ValueError("read_frames_at needs at least one time")
    if path.is_dir():
        return _read_folder_at(path, times, folder_fps)
    container = _open(path)
    try:
        stream = container.streams.video[0]
        fps = _stream_fps(stream) or DEFAULT_FOLDER_FPS
        tol = 1.5 / fps  # the frame count of a container can be off by one
        first, last = min(times), max(times)
        try:
            # seek a frame before the first time: the nearest frame may lie up to half a frame earlier
            seek_sec = max(first - 1.0 / fps, 0.0) if seek else None
            frames, secs = _decode_window(container, stream, seek_sec, last if seek else math.inf)
            if seek_sec is not None and seek_sec > 0 and (not secs or secs[0] > first + 0.5 / fps):
                # the demuxer landed after the wanted time (it can with B-frames): decode from the start instead
                frames, secs = _decode_window(container, stream, 0.0, last)
        except Exception as err:
            raise InputError(f"{path}: decoding failed ({type(err).__name__}: {err}); re-encode or remove it") from err
        picked = _pick_nearest(frames, secs, times, tol)
        if any(f is None for f in picked):
            raise InputError(
                f"{path}: no frame at {last:.3f} s (the video ends at "
                f"{secs[-1] if secs else 0:.3f} s); check the clip length against the duration"
            )
        # threads=1: swscale's own thread pool deadlocks in DataLoader workers forked after a decode; workers
        # already run in parallel. Each distinct frame is converted once.
        rgb = {id(f): f.to_ndarray(format="rgb24", threads=1) for f in picked}
        return np.stack([rgb[id(f)] for f in picked])  # T H W 3
    finally:
        container.close()


def read_video(
    path: str | os.PathLike, folder_fps: float = DEFAULT_FOLDER_FPS, max_frames: int | None = None
) -> tuple[np.ndarray, float]:
    """Every frame of a video, or its first `max_frames` (decoding stops there): (``np.uint8 T H W 3``, fps)."""
    path, max_frames = input_path(path), frame_limit(max_frames)
    if path.is_dir():
        frames = list_frames(path)
        if not frames:
            raise InputError(f"{path}: frame folder holds no images; add frames or remove it")
        count = min(len(frames), max_frames or len(frames))
        return _read_folder_at(path, [i / folder_fps for i in range(count)], folder_fps), float(folder_fps)
    container = _open(path)
    try:
        stream = container.streams.video[0]
        try:
            decoded = (f.to_ndarray(format="rgb24", threads=1) for f in container.decode(stream))
            frames = list(one_size(itertools.islice(decoded, max_frames), path))
        except InputError:
            raise
        except Exception as err:
            raise InputError(f"{path}: decoding failed ({type(err).__name__}: {err}); re-encode or remove it") from err
        if not frames:
            raise InputError(f"{path}: video holds no frames; remove it")
        return np.stack(frames), _stream_fps(stream)
    finally:
        container.close()


def read_video_limited(
    path: str | os.PathLike,
    folder_fps: float = DEFAULT_FOLDER_FPS,
    max_frames: int | None = None,
    max_side: int | None = None,
) -> tuple[np.ndarray, float]:
    """The first `max_frames` frames of a video (``np.uint8 T H W 3``; decoding stops there), the longer side
    resized (area) to at most `max_side`, and its fps (a frame folder's `folder_fps`): the input of
    `vidcolor colorize` / `embed-pca` / `track-points` and the API's whole-video calls."""
    path, max_frames = input_path(path), frame_limit(max_frames)
    if not path.exists():
        raise InputError(f"{path}: no such video or frame folder; pass video=PATH")
    frames, fps = read_video(path, folder_fps=float(folder_fps), max_frames=max_frames)
    if max_side and max(frames.shape[1:3]) > int(max_side):
        s = int(max_side) / max(frames.shape[1:3])
        size = (max(1, round(frames.shape[2] * s)), max(1, round(frames.shape[1] * s)))  # (W, H) for cv2
        frames = np.stack([cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in frames])
    return frames, fps or float(folder_fps)


def iter_video(
    path: str | os.PathLike, folder_fps: float = DEFAULT_FOLDER_FPS, max_frames: int | None = None
) -> Iterator[np.ndarray]:
    """The frames of a video one at a time, ``np.uint8 H W 3`` each (streaming: memory does not grow with the
    length). The same frames as `read_video`. Raises InputError for a missing, unreadable or empty video, a
    frame that fails to decode, or frame images of different sizes."""
    path, max_frames = input_path(path), frame_limit(max_frames)
    if not path.exists():
        raise InputError(f"{path}: does not exist; give the path of a video file or of a folder of frames")
    count = 0
    if path.is_dir():
        names = list_frames(path)
        if not names:
            raise InputError(f"{path}: frame folder holds no images; add frames or remove it")
        first_shape: tuple[int, ...] = ()
        for name in names[:max_frames]:
            frame = _read_image(name)  # H W 3
            if count and frame.shape != first_shape:
                raise InputError(
                    f"{name}: frame is {frame.shape[1]}x{frame.shape[0]}, the first is "
                    f"{first_shape[1]}x{first_shape[0]}; resize the frames to one size"
                )
            first_shape = frame.shape
            count += 1
            yield frame
        return
    container = _open(path)
    try:
        stream = container.streams.video[0]
        frames = container.decode(stream)
        first_shape = ()
        while max_frames is None or count < max_frames:
            try:
                frame = next(frames, None)
            except Exception as err:
                raise InputError(
                    f"{path}: decoding failed at frame {count} ({type(err).__name__}: {err}); re-encode or remove it"
                ) from err
            if frame is None:
                break
            image = frame.to_ndarray(format="rgb24", threads=1)  # H W 3
            if count and image.shape != first_shape:
                raise InputError(
                    f"{path}: frame {count} is {image.shape[1]}x{image.shape[0]}, the first is "
                    f"{first_shape[1]}x{first_shape[0]}; re-encode the video at one size"
                )
            first_shape = image.shape
            count += 1
            yield image
        if not count:
            raise InputError(f"{path}: video holds no frames; remove it")
    finally:
        container.close()


def iter_timed_frames(
    path: str | os.PathLike, folder_fps: float = DEFAULT_FOLDER_FPS
) -> Iterator[tuple[float, np.ndarray]]:
    """``(time_sec, np.uint8 H W 3)`` for every frame of a video in presentation order, times as `read_frames_at`
    reads them (seconds from the first frame's timestamp; a frame folder: ``i / folder_fps``). Timestamps attached
    in decode order (see `_decode_window`) are repaired the same way, over a window of LOOKAHEAD_FRAMES frames.
    Raises InputError for a missing, unreadable or empty video, or one that fails to decode."""
    path = Path(path)
    if path.is_dir():
        for i, frame in enumerate(iter_video(path, folder_fps)):
            yield i / float(folder_fps), frame
        return
    container = _open(path)
    try:
        stream = container.streams.video[0]
        start_pts, time_base = stream.start_time or 0, stream.time_base
        pending, stamps, count = deque(), [], 0
        frames = container.decode(stream)
        while True:
            try:
                frame = next(frames, None)
            except Exception as err:
                raise InputError(
                    f"{path}: decoding failed at frame {count} ({type(err).__name__}: {err}); re-encode or remove it"
                ) from err
            if frame is not None:
                pts = frame.pts if frame.pts is not None else frame.dts
                if pts is None:
                    continue
                pending.append(frame)
                heapq.heappush(stamps, pts)
            while pending and (frame is None or len(pending) > LOOKAHEAD_FRAMES):
                count += 1
                t = float((heapq.heappop(stamps) - start_pts) * time_base)
                yield t, pending.popleft().to_ndarray(format="rgb24", threads=1)  # H W 3
            if frame is None:
                break
        if not count:
            raise InputError(f"{path}: video holds no frames; remove it")
    finally:
        container.close()


class VideoWriter:
    """Write RGB frames ``np.uint8 H W 3`` to a video one at a time (PyAV), atomically: the file appears under its
    name only when the `with` block ends without error (a failed or interrupted write leaves no file there).

        with VideoWriter(path, fps) as out:
            for frame in frames:
                out.write(frame)

    The size is taken from the first frame. Odd sizes use yuv444p with libx264 (yuv420p needs even sizes); mpeg4
    needs even sizes. `write_video` is this over an array.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        fps: float,
        codec: str = "libx264",
        crf: int = 18,
        preset: str | None = None,
        threads: int | None = None,
        gop: int | None = None,
        options: dict[str, str] | None = None,
    ):
        """preset: libx264's speed preset (None: its default, "medium"; "veryfast" encodes 3-4x faster).
        threads: encoder threads (None: FFmpeg's choice; its frame-threaded libx264 is not bit-reproducible on a
        loaded machine, measured: 3 distinct encodings of 60 of the same frames; 1: the same bytes every time).
        gop: frames between keyframes at most (None: the encoder's default, 250 for libx264); options: more
        libx264 options (e.g. ``{"tune": "fastdecode"}``)."""
        self.path, self.fps, self.codec, self.crf, self.preset = Path(path), fps, codec, crf, preset
        self.threads, self.gop, self.options = threads, gop, dict(options or {})
        self.frames = 0
        self._atomic = self._container = self._stream = None

    def __enter__(self) -> VideoWriter:
        remove_stale(self.path)  # a killed run's half-written video
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        return self

    def write(self, image: np.ndarray) -> None:
        import av

        image = np.asarray(image)
        if image.ndim != 3 or image.shape[-1] != 3 or image.dtype != np.uint8:
            raise InputError(f"{self.path}: VideoWriter needs uint8 H W 3 frames, got {image.dtype} {image.shape}")
        h, w, _ = image.shape
        if self._stream is None:
            odd = h % 2 or w % 2
            if odd and self.codec != "libx264":
                raise InputError(
                    f"{self.path}: codec {self.codec} needs even width and height, got {w}x{h}; crop or pad the frames"
                )
            try:
                self._container = av.open(str(self._tmp), mode="w")
            except OSError as err:
                raise self._cannot_write(err) from err
            stream = self._container.add_stream(self.codec, rate=Fraction(self.fps).limit_denominator(1001))
            stream.width, stream.height = w, h
            stream.pix_fmt = "yuv444p" if odd else "yuv420p"
            if self.threads is not None:
                stream.codec_context.thread_count = int(self.threads)
            if self.gop is not None:
                stream.codec_context.gop_size = int(self.gop)
            if self.codec == "libx264":
                stream.options = {
                    "crf": str(self.crf),
                    **({"preset": self.preset} if self.preset else {}),
                    **{k: str(v) for k, v in self.options.items()},
                }
            else:
                stream.bit_rate = 8_000_000
            self._stream = stream
        elif (h, w) != (self._stream.height, self._stream.width):
            raise InputError(
                f"{self.path}: frame {self.frames} is {w}x{h}, the video is "
                f"{self._stream.width}x{self._stream.height}; give frames of one size"
            )
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
        try:
            self._container.mux(self._stream.encode(frame))
        except OSError as err:  # a full disk while the file grows (PyAV's errors are OSErrors)
            raise self._cannot_write(err) from err
        self.frames += 1

    def _cannot_write(self, err: OSError) -> WriteError:
        return WriteError(
            f"{self.path}: cannot write ({err.strerror or err}); free space, fix the folder's "
            "permissions or choose another output path"
        )

    def __exit__(self, exc_type, exc, tb):
        try:
            if self._container is not None:
                try:
                    if exc_type is None:
                        self._container.mux(self._stream.encode())  # flush the encoder
                except OSError as err:
                    raise self._cannot_write(err) from err
                finally:
                    self._container.close()
            if exc_type is None and not self.frames:
                raise InputError(f"{self.path}: no frames to write")
        except BaseException as err:  # a failed flush or close: the temporary file is removed, the error told
            if not self._atomic.__exit__(type(err), err, err.__traceback__):
                raise
            return False
        return self._atomic.__exit__(exc_type, exc, tb)  # rename on success; remove the temporary file on error


def write_video(
    path: str | os.PathLike,
    frames: np.ndarray,
    fps: float,
    codec: str = "libx264",
    crf: int = 18,
    preset: str | None = None,
    threads: int | None = None,
    gop: int | None = None,
    options: dict[str, str] | None = None,
) -> Path:
    """Write ``np.uint8 T H W 3`` RGB frames with PyAV (atomic, through `VideoWriter`). Odd sizes use yuv444p with
    libx264 (yuv420p needs even sizes); mpeg4 needs even sizes."""
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise InputError(f"{path}: write_video needs uint8 T H W 3 frames, got {frames.dtype} {frames.shape}")
    t, h, w, _ = frames.shape
    if (h % 2 or w % 2) and codec != "libx264":
        raise InputError(f"{path}: codec {codec} needs even width and height, got {w}x{h}; crop or pad the frames")
    with VideoWriter(path, fps, codec, crf, preset, threads, gop, options) as out:
        for image in frames:
            out.write(image)
    return Path(path)
