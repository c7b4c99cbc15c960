"""`vidcolor fit-colors`: k-means color bins (paper Sec. 3.4: 16 clusters of Lab ab over the training videos).

The library functions below take no config; the Hydra entry point `main` (conf/fit_colors.yaml) calls them and
also writes a picture of the palette beside the .npy.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig

from vidcolor.cli import CONF_DIR, user_errors
from vidcolor.data.clips import ClipDataset, build_index, clip_span_sec, default_cache_path, sample_ab_pixels
from vidcolor.data.color import fit_centroids, lab_to_rgb, save_centroids
from vidcolor.errors import InputError
from vidcolor.io.video import DEFAULT_FOLDER_FPS

log = logging.getLogger(__name__)


def fit_colors_from_videos(root: str | os.PathLike, k: int = 16, split: str = "train", clips: int = 200,
                           pixels_per_clip: int = 1000, seed: int = 0, num_frames: int = 4, fps: float = 6.0,
                           size: int = 256, stride: int = 8, folder_fps: float = DEFAULT_FOLDER_FPS,
                           cache_dir: str | os.PathLike | None = None) -> np.ndarray:
    """Centroids ``float32 k 2`` (a, b) from ab values of `clips` random training clips, `pixels_per_clip` each.

    The ab values are taken exactly as the loss sees them: clips made by the training pipeline (same resize), at the
    feature resolution (size / stride, area-averaged).
    """
    root = Path(root)
    split_dir = root / split
    if not split_dir.is_dir():
        raise InputError(f"{split_dir}: no such split folder; expected <root>/<split>/<class>/<video>")
    index = build_index(split_dir, clip_span_sec(num_frames, fps), folder_fps, default_cache_path(root, cache_dir))
    dataset = ClipDataset(index.videos, clips, num_frames=num_frames, fps=fps, size=size, stride=stride,
                          seed=seed, folder_fps=folder_fps)
    pixels = sample_ab_pixels(dataset, clips, pixels_per_clip, seed)
    log.info("color bins from %d clips of %d videos of %s: %d videos skipped (unreadable or too short), "
             "%d clip decodes failed and were replaced", clips, len(index.videos), split_dir, len(index.skipped),
             dataset.num_failures)
    return fit_centroids(pixels, k=k, seed=seed)


def fit_and_save_colors(root: str | os.PathLike, out: str | os.PathLike, **kwargs) -> Path:
    """`fit_colors_from_videos` then write the centroids to `out` (.npy, atomic); returns the path."""
    return save_centroids(out, fit_colors_from_videos(root, **kwargs))


# swatch side in pixels of the palette picture written beside the centroids
SWATCH_PX = 32
# the lightness at which the palette shows the bins (mid-gray: every ab bin is visible, few out of gamut)
PALETTE_L = 60.0


def palette_image(centroids: np.ndarray, swatch_px: int = SWATCH_PX, lightness: float = PALETTE_L) -> np.ndarray:
    """``uint8 swatch_px (K*swatch_px) 3`` RGB: one square per centroid ``K 2`` (a, b), left to right, at L=60."""
    c = np.asarray(centroids, np.float32)                                           # K 2
    lab = np.concatenate([np.full((len(c), 1), lightness, np.float32), c], 1)       # K 3
    rgb = lab_to_rgb(lab)                                                           # K 3
    return np.repeat(np.repeat(rgb[None], swatch_px, 0), swatch_px, 1)              # S (K S) 3


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="fit_colors")
@user_errors
def main(cfg: DictConfig) -> None:
    from vidcolor.io.images import write_rgb

    out = fit_and_save_colors(cfg.root, cfg.out, k=int(cfg.k), split=str(cfg.split), clips=int(cfg.clips),
                              pixels_per_clip=int(cfg.pixels_per_clip), seed=int(cfg.seed),
                              num_frames=int(cfg.num_frames), fps=float(cfg.fps), size=int(cfg.size),
                              stride=int(cfg.stride), folder_fps=float(cfg.folder_fps), cache_dir=cfg.cache_dir)
    picture = out.with_suffix(".png")
    write_rgb(picture, palette_image(np.load(out)))
    print(f"wrote {out} ({int(cfg.k)} color bins) and {picture}")


if __name__ == "__main__":
    main()
