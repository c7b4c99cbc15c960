"""`vidcolor track-points`: a video plus first-frame (x, y) points -> per-frame tracks (CSV, JSON), an overlay MP4
with the points and their trails, and a strip. The same propagator and presets as `track` (tasks/keypoints.py)."""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

import logging

import numpy as np
from omegaconf import DictConfig, OmegaConf

from vidcolor.cli import hydra_command

log = logging.getLogger(__name__)


def run(cfg: DictConfig, overrides: list[str] | None = None):
    """Track `cfg.points` through `cfg.video` into `cfg.out`; overrides: the command line when `cfg` was composed
    outside a Hydra run of `track-points` (None: the running job's), as `vidcolor.presets.build_propagator` takes."""
    from vidcolor.api import Model
    from vidcolor.io.atomic import check_apart, writable_dir
    from vidcolor.io.images import write_rgb
    from vidcolor.io.points import check_inside, read_points, write_tracks
    from vidcolor.io.video import frame_limit, read_video, write_video
    from vidcolor.tasks import trackers
    from vidcolor.viz.skeleton import draw_tracks
    from vidcolor.viz.tiles import strip

    check_apart(cfg.out, {"video": cfg.video, "points": cfg.points})
    max_frames = frame_limit(cfg.max_frames)  # the one rule: max_frames=0 or -1 is one line
    out = writable_dir(cfg.out)
    names, xy0 = read_points(cfg.points)
    frames, fps = read_video(cfg.video, folder_fps=cfg.folder_fps)  # T H W 3
    if max_frames:
        frames = frames[:max_frames]
    check_inside(xy0, names, frames.shape[1:3], cfg.points)
    if cfg.method == "pointer":  # the API (the model's stored preset unless the command line says; the lost rule)
        model = Model.from_config(cfg, overrides)
        given = None
        if cfg.get("annotations") is not None:
            from vidcolor.tasks.annotations import annotation_files

            given = annotation_files(cfg.annotations, (".csv", ".json"))
            if 0 in given:
                from vidcolor.errors import InputError

                raise InputError(f"{given[0]}: frame 0's points are points=; annotations= holds later frames")
        tracks = model.track_points(frames, dict(zip(names, xy0)), keypoints=OmegaConf.to_container(cfg.keypoints),
                                    progress=True, annotations=given)
        xy, visible, score = tracks.xy, tracks.visible, tracks.score
    elif cfg.get("annotations") is not None:
        from vidcolor.errors import InputError

        raise InputError(f"{cfg.annotations}: annotations= needs method=pointer, not {cfg.method}")
    else:  # baselines give positions only
        tracker = trackers.keypoint_tracker(cfg.method, flow=OmegaConf.to_container(cfg.flow))
        xy = np.asarray(tracker(frames, xy0, np.ones(len(xy0), bool)), np.float32)
        visible = np.isfinite(xy).all(-1)
        score = visible.astype(np.float32)
    csv_path, json_path = write_tracks(out, names, xy, visible, score)
    drawn = draw_tracks(frames, xy, trail=int(cfg.trail))
    write_video(out / "overlay.mp4", drawn, fps)
    write_rgb(out / "strip.png", strip([drawn], max_columns=5, gap_px=0))
    log.info("tracked %d points over %d frames of %s -> %s, %s, overlay.mp4", len(names), len(frames), cfg.video,
             csv_path, json_path.name)
    return xy


main = hydra_command(run, "track_points")


if __name__ == "__main__":
    main()
