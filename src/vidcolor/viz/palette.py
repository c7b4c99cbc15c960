"""The color bins as a picture: one swatch per centroid, left to right (written beside the .npy by fit-colors)."""

from __future__ import annotations

import numpy as np

from vidcolor.data.color import lab_to_rgb

# swatch side in pixels of the palette picture written beside the centroids
SWATCH_PX = 32
# the lightness at which the palette shows the bins (mid-gray: every ab bin is visible, few out of gamut)
PALETTE_L = 60.0


def palette_image(centroids: np.ndarray, swatch_px: int = SWATCH_PX, lightness: float = PALETTE_L) -> np.ndarray:
    """``uint8 swatch_px (K*swatch_px) 3`` RGB: one square per centroid ``K 2`` (a, b), left to right, at L=60."""
    c = np.asarray(centroids, np.float32)  # K 2
    lab = np.concatenate([np.full((len(c), 1), lightness, np.float32), c], 1)  # K 3
    rgb = lab_to_rgb(lab)  # K 3
    return np.repeat(np.repeat(rgb[None], swatch_px, 0), swatch_px, 1)  # S (K S) 3
