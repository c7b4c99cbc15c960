"""Embeddings as RGB (paper Sec. 4.5, Fig. 7): PCA to 3 components, fitted jointly over all frames of a video so
that a color means the same embedding direction in every frame (strips: `viz.tiles`, PNGs: `io.images.write_rgb`,
videos: `io.video.write_video`). The embeddings come from `vidcolor.inference.embed_video`.

Images are ``H W`` in (row, col) order, RGB channel order, uint8.
"""

# Function-local imports: scikit-learn only when a PCA is fitted.

from __future__ import annotations

import cv2
import numpy as np
import torch

from vidcolor.errors import InputError


def pca_rgb(
    embeddings, image_hw: tuple[int, int] | None = None, percentiles: tuple[float, float] = (1.0, 99.0), seed: int = 0
) -> np.ndarray:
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
    x = f.transpose(0, 2, 3, 1).reshape(-1, D).astype(np.float64)  # (T h w) D
    n = min(3, D, len(x))
    z = np.zeros((len(x), 3))
    if n > 0 and np.ptp(x, axis=0).max() > 0:
        z[:, :n] = PCA(n_components=n, random_state=seed).fit_transform(x)  # (T h w) 3
    lo, hi = np.percentile(z, percentiles, axis=0)  # 3, 3
    scaled = (z - lo) / np.where(hi > lo, hi - lo, 1.0)
    rgb = np.clip(np.rint(scaled * 255.0), 0, 255).astype(np.uint8).reshape(T, h, w, 3)
    if image_hw is None or tuple(image_hw) == (h, w):
        return rgb
    H, W = image_hw
    return np.stack([cv2.resize(im, (W, H), interpolation=cv2.INTER_NEAREST) for im in rgb])
