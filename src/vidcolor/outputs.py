"""What `vidcolor track-points` and `vidcolor colorize` write, as library functions taking a `vidcolor.api.Model`.

Each job is two calls, as `vidcolor.tasks.videos.open_video` / `track_video` are for `track`: ``open_*`` checks the
output folder and reads the input (one line for a bad path before any model loads), ``*_to`` runs the model and
writes the folder. The commands (`vidcolor.cli`), the app (`vidcolor.app.engine`) and Python callers run the same
code, so the files are the same for the same settings.

- `open_points(video, points, out, ...)` -> `OpenedPoints`; `track_points_to(model, opened, out, ...)`:
  ``points.csv``, ``points.json``, ``overlay.mp4`` (the points and their trails) and ``strip.png``;
- `open_colorize(video, out, reference_frames, ...)` -> `OpenedColorize`; `colorize_to(model, opened, out, ...)`:
  ``colorized.mp4``, ``strip.png`` (gray | colorized | true colors) and ``color_error.json`` (settings and the
  per-frame ab error against the true colors of a color video).
"""

# Function-local imports: the readers, writers and drawing load with the first job (torch through the model).

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.atomic import check_apart, writable_dir, write_strict_json
from vidcolor.io.points import check_inside, read_points, write_tracks
from vidcolor.tasks.annotations import annotation_files
from vidcolor.viz.tiles import strip

log = logging.getLogger(__name__)

DEFAULT_FOLDER_FPS = 30.0  # a frame folder's frame rate (the commands' folder_fps)


@dataclass
class OpenedPoints:
    """A track-points job's input, read and checked: frames ``uint8 T H W 3``, fps, the points' names and
    ``float64 J 2`` (x, y) pixels of frame 0, the output folder (made, writable)."""

    video: str
    frames: np.ndarray
    fps: float
    names: list[str]
    xy0: np.ndarray
    out: Path


def open_points(
    video, points, out, *, max_frames: int | None = None, folder_fps: float = DEFAULT_FOLDER_FPS
) -> OpenedPoints:
    """Check `out` (apart from the inputs, writable), read the points and the first `max_frames` frames, check the
    points lie inside them."""
    from vidcolor.io.video import frame_limit, read_video

    check_apart(out, {"video": video, "points": points})
    max_frames = frame_limit(max_frames)  # the one rule: max_frames=0 or -1 is one line
    out = writable_dir(out)
    names, xy0 = read_points(points)
    frames, fps = read_video(video, folder_fps=folder_fps, max_frames=max_frames)  # T H W 3
    check_inside(xy0, names, frames.shape[1:3], points)
    return OpenedPoints(str(video), frames, fps, names, xy0, out)


def track_points_to(
    model,
    opened: OpenedPoints,
    *,
    keypoints: Mapping[str, Any] | None = None,
    trail: int = 12,
    annotations: str | os.PathLike | None = None,
    progress: bool = False,
) -> np.ndarray:
    """Track `opened`'s points with `model` (`Model.track_points`; a baseline too) into its folder: points.csv,
    points.json, overlay.mp4, strip.png. annotations: a folder of points files named by frame index (later frames,
    the pointer only). Returns the tracks ``float32 T J 2`` (NaN where not visible)."""
    from vidcolor.io.images import write_rgb
    from vidcolor.io.video import write_video
    from vidcolor.viz.skeleton import draw_tracks

    given = None
    if annotations is not None:
        if model.method != "pointer":
            raise InputError(f"{annotations}: annotations= needs method=pointer, not {model.method}")
        given = annotation_files(annotations, (".csv", ".json"))
        if 0 in given:
            raise InputError(f"{given[0]}: frame 0's points are points=; annotations= holds later frames")
    frames, out = opened.frames, opened.out
    tracks = model.track_points(
        frames,
        dict(zip(opened.names, opened.xy0)),
        keypoints=dict(keypoints or {}),
        progress=progress,
        annotations=given,
    )
    csv_path, json_path = write_tracks(out, opened.names, tracks.xy, tracks.visible, tracks.score)
    drawn = draw_tracks(frames, tracks.xy, trail=int(trail))
    write_video(out / "overlay.mp4", drawn, opened.fps)
    write_rgb(out / "strip.png", strip([drawn], max_columns=5, gap_px=0))
    log.info(
        "tracked %d points over %d frames of %s -> %s, %s, overlay.mp4",
        len(opened.names),
        len(frames),
        opened.video,
        csv_path,
        json_path.name,
    )
    return tracks.xy


