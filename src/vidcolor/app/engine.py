"""The app's one door into the library: every call `vidcolor app` makes to track, score or read lives here.

A job is the command it stands for: its settings become the overrides of `vidcolor track` / `vidcolor track-points`
(`overrides`), the command's config is composed from them (`command_config`), the model is the API's
(`vidcolor.api.Model.from_config`: the pointer or a baseline), and the library functions the commands call run it:
`tasks.videos.open_video` / `track_video` (streaming, as `track` streams) and `outputs.open_points` /
`track_points_to`. The masks, points.csv, overlay.mp4 and strip.png are therefore the files the commands write for
the same settings.
"""

# Function-local imports: Hydra and the library load on the first job, not when the page is built.

from __future__ import annotations

import logging
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError

log = logging.getLogger(__name__)

EMBEDDERS = {  # what the page offers -> the command-line overrides it stands for
    "shipped model": [],
    "checkpoint or export": None,  # ckpt=PATH
    "random weights": ["ckpt=random"],
    "flow baseline": ["method=flow"],
    "identity baseline": ["method=identity"],
}
STORED_PRESET = "the model's stored preset"
MODEL_ADAPT = "the model's default"
ADAPT_KINDS = ("none", "colorize", "first_mask", "both")  # conf/adapt/: test-time adaptation to the video

Progress = Callable[[int, int | None], None]  # (frames done, frames in all or None); may raise to stop the job


@dataclass(frozen=True)
class Settings:
    """What the page chose: the embedder (a key of EMBEDDERS, with `ckpt` for "checkpoint or export"), the
    propagator preset (STORED_PRESET or a conf/propagator name), how many frames (None: all) and the test-time
    adaptation (MODEL_ADAPT or a conf/adapt name)."""

    embedder: str = "shipped model"
    ckpt: str | None = None
    preset: str = STORED_PRESET
    max_frames: int | None = None
    adapt: str = MODEL_ADAPT

    def overrides(self) -> list[str]:
        """The command line these settings stand for (without video=, mask=, points=, out=)."""
        if self.embedder not in EMBEDDERS:
            raise InputError(f"unknown embedder {self.embedder!r}; choose one of {', '.join(EMBEDDERS)}")
        said = EMBEDDERS[self.embedder]
        if said is None:
            if not self.ckpt:
                raise InputError("choose a checkpoint or export folder (or upload a .ckpt) for this embedder")
            said = [f"ckpt={quote(self.ckpt)}"]
        if self.preset != STORED_PRESET:
            if self.preset not in presets():
                raise InputError(f"unknown propagator preset {self.preset!r}; choose one of {', '.join(presets())}")
            said = [*said, f"propagator={self.preset}"]
        if self.max_frames:
            said = [*said, f"max_frames={int(self.max_frames)}"]
        if self.adapt != MODEL_ADAPT:
            if self.adapt not in ADAPT_KINDS:
                raise InputError(f"unknown adaptation {self.adapt!r}; choose one of {', '.join(ADAPT_KINDS)}")
            said = [*said, f"adapt={self.adapt}"]
        return said


def quote(value) -> str:
    """A value as one Hydra override token (paths with spaces, commas or '=' stay whole)."""
    text = str(value).replace("\\", "\\\\").replace("'", "\\'")
    return f"'{text}'"


def presets() -> list[str]:
    """The propagator presets of conf/propagator/."""
    from vidcolor.config import CONF_DIR

    return sorted(p.stem for p in (Path(CONF_DIR) / "propagator").glob("*.yaml"))


def command_config(command: str, overrides: list[str]):
    """The config `vidcolor <command> <overrides>` would run with (conf/<command>.yaml, `vidcolor.config.compose`:
    in or outside a Hydra run), its shared options checked as the command checks them."""
    from vidcolor import config
    from vidcolor.options import check_values

    cfg = config.compose(command, overrides, what=f"cannot set up {command} with {' '.join(overrides)}")
    check_values(cfg)  # as the command checks its options
    return cfg


def command_line(command: str, settings: Settings, **paths) -> list[str]:
    """`vidcolor <command>`'s arguments for these settings and files (video=, mask= / points=, out=)."""
    return [f"{key}={quote(value)}" for key, value in paths.items()] + settings.overrides()


def probe_frames(video, max_frames: int | None = None) -> int:
    """How many frames a job on `video` would track (the container's count, capped at max_frames)."""
    from vidcolor.io.video import probe

    count = probe(video).num_frames
    return min(count, max_frames) if max_frames else count


def first_frame(video) -> np.ndarray:
    """The first frame of a video or frame folder, ``uint8 H W 3``, as `track` reads it."""
    from vidcolor.io.video import iter_video

    for frame in iter_video(video, max_frames=1):
        return frame
    raise InputError(f"{video}: no frames")


def check_mask(mask_path, video) -> np.ndarray:
    """The first-frame mask as `track` checks it (the video's size, at least one object): ``uint8 H W``."""
    from vidcolor.tasks.videos import open_video

    return open_video(video, mask_path).mask


def write_mask(path, ids: np.ndarray) -> Path:
    """Object ids ``H W`` as the palette PNG `track` reads (`mask=`)."""
    from vidcolor.io.images import write_label_png

    write_label_png(path, ids)
    return Path(path)


