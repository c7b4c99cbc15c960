"""The app's one door into the library: every call `vidcolor app` makes to track, score or read lives here.

A job is the API's: the page's settings become a `vidcolor.api.Model` (`model_of`: `vidcolor.load` with the
embedder, preset and adaptation chosen, the pointer or a baseline), and the library calls the commands make run it:
`Model.track_to` (streaming, as `track` streams) and `outputs.open_points` / `track_points_to`. The masks,
points.csv, overlay.mp4 and strip.png are therefore the files `vidcolor track` / `vidcolor track-points` write for
the same settings (tests/test_app.py and the browser test hold them equal).
"""

# Function-local imports: the library loads on the first job, not when the page is built.

from __future__ import annotations

import logging
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vidcolor.config import CONF_DIR
from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path
from vidcolor.presets import compose_adaptation
from vidcolor.tasks.videos import Progress

log = logging.getLogger(__name__)

EMBEDDERS = {  # what the page offers -> the model `vidcolor.load` is given (None: the path chosen)
    "shipped model": "",
    "checkpoint or export": None,
    "random weights": "random",
    "flow baseline": "flow",
    "identity baseline": "identity",
}
BASELINES = ("flow baseline", "identity baseline")
STORED_PRESET = "the model's stored preset"
MODEL_ADAPT = "the model's default"
ADAPT_KINDS = ("none", "colorize", "first_mask", "both")  # conf/adapt/: test-time adaptation to the video


@dataclass(frozen=True)
class Settings:
    """What the page chose: the embedder (a key of EMBEDDERS, with `ckpt` for "checkpoint or export"), the
    propagator preset (STORED_PRESET or a conf/propagator name), how many frames (None: all) and the test-time
    adaptation (MODEL_ADAPT or a conf/adapt name). As on the command line, a baseline ignores the preset and the
    adaptation."""

    embedder: str = "shipped model"
    ckpt: str | None = None
    preset: str = STORED_PRESET
    max_frames: int | None = None
    adapt: str = MODEL_ADAPT

    def check(self) -> Settings:
        """These settings, if every choice is known (else one InputError saying what to choose)."""
        if self.embedder not in EMBEDDERS:
            raise InputError(f"unknown embedder {self.embedder!r}; choose one of {', '.join(EMBEDDERS)}")
        if EMBEDDERS[self.embedder] is None and not self.ckpt:
            raise InputError("choose a checkpoint or export folder (or upload a .ckpt) for this embedder")
        if self.preset != STORED_PRESET and self.preset not in presets():
            raise InputError(f"unknown propagator preset {self.preset!r}; choose one of {', '.join(presets())}")
        if self.adapt != MODEL_ADAPT and self.adapt not in ADAPT_KINDS:
            raise InputError(f"unknown adaptation {self.adapt!r}; choose one of {', '.join(ADAPT_KINDS)}")
        return self


def presets() -> list[str]:
    """The propagator presets of conf/propagator/."""
    return sorted(p.stem for p in (Path(CONF_DIR) / "propagator").glob("*.yaml"))


def model_of(settings: Settings):
    """The `vidcolor.api.Model` of these settings: `vidcolor.load` of the model chosen, with the preset chosen
    (``propagator=NAME``: conf/propagator/NAME.yaml) and the adaptation chosen (``adapt=NAME``: conf/adapt/NAME.yaml
    as composed, as `vidcolor track adapt=NAME` runs it); the defaults: the model's own."""
    import vidcolor

    settings.check()
    chosen = EMBEDDERS[settings.embedder]
    if settings.embedder in BASELINES:
        return vidcolor.load(chosen)
    propagator = None if settings.preset == STORED_PRESET else settings.preset
    adapt = None if settings.adapt == MODEL_ADAPT else compose_adaptation(settings.adapt)
    return vidcolor.load(settings.ckpt if chosen is None else (chosen or None), propagator=propagator, adapt=adapt)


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
    with atomic_path(path) as tmp:
        tmp.write_text("name,x,y\n" + "".join(f"{i},{x:.2f},{y:.2f}\n" for i, (x, y) in enumerate(xy)))
    return Path(path)


def track(
    settings: Settings, video, mask, out, progress: Progress = lambda done, total: None, annotations=None
) -> Path:
    """`vidcolor track video=... mask=... out=...` with these settings (`Model.track_to`): out/masks/*.png,
    overlay.mp4, strip.png, confidence.csv, streamed frame by frame, each frame told to `progress`; annotations
    (mask None): a folder of masks named by frame index, as `vidcolor track annotations=DIR` takes it."""
    return model_of(settings).track_to(
        video, mask if annotations is None else annotations, out, max_frames=settings.max_frames, progress=progress
    )


def track_points(settings: Settings, video, points, out) -> Path:
    """`vidcolor track-points video=... points=... out=...` with these settings: out/points.csv, points.json,
    overlay.mp4, strip.png (the whole video in memory, as the command reads it)."""
    from vidcolor import outputs

    settings.check()
    opened = outputs.open_points(video, points, out, max_frames=settings.max_frames)
    outputs.track_points_to(model_of(settings), opened, progress=True)
    return Path(out)


def zip_masks(out) -> Path:
    """out/masks.zip: the palette PNGs of out/masks/ as `track` wrote them (stored, byte for byte)."""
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
    figures: dict  # J&F-Mean, J-Mean, F-Mean ... (the official statistics over the tracked frames)
    j_over_time: dict  # object name -> J per scored frame (frames 1 .. T-2)
    plot: Path | None  # the J-over-time picture (viz.plots), None when too few frames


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
