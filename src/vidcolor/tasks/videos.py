"""Track whole videos to folders, frame by frame: decode -> embed -> propagate -> write (`vidcolor track`, the API's
`Model.track_to`, the app).

One video (`track_video`): frames are decoded one at a time (`io.video.iter_video`), the tracker's `stream` yields
each frame's mask as soon as it exists (the propagator holds only its context), and the writers consume them at
once: `masks/<name>.png` palette PNGs go into a temporary folder renamed to `masks/` at the end, `overlay.mp4` is
encoded as frames come (`io.video.VideoWriter`, atomic), and `strip.png` keeps only its three tiles. Peak memory
does not depend on the video's length; an error anywhere leaves no output under a final name (masks/ whole or
absent).

Many videos (`find_jobs`, `track_folder`): a DAVIS root (`JPEGImages/480p/<seq>/`, first-frame masks
`Annotations/480p/<seq>/<first frame>.png`) or a folder of videos each with its first-frame mask beside it
(`<name>.mp4` + `<name>.png`; also avi/mkv/webm/mov and frame folders `<name>/`). Each video's outputs are written
into a temporary folder renamed to `<out>/<name>/` with a `done.json` marker written last, holding the run's
settings: a rerun skips the videos finished with the same settings, stops (one line naming the setting) at those
finished with other settings unless told `overwrite=true` (then redoes them), and a bad video is reported and the
rest go on.
"""

# Function-local imports: tqdm only when a progress bar is shown.

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError, VidcolorError
from vidcolor.io.atomic import atomic_dir, atomic_path, finite_or_none, write_strict_json
from vidcolor.io.davis import VOID_ID, split_void, write_result
from vidcolor.io.images import read_label_png, write_rgb
from vidcolor.io.video import VIDEO_EXTS, VideoWriter, frame_limit, input_path, iter_video, list_frames, probe
from vidcolor.tasks.annotations import annotation_files, as_annotations, suggest_frames
from vidcolor.viz.overlay import OVERLAY_PRESET, overlay, strip_indices
from vidcolor.viz.tiles import join_tiles

log = logging.getLogger(__name__)

DONE_MARKER = "done.json"  # written last into each video's folder by `track_folder`
STAGES = ("decode", "input", "embed", "propagate", "upsample", "write")


def progress_bar(items, enabled: bool, desc: str, **kwargs):
    """`items` under a tqdm bar named `desc` when enabled (kwargs: total, leave, ...), else `items` itself."""
    if not enabled:
        return items
    from tqdm.auto import tqdm  # only when a bar is shown

    return tqdm(items, desc=desc, **kwargs)


# ---------------------------------------------------------------------------------------------------------------
# One video
# ---------------------------------------------------------------------------------------------------------------


@dataclass
class VideoJob:
    """One video to track: its frames (file or frame folder), its first-frame mask, its output names."""

    name: str
    video: Path
    mask: Path
    frame_names: list[str] | None = None  # output mask names (DAVIS: the frame stems); None: 00000, ...


@dataclass
class OpenedVideo:
    """A video checked against its first-frame mask, ready to stream."""

    video: Path
    fps: float
    num_frames: int  # the container's count (mp4, frame folders: exact)
    mask: np.ndarray = field(repr=False)  # uint8 H W object ids, void as background: the first given
    annotations: dict[int, np.ndarray] = field(default_factory=dict, repr=False)  # t -> uint8 H W, every given one

    def __post_init__(self):
        if not self.annotations:
            self.annotations = {0: self.mask}


def read_first_mask(mask_path, size_hw: tuple[int, int]) -> np.ndarray:
    """The first-frame mask ``uint8 H W`` as the scorer reads it (255 = void -> background), checked: the video's
    size (before decoding: a PNG claiming 20000x20000 pixels is refused unread), at least one object
    (`check_first_mask`)."""
    return check_first_mask(read_label_png(mask_path, size_hw), size_hw, mask_path)