def write_points(path, xy: list[tuple[float, float]]) -> Path:
    """First-frame points as the CSV `track-points` reads (`points=`): name, x, y."""
    from vidcolor.io.atomic import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text("name,x,y\n" + "".join(f"{i},{x:.2f},{y:.2f}\n" for i, (x, y) in enumerate(xy)))
    return Path(path)


class Observed:
    """A segment tracker whose stream reports each frame to `progress` (which may raise to stop the job); the
    masks are the tracker's own."""

    def __init__(self, tracker, progress: Progress):
        self.tracker, self.progress = tracker, progress
        self.propagator = getattr(tracker, "propagator", None)

    def stream(self, frames, masks, num_frames=None, **kwargs) -> Iterator:
        """The tracker's stream (kwargs: its times, reread, confidence), each frame reported."""
        self.progress(0, num_frames)
        for t, pair in enumerate(self.tracker.stream(frames, masks, num_frames=num_frames, **kwargs)):
            yield pair
            self.progress(t + 1, num_frames)


def track(settings: Settings, video, mask, out, progress: Progress = lambda done, total: None,
          annotations=None) -> Path:
    """`vidcolor track video=... mask=... out=...` with these settings: out/masks/*.png, overlay.mp4, strip.png,
    confidence.csv, streamed frame by frame; annotations (mask None): a folder of masks named by frame index, as
    `vidcolor track annotations=DIR` takes it."""
    from vidcolor.api import Model
    from vidcolor.io.atomic import check_apart, writable_dir
    from vidcolor.tasks import videos

    given = dict(mask=mask) if annotations is None else dict(annotations=annotations)
    overrides = command_line("track", settings, video=video, **given, out=out)
    cfg = command_config("track", overrides)
    check_apart(cfg.out, {"video": cfg.video, "mask": cfg.mask})
    out = writable_dir(cfg.out)
    opened = videos.open_video(cfg.video, cfg.mask, cfg.folder_fps, cfg.max_frames, cfg.annotations)
    tracker = Model.from_config(cfg, overrides).segment_tracker(adapt_progress=True)  # as `track`
    videos.track_video(Observed(tracker, progress), opened, out, cfg.max_frames, folder_fps=cfg.folder_fps)
    return out


def track_points(settings: Settings, video, points, out) -> Path:
    """`vidcolor track-points video=... points=... out=...` with these settings: out/points.csv, points.json,
    overlay.mp4, strip.png (the whole video in memory, as the command reads it)."""
    from omegaconf import OmegaConf

    from vidcolor import outputs
    from vidcolor.api import Model

    overrides = command_line("track_points", settings, video=video, points=points, out=out)
    cfg = command_config("track_points", overrides)
    opened = outputs.open_points(cfg.video, cfg.points, cfg.out, max_frames=cfg.max_frames, folder_fps=cfg.folder_fps)
    outputs.track_points_to(Model.from_config(cfg, overrides), opened,
                            keypoints=OmegaConf.to_container(cfg.keypoints), trail=int(cfg.trail), progress=True)
    return Path(out)


def zip_masks(out) -> Path:
    """out/masks.zip: the palette PNGs of out/masks/ as `track` wrote them (stored, byte for byte)."""
    from vidcolor.io.atomic import atomic_path

    out = Path(out)
    dest = out / "masks.zip"
    with atomic_path(dest) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as archive:
        for png in sorted((out / "masks").glob("*.png")):
            archive.write(png, f"masks/{png.name}")
    return dest


def read_masks(out) -> np.ndarray:
    """The masks a job wrote, ``uint8 T H W``."""
    from vidcolor.io.images import read_label_png

    return np.stack([read_label_png(p) for p in sorted((Path(out) / "masks").glob("*.png"))])


@dataclass
class Scores:
    figures: dict        # J&F-Mean, J-Mean, F-Mean ... (the official statistics over the tracked frames)
    j_over_time: dict    # object name -> J per scored frame (frames 1 .. T-2)
    plot: Path | None    # the J-over-time picture (viz.plots), None when too few frames


def score(davis_root, seq: str, out, name: str = "app") -> Scores | None:
    """J&F of the masks in out/masks/ against a DAVIS sequence's ground truth, over the frames tracked (the
    official protocol: frames 1 .. T-2 of those), with the J-over-time plot; None with fewer than 3 frames."""
    from vidcolor.io.davis import DavisRoot
    from vidcolor.metrics.davis import sequence_jf, summarize
    from vidcolor.viz.plots import plot_over_time

    pred = read_masks(out)
    if len(pred) < 3:
        return None
    gt, void = DavisRoot(davis_root).read_annotations(seq)
    gt, void = gt[: len(pred)], void[: len(pred)]
    j, f = sequence_jf(gt, pred, void=void)
    per_object = {f"{seq}_{k + 1}": (j[k], f[k]) for k in range(len(j))}
    figures = summarize(per_object)
    results = {**figures, "per_frame": {k: {"J": a.tolist(), "F": b.tolist()} for k, (a, b) in per_object.items()}}
    plot = Path(out) / "j_over_time.png"
    plot_over_time({name: results}, plot)
    return Scores(figures, {k: v["J"] for k, v in results["per_frame"].items()}, plot)
