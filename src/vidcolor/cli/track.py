"""`vidcolor track`: a video plus a first-frame mask -> per-frame palette masks, an overlay MP4 and a strip; or a
folder of videos (a DAVIS root, or videos with their first-frame masks beside them) -> one such folder per video.

Frames are decoded, embedded, propagated and written one at a time (tasks/videos.py): memory does not grow
with the video's length.
"""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

import dataclasses
import logging
import sys
from pathlib import Path

from omegaconf import DictConfig

from vidcolor.api import Model
from vidcolor.cli import hydra_command
from vidcolor.errors import InputError
from vidcolor.io.atomic import check_apart, writable_dir

log = logging.getLogger(__name__)


def build_tracker(cfg: DictConfig, overrides: list[str] | None = None):
    """The segment tracker of `cfg`, with the model loaded once: the API's
    (`vidcolor.api.Model.from_config(cfg, overrides).segment_tracker()`: the propagator of vidcolor.presets, or
    the baseline of ``method=identity|flow``; overrides: the command line when `cfg` was composed outside a
    Hydra run of `track`)."""
    return Model.from_config(cfg, overrides).segment_tracker(adapt_progress=True)  # "adapting 40/100"


def run(cfg: DictConfig):
    """One video -> `cfg.out` (returns the folder); a folder of videos -> `cfg.out/<name>/` (returns the
    FolderReport: done, skipped, failed)."""
    from vidcolor.io.video import frame_limit
    from vidcolor.tasks import videos

    frame_limit(cfg.max_frames)  # before the work: max_frames=0 is one line, not "no frames" about each video
    check_apart(cfg.out, {"video": cfg.video, "mask": cfg.mask})  # out= among the input's files: refused
    out = writable_dir(cfg.out)  # before the work: a read-only or full folder is one line now, not after tracking
    if videos.is_video_folder(cfg.video):
        return run_folder(cfg, out)
    annotations = cfg.get("annotations")
    if cfg.mask is None and annotations is None:
        raise InputError(
            f"{cfg.video}: give the first frame's mask with mask=PATH (or masks of frames with "
            "annotations=DIR, or video=FOLDER of videos)"
        )
    opened = videos.open_video(cfg.video, cfg.mask, cfg.folder_fps, cfg.max_frames, annotations)
    videos.check_masks_folder(out, bool(cfg.overwrite))  # before the model loads
    tracker = build_tracker(cfg)
    count = videos.track_video(
        tracker, opened, out, cfg.max_frames, progress=True, folder_fps=cfg.folder_fps, overwrite=bool(cfg.overwrite)
    )
    given = ", ".join(map(str, opened.annotations))
    log.info("tracked %d frames of %s (masks given on frames %s) -> %s", count, cfg.video, given, out)
    suggested = videos.read_suggested(out)
    if suggested:
        log.info(
            "frames to fix next (lowest confidence x frames it would correct): %s; see %s",
            ", ".join(map(str, suggested)),
            out / "confidence.png",
        )
    return out


def run_folder(cfg: DictConfig, out: Path):
    from tqdm.auto import tqdm

    from vidcolor.embedders import describe_config, model_identity, resolve
    from vidcolor.tasks import videos

    if cfg.mask is not None or cfg.get("annotations") is not None:
        given = cfg.mask if cfg.mask is not None else cfg.annotations
        raise InputError(
            f"{given}: mask= and annotations= are for one video; in a folder each video's first-frame "
            "mask lies beside it (<name>.png) or in Annotations/ (DAVIS)"
        )
    jobs = videos.find_jobs(cfg.video, cfg.davis_resolution)
    tracker = build_tracker(cfg)  # once for all videos
    settings = dict(
        method=cfg.method,
        ckpt=str(cfg.ckpt),
        max_frames=cfg.max_frames,
        folder_fps=cfg.folder_fps,
        embedder=describe_config(cfg) if cfg.method == "pointer" else None,
        propagator=propagator_settings(tracker),
    )
    if cfg.method == "pointer":  # the weights by content: another model copied onto the same path is another run
        settings["model_sha256"] = model_identity(resolve(cfg))
    adaptation = getattr(tracker, "adaptation", None)
    if adaptation is not None and adaptation.active:  # recorded only when on: earlier runs' done.json still match
        settings["adapt"] = dataclasses.asdict(adaptation)
    report = videos.track_folder(
        tracker,
        jobs,
        out,
        cfg.folder_fps,
        cfg.max_frames,
        progress=True,
        report=lambda line: tqdm.write(f"{_prog()}: {line}", file=sys.stderr),
        settings=settings,
        overwrite=bool(cfg.overwrite),
    )
    redone = f" ({len(report.redone)} redone: finished before with other settings)" if report.redone else ""
    log.info(
        "%d videos tracked%s, %d skipped (finished before), %d failed -> %s",
        len(report.done),
        redone,
        len(report.skipped),
        len(report.failed),
        out,
    )
    return report


def propagator_settings(tracker) -> dict | None:
    """The propagator a tracker runs with, as plain data (done.json), or None for the baselines."""
    propagator = getattr(tracker, "propagator", None)
    return dataclasses.asdict(propagator) if dataclasses.is_dataclass(propagator) else None


def _prog() -> str:
    import vidcolor.cli

    return vidcolor.cli.PROG or "vidcolor track"


def command(cfg: DictConfig) -> None:
    """`run`, then a folder's failed videos as one line and exit status 1 (the others are written)."""
    from vidcolor.tasks.videos import FolderReport

    result = run(cfg)
    if isinstance(result, FolderReport) and result.failed:
        names = ", ".join(result.failed)
        print(
            f"{_prog()}: error: {len(result.failed)} of {len(result.failed) + len(result.done) + len(result.skipped)}"
            f" videos failed: {names} (the others are in {cfg.out}; rerun to retry only these)",
            file=sys.stderr,
        )
        sys.exit(1)


main = hydra_command(command, "track")

if __name__ == "__main__":
    main()