def first_mask(mask, size_hw: tuple[int, int]) -> np.ndarray:
    """A first-frame mask given as a PNG path (`read_first_mask`) or an array of ids (`check_first_mask`),
    checked against the video's size."""
    if isinstance(mask, np.ndarray):
        return check_first_mask(mask, size_hw)
    return read_first_mask(mask, size_hw)


def check_first_mask(
    mask: np.ndarray, size_hw: tuple[int, int], mask_path="first mask", require_object: bool = True
) -> np.ndarray:
    """A first-frame mask of object ids (``int H W``, 0..255) checked as `vidcolor track` checks it: the video's
    size, at least one object (unless not `require_object`: a correction on a later frame may show none); 255
    (DAVIS void) becomes background. Returns ``uint8 H W``; `mask_path` names it in the one-line InputError."""
    mask = np.asarray(mask)
    if mask.ndim != 2 or not (np.issubdtype(mask.dtype, np.integer) or mask.dtype == bool):
        raise InputError(f"{mask_path}: a first-frame mask is H W integer object ids, got {mask.dtype} {mask.shape}")
    if mask.size and (int(mask.min()) < 0 or int(mask.max()) > 255):
        raise InputError(
            f"{mask_path}: object ids must lie in 0..255 (255 = void), got {int(mask.min())}..{int(mask.max())}"
        )
    mask = mask.astype(np.uint8, copy=False)
    if mask.shape != tuple(size_hw):
        raise InputError(
            f"{mask_path}: mask is {mask.shape[1]}x{mask.shape[0]} but the video is "
            f"{size_hw[1]}x{size_hw[0]}; give the first frame's mask at the video's size"
        )
    if require_object and not (mask[mask != VOID_ID] > 0).any():
        raise InputError(f"{mask_path}: mask has no object (all background); label at least one object id > 0")
    mask, void = split_void(mask)  # DAVIS void: not an object (it would become 255 label channels)
    if void.any():
        log.info("%s: %d void (255) pixels treated as background", mask_path, int(void.sum()))
    return mask


def read_annotations(annotations, size_hw: tuple[int, int]) -> dict[int, np.ndarray]:
    """Masks given on any frames, checked as the first-frame mask is (`check_first_mask`; the first of them must
    show an object, later ones may be empty): a folder of PNGs named by frame index (`annotation_files`) or a
    mapping ``{frame index: PNG path or int H W ids}``. Returns ``{t: uint8 H W}`` sorted by frame."""
    if isinstance(annotations, Mapping):
        given = as_annotations({t: 0 for t in annotations})
        items = {t: annotations[t] for t in given}
    else:
        items = annotation_files(input_path(annotations))
    out = {}
    for i, (t, mask) in enumerate(sorted(items.items())):
        if isinstance(mask, (str, os.PathLike)):
            out[t] = check_first_mask(read_label_png(mask), size_hw, mask, require_object=i == 0)
        else:
            out[t] = check_first_mask(np.asarray(mask), size_hw, f"mask of frame {t}", require_object=i == 0)
    return out


def open_video(
    video, mask_path, folder_fps: float = 30.0, max_frames: int | None = None, annotations=None
) -> OpenedVideo:
    """Probe a video and read its first-frame mask (before any model work): one InputError for a missing or
    unreadable video or a bad mask. mask_path: a PNG (`read_first_mask`) or an array of ids (`check_first_mask`);
    annotations (optional): masks of other frames, a folder of PNGs named by frame index or ``{t: PNG or
    array}`` (`read_annotations`); mask_path may then be None when they give frame 0."""
    video, max_frames = input_path(video), frame_limit(max_frames)
    if not video.exists():
        raise InputError(
            f"{video}: does not exist; give a video file, a folder of frames, a folder of videos or a DAVIS root"
        )
    info = probe(video, folder_fps=folder_fps)
    size_hw = (info.height, info.width)
    given = read_annotations(annotations, size_hw) if annotations is not None else {}
    if mask_path is not None:
        if 0 in given:
            raise InputError(f"{mask_path}: frame 0 is given twice (mask= and the annotations); give it once")
        given = {0: first_mask(mask_path, size_hw), **given}
    if not given:
        raise InputError(f"{video}: give the first frame's mask (mask=PATH) or masks of frames (annotations=DIR)")
    num_frames = min(info.num_frames, max_frames) if max_frames else info.num_frames
    if max(given) >= num_frames:
        raise InputError(
            f"annotations: a mask of frame {max(given)} is given, {video.name} has {num_frames} "
            "frames (frames count from 0)"
        )
    given = dict(sorted(given.items()))
    return OpenedVideo(video, info.fps, num_frames, next(iter(given.values())), given)


