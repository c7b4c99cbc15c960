"""`vidcolor fit-colors`: k-means color bins (paper Sec. 3.4: 16 clusters of Lab ab over the training videos).

The library functions below are Hydra-free; the Hydra entry point `main` is wired to conf/ by the CLI.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from vidcolor.data.clips import ClipDataset, build_index, clip_span_sec, default_cache_path, sample_ab_pixels
from vidcolor.data.color import fit_centroids, save_centroids
from vidcolor.errors import InputError
from vidcolor.io.video import DEFAULT_FOLDER_FPS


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
    return fit_centroids(sample_ab_pixels(dataset, clips, pixels_per_clip, seed), k=k, seed=seed)


def fit_and_save_colors(root: str | os.PathLike, out: str | os.PathLike, **kwargs) -> Path:
    """`fit_colors_from_videos` then write the centroids to `out` (.npy, atomic); returns the path."""
    return save_centroids(out, fit_colors_from_videos(root, **kwargs))
