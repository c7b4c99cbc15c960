"""`vidcolor track`: a video plus a first-frame mask -> per-frame palette masks, an overlay MP4 and a strip."""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from vidcolor.cli import CONF_DIR, user_errors
from vidcolor.errors import InputError

log = logging.getLogger(__name__)


def check_first_mask(mask: np.ndarray, frames: np.ndarray, mask_path) -> None:
    """The first-frame mask must match the video's size and hold at least one object."""
    if mask.shape != frames.shape[1:3]:
        raise InputError(f"{mask_path}: mask is {mask.shape[1]}x{mask.shape[0]} but the video is "
                         f"{frames.shape[2]}x{frames.shape[1]}; give the first frame's mask at the video's size")
    if not (mask[mask != 255] > 0).any():
        raise InputError(f"{mask_path}: mask has no object (all background); label at least one object id > 0")


def run(cfg: DictConfig) -> Path:
    from vidcolor import trackers
    from vidcolor.io.atomic import atomic_dir, writable_dir
    from vidcolor.io.davis import write_results
    from vidcolor.io.images import read_label_png
    from vidcolor.io.video import read_video
    from vidcolor.viz.overlay import write_overlay_video, write_strip

    out = writable_dir(cfg.out)  # before the work: a read-only or full folder is one line now, not after tracking
    frames, fps = read_video(cfg.video, folder_fps=cfg.folder_fps)  # T H W 3
    if cfg.max_frames:
        frames = frames[: cfg.max_frames]
    mask = read_label_png(cfg.mask)
    check_first_mask(mask, frames, cfg.mask)
    if (mask == 255).any():  # DAVIS void: not an object (it would become 255 label channels)
        log.info("%s: %d void (255) pixels treated as background", cfg.mask, int((mask == 255).sum()))
        mask = np.where(mask == 255, 0, mask).astype(np.uint8)
    embedder = propagator = None
    if cfg.method == "pointer":
        device = trackers.pick_device(cfg.device)
        embedder, _ = trackers.load_embedder(cfg.ckpt, cfg.random_seed, OmegaConf.to_container(cfg.net), device)
        propagator = instantiate(cfg.propagator)
    tracker = trackers.segment_tracker(cfg.method, propagator, embedder, OmegaConf.to_container(cfg.flow),
                                       progress=True)
    masks = np.asarray(tracker(frames, mask), dtype=np.uint8)  # T H W
    names = [f"{i:05d}" for i in range(len(frames))]
    with atomic_dir(out / "masks") as tmp:  # all masks or none under masks/
        write_results(tmp.parent, tmp.name, names, masks)
    write_overlay_video(out / "overlay.mp4", frames, masks, fps=fps)
    write_strip(out / "strip.png", frames, masks)
    log.info("tracked %d frames of %s -> %s", len(frames), cfg.video, out)
    return out


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="track")
@user_errors
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
