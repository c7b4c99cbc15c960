"""Embeddings as RGB (paper Sec. 4.5, Fig. 7): PCA to 3 components, fitted jointly over all frames of a video so
that a color means the same embedding direction in every frame; plus the picture writers (PNG strip, MP4).

Images are ``H W`` in (row, col) order, RGB channel order, uint8.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import torch

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path


def pca_rgb(embeddings, image_hw: tuple[int, int] | None = None, percentiles: tuple[float, float] = (1.0, 99.0),
            seed: int = 0) -> np.ndarray:
    """Embeddings ``T D h w`` (torch or numpy) -> ``uint8 T H W 3``.

    One PCA (scikit-learn, 3 components) over the positions of all T frames; each component is scaled to [0, 255]
    between its `percentiles` over the whole video (robust to a few extreme positions) and clipped; the result is
    upsampled to `image_hw` (H, W) by nearest neighbour (each feature cell stays a flat block), or left at h w.
    """
    from sklearn.decomposition import PCA

    f = embeddings.detach().float().cpu().numpy() if isinstance(embeddings, torch.Tensor) else np.asarray(embeddings)
    if f.ndim != 4:
        raise InputError(f"pca_rgb needs embeddings T D h w, got shape {f.shape}")
    T, D, h, w = f.shape
    x = f.transpose(0, 2, 3, 1).reshape(-1, D).astype(np.float64)          # (T h w) D
    n = min(3, D, len(x))
    z = np.zeros((len(x), 3))
    if n > 0 and np.ptp(x, axis=0).max() > 0:
        z[:, :n] = PCA(n_components=n, random_state=seed).fit_transform(x)  # (T h w) 3
    lo, hi = np.percentile(z, percentiles, axis=0)                          # 3, 3
    scaled = (z - lo) / np.where(hi > lo, hi - lo, 1.0)
    rgb = np.clip(np.rint(scaled * 255.0), 0, 255).astype(np.uint8).reshape(T, h, w, 3)
    if image_hw is None or tuple(image_hw) == (h, w):
        return rgb
    H, W = image_hw
    return np.stack([cv2.resize(im, (W, H), interpolation=cv2.INTER_NEAREST) for im in rgb])


def column_indices(num_frames: int, max_columns: int) -> np.ndarray:
    """Up to `max_columns` evenly spaced frame indices, first and last included."""
    return np.unique(np.linspace(0, num_frames - 1, min(num_frames, max_columns)).round().astype(int))


def strip(rows: list[np.ndarray], max_columns: int = 8, gap_px: int = 2) -> np.ndarray:
    """A picture of a few frames: each row a video ``uint8 T H W 3`` (e.g. frames | PCA), columns evenly spaced
    frames, white gaps between tiles -> ``uint8 H' W' 3``."""
    T, H, W = rows[0].shape[:3]
    if any(r.shape != rows[0].shape for r in rows):
        raise InputError(f"strip rows differ in shape: {[r.shape for r in rows]}")
    cols = column_indices(T, max_columns)
    out = np.full((len(rows) * (H + gap_px) - gap_px, len(cols) * (W + gap_px) - gap_px, 3), 255, np.uint8)
    for i, r in enumerate(rows):
        for j, t in enumerate(cols):
            out[i * (H + gap_px): i * (H + gap_px) + H, j * (W + gap_px): j * (W + gap_px) + W] = r[t]
    return out


def write_png(path: str | os.PathLike, image: np.ndarray) -> Path:
    """An RGB ``uint8 H W 3`` image as PNG, atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)):
            raise InputError(f"{path}: could not write the PNG; check the folder is writable")
    return path


def write_mp4(path: str | os.PathLike, frames: np.ndarray, fps: float) -> Path:
    """``uint8 T H W 3`` RGB as MP4, atomically, through `vidcolor.io.video.write_video` (PyAV). Odd sizes are
    padded by one pixel (edge copy), which every codec accepts."""
    from vidcolor.io.video import write_video

    frames = np.asarray(frames)
    T, H, W = frames.shape[:3]
    if H % 2 or W % 2:
        frames = np.pad(frames, ((0, 0), (0, H % 2), (0, W % 2), (0, 0)), mode="edge")
    return write_video(path, frames, fps)


def side_by_side(*videos: np.ndarray, gap_px: int = 2) -> np.ndarray:
    """Videos ``uint8 T H W 3`` of one size next to each other (white gap) -> ``uint8 T H W' 3``."""
    T, H = videos[0].shape[:2]
    gap = np.full((T, H, gap_px, 3), 255, np.uint8)
    parts = [videos[0]]
    for v in videos[1:]:
        parts += [gap, v]
    return np.concatenate(parts, axis=2)
