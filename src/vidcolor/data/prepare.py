"""Re-encode a Kinetics-style tree for training (`vidcolor prepare-videos`): smaller frames, short GOPs, no audio.

``<src>/<split>/<class>/<video>`` -> ``<out>/<split>/<class>/<name>.mp4`` (H.264, short side `short_side` px at
most, aspect kept, a keyframe every `gop` frames, the frame rate kept or set to `fps`, audio dropped), so that
``data.root=<out>`` takes the copy as it is. A clip of 4 frames then decodes from a near keyframe at a third of the
pixels: the loader's speed on the copy is what a GPU needs (docs/GPU.md).

Each video is written to a temporary name and renamed when whole (`io.video.VideoWriter`): a rerun skips the
videos already there and redoes only the rest, and an interrupted run leaves nothing under a final name (the
temporary files of a killed run are removed by the next). Videos that cannot be read are counted and listed,
never fatal; a run that prepared nothing because its outputs could not be written (a full disk, permissions) is
one error. Settings are checked before any work. ``<out>/prepare.json`` holds the settings (a rerun with other
settings into a folder holding prepared videos is refused, as is one into a folder holding prepared videos but
no readable prepare.json) and, at the end, the report. Workers die with the process that started them (a killed
run leaves no worker renaming videos after it; Linux).
"""

# Function-local imports: torch and tqdm only in the worker processes that need them.

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from vidcolor import options
from vidcolor.data.index import find_videos
from vidcolor.errors import InputError, WriteError
from vidcolor.io.atomic import check_apart, writable_dir, write_strict_json
from vidcolor.io.video import DEFAULT_FOLDER_FPS, VideoWriter, iter_timed_frames, probe

MANIFEST = "prepare.json"
X264_PRESETS = (
    "ultrafast",
    "superfast",
    "veryfast",
    "faster",
    "fast",
    "medium",
    "slow",
    "slower",
    "veryslow",
    "placebo",
)
X264_TUNES = ("film", "animation", "grain", "stillimage", "fastdecode", "zerolatency", "psnr", "ssim")


@dataclass(frozen=True)
class PrepareSettings:
    """How each video is re-encoded (stored in ``<out>/prepare.json``)."""

    short_side: int = 256  # px; smaller videos keep their size (never upscaled)
    fps: float | None = None  # None: the source's frame rate
    gop: int = 6  # frames between keyframes at most
    crf: int = 20  # libx264 quality (lower: better, larger)
    preset: str = "veryfast"  # libx264 speed preset
    tune: str | None = "fastdecode"  # libx264 tune (fastdecode: no CABAC / deblocking, decodes faster)
    folder_fps: float = DEFAULT_FOLDER_FPS  # the rate of frame-folder videos

    def __post_init__(self):
        """Every value checked on construction, before any work (one InputError naming it)."""
        options.integer("short_side", self.short_side, minimum=2)
        options.number("fps", self.fps, above=0, none=True)
        options.integer("gop", self.gop, minimum=1)
        options.integer("crf", self.crf, minimum=0, maximum=51)
        options.choice("preset", self.preset, X264_PRESETS)
        options.choice("tune", self.tune, X264_TUNES, none=True)
        options.number("folder_fps", self.folder_fps, above=0)


@dataclass
class PrepareReport:
    """What a run did: videos written, skipped (already there), failed ``(source, reason)``; seconds of video
    written and the run's wall time."""

    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    cannot_write: list[str] = field(default_factory=list)  # of failed: the output could not be written (the machine)
    video_sec: float = 0.0
    wall_sec: float = 0.0

    def summary(self) -> str:
        return (
            f"{len(self.done)} prepared ({self.video_sec:.0f} s of video in {self.wall_sec:.1f} s), "
            f"{len(self.skipped)} already there, {len(self.failed)} failed"
        )


def scaled_size(width: int, height: int, short_side: int) -> tuple[int, int]:
    """``(W, H)`` with the short side at most `short_side` (aspect kept, never upscaled), both even (yuv420p)."""
    s = min(1.0, short_side / min(width, height))
    return max(2, 2 * round(width * s / 2)), max(2, 2 * round(height * s / 2))