def timed(items: Iterable, times: dict[str, float], stage: str) -> Iterator:
    """Yield from `items`, adding the seconds spent getting each item to ``times[stage]``."""
    items = iter(items)
    while True:
        t0 = time.perf_counter()
        item = next(items, None)
        times[stage] = times.get(stage, 0.0) + time.perf_counter() - t0
        if item is None:
            return
        yield item


def check_masks_folder(out, overwrite: bool = False) -> None:
    """A track run replaces ``out/masks/`` whole: refuse (one InputError, before any work) a masks/ holding files
    this command did not write: anything but PNG files, or PNGs without the overlay.mp4 and strip.png an earlier
    run wrote beside them; `overwrite` replaces it anyway."""
    out = Path(out)
    masks = out / "masks"
    if overwrite or not (masks.exists() or masks.is_symlink()):
        return
    entries = sorted(masks.iterdir()) if masks.is_dir() and not masks.is_symlink() else [masks]
    if not entries:
        return
    ours = (
        masks.is_dir()
        and all(p.is_file() and p.suffix == ".png" for p in entries)
        and (out / "overlay.mp4").is_file()
        and (out / "strip.png").is_file()
    )
    if not ours:
        raise InputError(
            f"{masks}: holds {len(entries)} file(s) this command did not write (e.g. {entries[0].name});"
            " a track run replaces masks/ whole: give another out=, or overwrite=true to replace it"
        )