@dataclass
class OpenedColorize:
    """A colorize job's input: frames ``uint8 T H W 3`` (first max_frames, longer side capped), fps, the checked
    reference frame indices."""

    video: str
    frames: np.ndarray
    fps: float
    references: list[int]


def open_colorize(
    video,
    out,
    reference_frames: Sequence[int] = (0,),
    *,
    max_frames: int | None = None,
    max_side: int | None = None,
    folder_fps: float = DEFAULT_FOLDER_FPS,
) -> OpenedColorize:
    """Check `out` is apart from the video, read its first `max_frames` frames (the longer side at most
    `max_side`) and check the reference indices."""
    from vidcolor.io.video import read_video_limited
    from vidcolor.tasks.colors import reference_indices

    check_apart(out, {"video": video})
    frames, fps = read_video_limited(video, folder_fps, max_frames, max_side)
    return OpenedColorize(str(video), frames, fps, reference_indices(reference_frames, len(frames), video))


def colorize_to(
    model,
    opened: OpenedColorize,
    out,
    *,
    decode: str = "expected",
    num_colors: int = 16,
    seed: int = 0,
    strip_columns: int = 6,
    progress: bool = False,
    about: Mapping[str, Any] | None = None,
) -> dict:
    """Colorize `opened` with `model` (`Model.colorize`) into `out`: colorized.mp4, strip.png, color_error.json
    (`about`: what the caller records of the model first, e.g. its ckpt and embedder; then the settings and
    `vidcolor.metrics.colorization.score_colorization`). Returns the report written; prints the mean error."""
    from vidcolor.data.color import lightness_rgb
    from vidcolor.io.images import write_rgb
    from vidcolor.io.video import write_video
    from vidcolor.metrics.colorization import score_colorization

    frames, refs = opened.frames, opened.references
    # a model without color bins (random weights, exports, modules): k-means bins of the references (the API's)
    colorized = model.colorize(
        frames, refs, decode=decode, num_colors=int(num_colors), seed=int(seed), progress=bool(progress)
    )  # T H W 3
    score = score_colorization(colorized, frames, refs)
    out = Path(str(out))
    write_video(out / "colorized.mp4", colorized, opened.fps)
    rows = [lightness_rgb(frames), colorized] + ([frames] if score["in_color"] else [])
    write_rgb(out / "strip.png", strip(rows, max_columns=int(strip_columns)))
    report = {
        "video": opened.video,
        **dict(about or {}),
        "num_frames": len(frames),
        "fps": opened.fps,
        "size_hw": list(frames.shape[1:3]),
        "reference_frames": refs,
        "decode": decode,
        "num_colors": len(model.centroids) if model.centroids is not None else int(num_colors),
        "propagator": model.preset.config,
        "preset": model.preset.describe(),
        **score,
    }
    write_strict_json(out / "color_error.json", report)
    if score["in_color"] and score["color_error_mean"] is None:
        print("no frame to score: every frame is a reference frame (color_error_mean is null)")
    elif score["in_color"]:
        print(f"mean ab error over {len(frames) - len(refs)} non-reference frames: {score['color_error_mean']:.2f}")
    print(f"wrote {out / 'colorized.mp4'}, {out / 'strip.png'}, {out / 'color_error.json'}")
    return report
