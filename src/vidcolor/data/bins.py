"""Color bins, the one way they are made: k-means over Lab ab (paper Sec. 3.4: 16 clusters).

`fit_colors_from_videos` fits the training bins on clips made by the training pipeline (`vidcolor fit-colors`,
`vidcolor train` when `colors.path` is missing); `fit_colors_from_frames` fits bins on a few RGB frames, for an
embedder that has none of its own (random weights, an export: `vidcolor colorize` on its reference frames, the
failure analysis on the first frames). Both end in `data.color.fit_centroids`; the bins are stored as .npy
(`save_centroids` / `load_centroids`) and inside checkpoints (`vidcolor.checkpoint.centroids_of`).
"""

# Function-local imports: vidcolor.data.clips and .index (PyAV) only when bins are fitted from videos.

from __future__ import annotations

import logging
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from vidcolor.data.color import fit_centroids, rgb_to_lab, save_centroids
from vidcolor.errors import InputError
from vidcolor.io.paths import input_path
from vidcolor.io.video import DEFAULT_FOLDER_FPS

log = logging.getLogger(__name__)


def fit_colors_from_videos(
    root: str | os.PathLike,
    k: int = 16,
    split: str = "train",
    clips: int = 200,
    pixels_per_clip: int = 1000,
    seed: int = 0,
    num_frames: int = 4,
    fps: float = 6.0,
    size: int = 256,
    stride: int = 8,
    folder_fps: float = DEFAULT_FOLDER_FPS,
    cache_dir: str | os.PathLike | None = None,
) -> np.ndarray:
    """Centroids ``float32 k 2`` (a, b) from ab values of `clips` random training clips, `pixels_per_clip` each.

    The ab values are taken exactly as the loss sees them: clips made by the training pipeline (same resize), at the
    feature resolution (size / stride, area-averaged).
    """
    from vidcolor.data.clips import ClipDataset, clip_span_sec, sample_ab_pixels
    from vidcolor.data.index import build_index, default_cache_path

    root = input_path(root)
    split_dir = root / split
    if not split_dir.is_dir():
        raise InputError(f"{split_dir}: no such split folder; expected <root>/<split>/<class>/<video>")
    index = build_index(split_dir, clip_span_sec(num_frames, fps), folder_fps, default_cache_path(root, cache_dir))
    dataset = ClipDataset(
        index.videos, clips, num_frames=num_frames, fps=fps, size=size, stride=stride, seed=seed, folder_fps=folder_fps
    )
    pixels = sample_ab_pixels(dataset, clips, pixels_per_clip, seed)
    log.info(
        "color bins from %d clips of %d videos of %s: %d videos skipped (unreadable or too short), "
        "%d clip decodes failed and were replaced",
        clips,
        len(index.videos),
        split_dir,
        len(index.skipped),
        dataset.num_failures,
    )
    return fit_centroids(pixels, k=k, seed=seed)


def fit_and_save_colors(root: str | os.PathLike, out: str | os.PathLike, **kwargs) -> Path:
    """`fit_colors_from_videos` then write the centroids to `out` (.npy, atomic); returns the path."""
    return save_centroids(out, fit_colors_from_videos(root, **kwargs))


def fit_colors_from_frames(
    frames: Iterable[np.ndarray], k: int = 16, seed: int = 0, max_samples: int | None = None
) -> np.ndarray:
    """Centroids ``float32 k 2`` from every pixel of RGB frames (each ``uint8 ... 3``), in order; at most
    `max_samples` of them drawn at random (seeded) when given (k-means cost, not accuracy)."""
    ab = np.concatenate([rgb_to_lab(np.asarray(f))[..., 1:].reshape(-1, 2) for f in frames])  # N 2
    if max_samples is not None and len(ab) > max_samples:
        ab = ab[np.random.default_rng(seed).choice(len(ab), max_samples, replace=False)]
    return fit_centroids(ab, k=k, seed=seed)