def write_tracked(
    pairs: Iterable[tuple[np.ndarray, np.ndarray]],
    out,
    fps: float,
    num_frames: int | None = None,
    names: list[str] | None = None,
    times: dict[str, float] | None = None,
    progress: bool = False,
    desc: str = "frames",
    overwrite: bool = False,
) -> int:
    """Consume ``(frame uint8 H W 3, mask uint8 H W)`` pairs as they come: ``out/masks/<name>.png`` (palette PNGs,
    a temporary folder renamed at the end), ``out/overlay.mp4`` (encoded frame by frame), ``out/strip.png``
    (overlays of the first, middle and last frame; the middle is num_frames // 2 when num_frames is known, else
    the strip shows the first and last). Returns the number of frames. Nothing is held but the strip's tiles.
    A masks/ holding files other than an earlier run's is refused unless `overwrite` (`check_masks_folder`)."""
    out = Path(out)
    check_masks_folder(out, overwrite)
    times = {} if times is None else times
    want = set(strip_indices(num_frames)) if num_frames else {0}
    tiles: dict[int, np.ndarray] = {}  # t -> H W 3 overlay
    count = 0
    pairs = progress_bar(pairs, progress, desc, total=num_frames, leave=False)
    with atomic_dir(out / "masks") as masks_tmp, VideoWriter(out / "overlay.mp4", fps, preset=OVERLAY_PRESET) as video:
        for t, (frame, mask) in enumerate(pairs):
            t0 = time.perf_counter()
            write_result(masks_tmp.parent, masks_tmp.name, names[t] if names else f"{t:05d}", mask)
            drawn = overlay(frame, mask)  # H W 3
            video.write(drawn)
            if t in want:
                tiles[t] = drawn
            tiles["last"] = drawn
            count = t + 1
            times["write"] = times.get("write", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    last = tiles.pop("last")
    shown = [tiles[t] for t in sorted(tiles) if t < count - 1] + [last]
    write_rgb(out / "strip.png", join_tiles(shown))
    times["write"] = times.get("write", 0.0) + time.perf_counter() - t0
    return count


Progress = Callable[[int, int | None], None]  # (frames done, frames in all or None); may raise to stop the job


def reported(pairs: Iterable, report: Progress, num_frames: int | None) -> Iterator:
    """`pairs` as they are, `report(done, num_frames)` called before the first and after each one."""
    report(0, num_frames)
    for t, pair in enumerate(pairs):
        yield pair
        report(t + 1, num_frames)


def track_video(
    tracker,
    opened: OpenedVideo,
    out,
    max_frames: int | None = None,
    names: list[str] | None = None,
    times: dict[str, float] | None = None,
    progress: bool | Progress = False,
    desc: str = "frames",
    folder_fps: float = 30.0,
    overwrite: bool = False,
) -> int:
    """Track one opened video with a streaming tracker (``tracker.stream(frames, annotations, num_frames, times,
    reread, confidence)``, reread: a fresh pass over the video for an adaptation that reads ahead) and
    write its outputs into `out` (see `write_tracked`; `overwrite`: replace a masks/ this command did not write,
    which is checked before any frame is read), and, for a tracker that reports its confidence (the
    pointer), ``confidence.csv`` (frame, confidence, given: 1 on the frames given a mask, suggested: the rank of
    the frames `suggest_frames` would have a user fix next) and ``confidence.png``. times (optional) gets seconds
    per stage: decode, input, upsample, write (the tracker's own stages as it reports them). progress: a bar, or a
    `Progress` callback told of each frame (a GUI's; it may raise to stop). Returns the number of frames."""
    times = {} if times is None else times
    check_masks_folder(out, overwrite)
    confidence: list[float] = []
    frames = timed(iter_video(opened.video, folder_fps, max_frames), times, "decode")  # each H W 3
    pairs = tracker.stream(
        frames,
        opened.annotations,
        num_frames=opened.num_frames,
        times=times,
        reread=lambda: iter_video(opened.video, folder_fps, max_frames),
        confidence=confidence,
    )
    if callable(progress):
        pairs, progress = reported(pairs, progress, opened.num_frames), False
    count = write_tracked(pairs, out, opened.fps, opened.num_frames, names, times, progress, desc, overwrite)
    if confidence:
        write_confidence(out, confidence, list(opened.annotations))
    return count


SUGGESTED = 3  # frames to fix next marked in confidence.csv / confidence.png


def write_confidence(out, confidence: list[float], annotated: list[int]) -> list[int]:
    """``out/confidence.csv`` and ``out/confidence.png`` (`viz.plots.plot_confidence`); returns the suggested
    frames, best first."""
    from vidcolor.viz.plots import plot_confidence

    suggested = suggest_frames(confidence, SUGGESTED, annotated)
    rank = {t: i + 1 for i, t in enumerate(suggested)}
    lines = ["frame,confidence,given,suggested"]
    lines += [
        f"{t},{'' if c != c else f'{c:.4f}'},{int(t in annotated)},{rank.get(t, '')}" for t, c in enumerate(confidence)
    ]
    with atomic_path(Path(out) / "confidence.csv") as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    plot_confidence(confidence, Path(out) / "confidence.png", annotated, suggested)
    return suggested


def read_suggested(out) -> list[int]:
    """The suggested frames of ``out/confidence.csv``, best first ([] when there is none)."""
    path = Path(out) / "confidence.csv"
    if not path.is_file():
        return []
    rows = [line.split(",") for line in path.read_text().splitlines()[1:] if line]
    ranked = sorted((int(r[3]), int(r[0])) for r in rows if len(r) > 3 and r[3])
    return [t for _, t in ranked]


# ---------------------------------------------------------------------------------------------------------------
# A folder of videos
# ---------------------------------------------------------------------------------------------------------------


def is_video_folder(path) -> bool:
    """True for a folder of many videos (a DAVIS root; video files or frame folders, with masks beside them) and
    for a folder with nothing to track; False for a frame folder (frame images and nothing else to track)."""
    path = input_path(path)
    if not path.is_dir():
        return False
    if (path / "JPEGImages").is_dir() or not list_frames(path):
        return True
    return any(
        not p.name.startswith(".")
        and ((p.is_file() and p.suffix.lower() in VIDEO_EXTS) or (p.is_dir() and list_frames(p)))
        for p in path.iterdir()
    )


def find_jobs(root, resolution: str = "480p") -> list[VideoJob]:
    """The videos of a folder, sorted by name: a DAVIS root (``JPEGImages/<resolution>/<seq>``, masks
    ``Annotations/<resolution>/<seq>/<first frame>.png``) or videos / frame folders ``<name>[.mp4]`` with a mask
    ``<name>.png`` beside each. A missing folder, a folder with no videos or a video without its mask is one
    InputError (before any work)."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: folder not found; give a DAVIS root or a folder of videos with masks beside them")
    if (root / "JPEGImages").is_dir():
        frames_root, masks_root = root / "JPEGImages" / resolution, root / "Annotations" / resolution
        if not frames_root.is_dir():
            raise InputError(f"{frames_root}: not found; a DAVIS root holds JPEGImages/{resolution}/<sequence>/")
        jobs = []
        for seq in sorted(p for p in frames_root.iterdir() if p.is_dir() and not p.name.startswith(".")):
            names = [p.stem for p in list_frames(seq)]
            if names:
                jobs.append(VideoJob(seq.name, seq, masks_root / seq.name / f"{names[0]}.png", names))
    else:
        jobs = [
            VideoJob(p.stem if p.is_file() else p.name, p, p.with_name(f"{p.stem if p.is_file() else p.name}.png"))
            for p in sorted(root.iterdir())
            if not p.name.startswith(".")
            and ((p.is_file() and p.suffix.lower() in VIDEO_EXTS) or (p.is_dir() and list_frames(p)))
        ]
    if not jobs:
        raise InputError(
            f"{root}: no videos found ({'/'.join(VIDEO_EXTS)} files or frame folders, each with "
            "<name>.png beside it, or a DAVIS JPEGImages/ root)"
        )
    missing = [job for job in jobs if not job.mask.is_file()]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise InputError(
            f"{missing[0].mask}: first-frame mask of {missing[0].video.name} not found{more}; put "
            "each video's first-frame mask beside it as <name>.png"
        )
    dupes = sorted({j.name for j in jobs if sum(k.name == j.name for k in jobs) > 1})
    if dupes:
        raise InputError(
            f"{root}: several videos are named {dupes[0]!r} (e.g. {dupes[0]}.mp4 and {dupes[0]}.avi); "
            "rename one, their outputs would share a folder"
        )
    return jobs


@dataclass
class FolderReport:
    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # finished by an earlier run with the same settings
    failed: dict[str, str] = field(default_factory=dict)  # name -> one-line reason
    redone: list[str] = field(default_factory=list)  # of done: finished before with other settings


NOT_RECORDED = "(not recorded)"


def flat_settings(settings: dict | None, prefix: str = "") -> dict:
    """Settings as done.json stores them (JSON values, NaN -> null), nested dicts flattened to dotted keys."""
    plain = json.loads(json.dumps(finite_or_none(settings or {})))
    flat = {}
    for key, value in plain.items():
        if isinstance(value, dict) and value:
            flat.update(flat_settings(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def settings_differences(old: dict | None, new: dict | None) -> list[tuple[str, object, object]]:
    """The settings (dotted key, old value, new value) in which two done.json settings differ, new keys first."""
    a, b = flat_settings(old), flat_settings(new)
    keys = [*b, *(k for k in a if k not in b)]
    return [
        (k, a.get(k, NOT_RECORDED), b.get(k, NOT_RECORDED))
        for k in keys
        if a.get(k, NOT_RECORDED) != b.get(k, NOT_RECORDED)
    ]


def finished_with_other_settings(jobs: list[VideoJob], out, settings: dict | None) -> dict[str, list[tuple]]:
    """The jobs already finished under `out` (done.json) with settings other than `settings`: name -> the
    differences (key, old, new); an unreadable done.json counts as settings not recorded."""
    changed = {}
    for job in jobs:
        marker = Path(out) / job.name / DONE_MARKER
        if not marker.is_file():
            continue
        try:
            old = json.loads(marker.read_text()).get("settings")
        except (OSError, ValueError, AttributeError):
            old = {"settings": NOT_RECORDED}
        diffs = settings_differences(old, settings)
        if diffs:
            changed[job.name] = diffs
    return changed


def shown_value(value) -> str:
    return json.dumps(value) if value is None or isinstance(value, (bool, list, dict)) else str(value)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def track_folder(
    tracker,
    jobs: list[VideoJob],
    out,
    folder_fps: float = 30.0,
    max_frames: int | None = None,
    progress: bool = False,
    report: Callable[[str], None] = _stderr,
    settings: dict | None = None,
    overwrite: bool = False,
) -> FolderReport:
    """Track every job with one tracker (the model is loaded once) into ``out/<name>/`` (masks/, overlay.mp4,
    strip.png, done.json last), each folder atomically. settings go into done.json. A video finished before with
    the same settings is skipped; one finished with other settings stops the run before any work (one InputError
    naming the first differing setting) unless `overwrite`, which redoes it. A video that fails is reported in
    one line through `report` and the rest go on."""
    out = Path(out)
    result = FolderReport()
    changed = finished_with_other_settings(jobs, out, settings)
    if changed and not overwrite:
        name, diffs = next(iter(changed.items()))
        key, old, new = diffs[0]
        also = f", also {', '.join(k for k, _, _ in diffs[1:4])}{' ...' if len(diffs) > 4 else ''}" if diffs[1:] else ""
        raise InputError(
            f"{out / name / DONE_MARKER}: finished with {key}={shown_value(old)}, this run asks "
            f"{key}={shown_value(new)}{also} ({len(changed)} of {len(jobs)} videos were done with "
            "other settings); rerun with overwrite=true to redo them, or give another out="
        )
    for job in progress_bar(jobs, progress, "videos"):
        dest = out / job.name
        if (dest / DONE_MARKER).is_file() and job.name not in changed:
            result.skipped.append(job.name)
            continue
        start = time.perf_counter()
        try:
            opened = open_video(job.video, job.mask, folder_fps, max_frames)
            with atomic_dir(dest) as tmp:
                count = track_video(
                    tracker,
                    opened,
                    tmp,
                    max_frames,
                    job.frame_names,
                    progress=progress,
                    desc=job.name,
                    folder_fps=folder_fps,
                )
                write_strict_json(
                    tmp / DONE_MARKER,
                    dict(
                        video=str(job.video),
                        mask=str(job.mask),
                        frames=count,
                        seconds=round(time.perf_counter() - start, 2),
                        settings=settings or {},
                    ),
                )
        except KeyboardInterrupt:
            raise
        except Exception as err:  # noqa: BLE001 - one bad video must not stop the others; reported in one line
            reason = str(err) if isinstance(err, VidcolorError) else f"{type(err).__name__}: {err}"
            log.debug("%s failed", job.name, exc_info=True)
            result.failed[job.name] = reason.splitlines()[0] if reason else type(err).__name__
            report(f"{job.name}: failed: {result.failed[job.name]}")
            continue
        result.done.append(job.name)
        if job.name in changed:
            result.redone.append(job.name)
    write_strict_json(
        out / "summary.json", dict(done=result.done, skipped=result.skipped, failed=result.failed, redone=result.redone)
    )
    return result


def read_done(dest) -> dict:
    """The done.json marker of a finished video folder."""
    return json.loads((Path(dest) / DONE_MARKER).read_text())