def resampled(timed: Iterable[tuple[float, np.ndarray]], fps: float) -> Iterator[np.ndarray]:
    """Frames at times ``i / fps`` (i = 0, 1, ...): for each, the input frame nearest in time (ties to the earlier),
    up to the end of the last input frame (half an input interval after it); at the input's own constant rate,
    every frame once."""
    i, prev, half_sec = 0, None, 0.0
    for t, frame in timed:
        if prev is not None:
            half_sec = (t - prev[0]) / 2
            while i / fps <= prev[0] + half_sec:
                yield prev[1]
                i += 1
        prev = (t, frame)
    if prev is not None:  # the last frame, until half its input interval after its time
        while i == 0 or i / fps < prev[0] + half_sec:
            yield prev[1]
            i += 1


def output_name(video: Path) -> str:
    """The prepared file's name: mp4 sources keep theirs, others ``<stem>.mp4`` (a frame folder ``<name>.mp4``),
    or ``<name>.mp4`` when another source of the same folder already has that stem (test.avi beside test.mp4)."""
    if video.is_file() and video.suffix.lower() == ".mp4":
        return video.name
    siblings = {p.stem for p in video.parent.iterdir() if p != video and not p.name.startswith(".")}
    stem = video.name if video.is_dir() else video.stem
    return f"{video.name}.mp4" if stem in siblings else f"{stem}.mp4"


def prepare_video(src: str | os.PathLike, dst: str | os.PathLike, settings: PrepareSettings) -> float:
    """Re-encode one video (see the module doc); returns the seconds of video written. InputError if the source
    cannot be read (nothing is left under `dst` then)."""
    src, dst = Path(src), Path(dst)
    info = probe(src, settings.folder_fps)
    fps = float(settings.fps or info.fps)
    size_wh = scaled_size(info.width, info.height, settings.short_side)
    options = {"tune": settings.tune} if settings.tune else {}
    # one encoder thread: the videos are encoded in parallel, one per process
    with VideoWriter(
        dst, fps, crf=settings.crf, preset=settings.preset, threads=1, gop=settings.gop, options=options
    ) as out:
        for frame in resampled(iter_timed_frames(src, settings.folder_fps), fps):
            if frame.shape[1::-1] != size_wh:
                frame = cv2.resize(frame, size_wh, interpolation=cv2.INTER_AREA)  # H' W' 3
            out.write(frame)
    return out.frames / fps


def _prepare_job(src: str, dst: str, settings: PrepareSettings) -> tuple[str, float | None, str | None, bool]:
    """A worker's task: (source, seconds written or None, the reason it failed or None, whether the output could
    not be written: a reason of the machine, not of the source)."""
    import torch

    torch.set_num_threads(1)
    cv2.setNumThreads(1)  # a spawned worker: safe here (no fork after OpenCV use)
    try:
        return src, prepare_video(src, dst, settings), None, False
    except WriteError as err:
        return src, None, str(err), True
    except InputError as err:
        return src, None, str(err), False
    except OSError as err:  # the disk or the folder, outside the writers' own checks
        return src, None, f"{dst}: cannot write ({err.strerror or type(err).__name__})", True


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """A worker's initializer: the kernel kills it (SIGKILL) when the process that started it dies, so that a
    killed run leaves no worker encoding and renaming videos after it (Linux: prctl PR_SET_PDEATHSIG; elsewhere
    a no-op); a worker whose parent is already gone exits at once."""
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):  # no prctl (not Linux)
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent_pid:
        os._exit(1)


