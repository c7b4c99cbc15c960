"""`vidcolor track-points`: a video plus first-frame (x, y) points -> per-frame tracks (CSV, JSON), an overlay MP4
with the points and their trails, and a strip. The same propagator and presets as `track` (tasks/keypoints.py)."""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from vidcolor.api import Model
from vidcolor.cli import hydra_command


def run(cfg: DictConfig, overrides: list[str] | None = None):
    """Track `cfg.points` through `cfg.video` into `cfg.out` (`vidcolor.outputs`); overrides: the command line when
    `cfg` was composed outside a Hydra run of `track-points` (None: the running job's), as
    `vidcolor.presets.choose` takes. Returns the tracks ``float32 T J 2``."""
    from vidcolor import outputs

    opened = outputs.open_points(cfg.video, cfg.points, cfg.out, max_frames=cfg.max_frames, folder_fps=cfg.folder_fps)
    model = Model.from_config(cfg, overrides)  # the stored preset unless the command line says; or a baseline
    return outputs.track_points_to(
        model,
        opened,
        keypoints=OmegaConf.to_container(cfg.keypoints),
        trail=int(cfg.trail),
        annotations=cfg.get("annotations"),
        progress=True,
    )


main = hydra_command(run, "track_points")


if __name__ == "__main__":
    main()