def plan(src_root: Path, out_root: Path) -> list[tuple[Path, Path]]:
    """``(source, destination)`` for every video of every split of `src_root` (``<split>/<class>/<video>``)."""
    jobs = []
    for split in sorted(p for p in src_root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for video in find_videos(split):
            rel = video.relative_to(src_root)
            jobs.append((video, out_root / rel.parent / output_name(video)))
    return jobs


def remove_partials(out_root: Path) -> int:
    """Remove the temporary files a killed run left (``.<stem>.tmp-<pid>.mp4``, never a final name)."""
    stale = [p for p in out_root.glob("*/*/.*.tmp-*") if p.is_file()]
    for p in stale:
        p.unlink()
    return len(stale)


def prepared_videos(out_root: Path) -> list[Path]:
    """The prepared videos already under `out_root` (``<split>/<class>/<name>.mp4``, temporaries aside)."""
    return sorted(p for p in out_root.glob("*/*/*.mp4") if p.is_file() and not p.name.startswith("."))


def _check_manifest(out_root: Path, settings: PrepareSettings) -> None:
    """Refuse to add videos made with `settings` to a folder holding videos made with other ones, or holding
    videos but no readable record of their settings; then record `settings` (they are valid: checked on
    construction)."""
    path = out_root / MANIFEST
    old = None
    if path.is_file():
        try:
            old = json.loads(path.read_text()).get("settings")
        except (OSError, ValueError, AttributeError):
            old = None
    prepared = prepared_videos(out_root)
    if prepared and not isinstance(old, dict):
        state = "unreadable" if path.exists() else "missing"
        raise InputError(
            f"{path}: {state}, but {out_root} holds {len(prepared)} prepared video(s) (e.g. "
            f"{prepared[0].relative_to(out_root)}) whose settings it recorded; restore it, or give "
            "another out= (or remove those videos)"
        )
    if prepared and old != asdict(settings):
        raise InputError(
            f"{path}: this folder was prepared with other settings ({old}); keep them or choose another out="
        )
    write_strict_json(path, {"settings": asdict(settings)})


def prepare_tree(
    src_root: str | os.PathLike,
    out_root: str | os.PathLike,
    settings: PrepareSettings | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> PrepareReport:
    """Re-encode every video of a Kinetics-style tree in parallel (`workers` processes; None: every core),
    skipping those already prepared. Returns the report (also written to ``<out>/prepare.json``)."""
    from tqdm import tqdm

    settings = settings or PrepareSettings()
    src_root, out_root = Path(src_root).resolve(), Path(out_root).resolve()
    if not src_root.is_dir():
        raise InputError(f"{src_root}: no such folder; give src=<root> holding <split>/<class>/<video>")
    check_apart(out_root, {"src": src_root})
    jobs = plan(src_root, out_root)
    if not jobs:
        raise InputError(f"{src_root}: no videos found; expected <root>/<split>/<class>/<video>")
    writable_dir(out_root)
    _check_manifest(out_root, settings)
    remove_partials(out_root)
    report, t0 = PrepareReport(), time.perf_counter()
    todo = []
    for src, dst in jobs:
        if dst.is_file():
            report.skipped.append(str(src))
        else:
            todo.append((src, dst))
    workers = max(1, min(int(workers or os.cpu_count() or 1), max(len(todo), 1)))
    bar = tqdm(total=len(jobs), initial=len(report.skipped), unit="video", disable=not progress, desc="prepare-videos")
    try:
        if workers == 1:
            results = (_prepare_job(str(s), str(d), settings) for s, d in todo)
            _collect(results, report, bar)
        else:
            with ProcessPoolExecutor(
                workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=die_with_parent,
                initargs=(os.getpid(),),
            ) as pool:
                futures = [pool.submit(_prepare_job, str(s), str(d), settings) for s, d in todo]
                _collect((f.result() for f in as_completed(futures)), report, bar)
    finally:
        bar.close()
    report.wall_sec = time.perf_counter() - t0
    report.done.sort()
    report.failed.sort()
    if not report.done and report.cannot_write:  # nothing made, because of the machine: the run failed
        first = next(reason for src, reason in report.failed if src in report.cannot_write)
        with contextlib.suppress(InputError):  # the same full disk: the line below says it
            write_strict_json(out_root / MANIFEST, {"settings": asdict(settings), "report": asdict(report)})
        raise WriteError(
            f"prepared nothing: {len(report.cannot_write)} of {len(todo)} videos could not be written: {first}"
        )
    write_strict_json(out_root / MANIFEST, {"settings": asdict(settings), "report": asdict(report)})
    return report


def _collect(results, report: PrepareReport, bar) -> None:
    for src, seconds, error, cannot_write in results:
        if error is None:
            report.done.append(src)
            report.video_sec += seconds
        else:
            report.failed.append((src, error))
            if cannot_write:
                report.cannot_write.append(src)
        bar.update(1)
