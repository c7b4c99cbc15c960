"""Lab color, the network's gray input, and the k-means color bins of the paper (Sec. 3.3: 16 clusters of ab).

Lab is OpenCV's conversion of float32 RGB in [0, 1] (sRGB, D65): L in [0, 100], a and b roughly in
[-127, 127] (their true range for sRGB is about a in [-86, 98], b in [-108, 95]). The uint8 conversion of OpenCV
rescales to [0, 255] and is NOT used, so the numbers here are the textbook ones.
"""

# Function-local imports: scikit-learn only when bins are fitted.

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import torch

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path


def _as_unit_float(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb)
    if rgb.dtype == np.uint8:
        return rgb.astype(np.float32) / 255.0
    return np.clip(rgb.astype(np.float32), 0.0, 1.0)  # float input is taken as RGB in [0, 1]


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """``uint8 ... 3`` RGB (or float in [0, 1]) -> ``float32 ... 3`` Lab, L in [0, 100], ab in ~[-127, 127]."""
    x = _as_unit_float(rgb)
    if x.shape[-1] != 3:
        raise ValueError(f"rgb_to_lab needs ... 3 RGB, got shape {x.shape}")
    flat = x.reshape(-1, 1, 3)  # cv2 wants a 2D 3-channel image; any leading shape is flattened
    return cv2.cvtColor(flat, cv2.COLOR_RGB2Lab).reshape(x.shape)


def lab_to_rgb(lab: np.ndarray) -> np.ndarray:
    """``float ... 3`` Lab (OpenCV float ranges, see module doc) -> ``uint8 ... 3`` RGB (out-of-gamut clipped)."""
    lab = np.asarray(lab, np.float32)
    rgb = cv2.cvtColor(lab.reshape(-1, 1, 3), cv2.COLOR_Lab2RGB).reshape(lab.shape)
    return np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)


def lightness_rgb(rgb: np.ndarray) -> np.ndarray:
    """What the net sees of a video ``uint8 ... H W 3``, as a picture: its Lab lightness with ab = 0, as RGB."""
    lab = rgb_to_lab(rgb)
    return lab_to_rgb(np.concatenate([lab[..., :1], np.zeros_like(lab[..., 1:])], -1))


def lightness_to_input(L):
    """L in [0, 100] -> network input in [-1, 1]: L / 50 - 1 (the one formula; numpy or torch)."""
    return L / 50.0 - 1.0


def gray_input(rgb) -> torch.Tensor:
    """THE network input transform, in training and inference alike.

    rgb: ``uint8 ... H W 3`` (e.g. ``T H W 3``; numpy or torch) -> ``torch.float32 ... 1 H W`` = L / 50 - 1.
    """
    if isinstance(rgb, torch.Tensor):
        rgb = rgb.cpu().numpy()
    L = rgb_to_lab(rgb)[..., 0]  # ... H W
    return torch.from_numpy(np.ascontiguousarray(lightness_to_input(L)))[..., None, :, :].float()


AB_INPUT_SCALE = 50.0  # Lab input: a, b divided by this (L as in gray_input), so all three channels are ~[-1, 1]


def lab_to_input(lab):
    """Lab ``... H W 3`` (L in [0, 100]) -> the Lab network input ``float32 ... 3 H W``: (L/50 - 1, a/50, b/50)."""
    lab = np.asarray(lab, np.float32)
    x = np.stack([lightness_to_input(lab[..., 0]), lab[..., 1] / AB_INPUT_SCALE, lab[..., 2] / AB_INPUT_SCALE])
    return torch.from_numpy(np.ascontiguousarray(np.moveaxis(x, 0, -3))).float()  # ... 3 H W


def lab_input(rgb) -> torch.Tensor:
    """The Lab network input (a recipe option, ``model.net.input=lab``), in training and inference alike.

    rgb: ``uint8 ... H W 3`` (numpy or torch) -> ``torch.float32 ... 3 H W`` = (L/50 - 1, a/50, b/50).
    """
    if isinstance(rgb, torch.Tensor):
        rgb = rgb.cpu().numpy()
    return lab_to_input(rgb_to_lab(rgb))


# `rgb_to_lab_tensor` reproduces OpenCV's float RGB -> Lab bit for bit: for sRGB input OpenCV interpolates a table
# of Lab at 33^3 RGB nodes, in fixed point (14 bits, weights in 1/16 of a cell); the table is read from OpenCV itself
# at the nodes (where the interpolation returns it exactly), once per device.
LAB_BASE, LAB_LUT_DIM, LAB_CELL_SHIFT, LAB_FRACTION_SHIFT = 1 << 14, 33, 9, 5
_LAB_TABLES: dict[str, torch.Tensor] = {}


def _lab_table(device: torch.device) -> torch.Tensor:
    """OpenCV's Lab table ``int32 (33^3) 3`` (L, a, b in 1/LAB_BASE units, a and b offset by 128), node-major."""
    key = str(device)
    if key not in _LAB_TABLES:
        g = np.arange(LAB_LUT_DIM, dtype=np.float32) / (LAB_LUT_DIM - 1)
        nodes = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 1, 3)  # (33^3) 1 3, RGB in [0, 1]
        lab = cv2.cvtColor(nodes, cv2.COLOR_RGB2Lab).reshape(-1, 3).astype(np.float64)
        fixed = np.stack([lab[:, 0] / 100, (lab[:, 1] + 128) / 256, (lab[:, 2] + 128) / 256], -1) * LAB_BASE
        _LAB_TABLES[key] = torch.from_numpy(np.rint(fixed).astype(np.int32)).to(device)
    return _LAB_TABLES[key]


def rgb_to_lab_tensor(rgb: torch.Tensor) -> torch.Tensor:
    """`rgb_to_lab` on a tensor, on its device (the colour work after the batch is transferred): ``uint8 ... 3 H W``
    RGB (channels first) -> ``float32 ... 3 H W`` Lab, equal to `rgb_to_lab` of the same pixels bit for bit
    (tests/test_device_color.py): OpenCV's fixed-point trilinear interpolation of its Lab table."""
    table = _lab_table(rgb.device)
    c = torch.round(rgb.float() / 255.0 * LAB_BASE).to(torch.int32)  # ... 3 H W, fixed-point RGB
    cell = c >> LAB_CELL_SHIFT  # ... 3 H W, the table cell (0..32)
    frac = (c >> LAB_FRACTION_SHIFT) & 15  # ... 3 H W, 1/16 steps inside it
    acc = torch.zeros((*rgb.shape[:-3], *rgb.shape[-2:], 3), dtype=torch.int32, device=rgb.device)  # ... H W 3
    for corner in range(8):
        offset = torch.tensor([(corner >> 2) & 1, (corner >> 1) & 1, corner & 1], device=rgb.device)[:, None, None]
        node = (cell + offset).clamp_max(LAB_LUT_DIM - 1)  # ... 3 H W
        weight = torch.where(offset.bool(), frac, 16 - frac).prod(dim=-3)  # ... H W, in 1/4096
        flat = (node[..., 0, :, :] * LAB_LUT_DIM + node[..., 1, :, :]) * LAB_LUT_DIM + node[..., 2, :, :]
        acc += table[flat.long()] * weight[..., None]  # ... H W 3
    fixed = ((acc + 2048) >> 12).float() / LAB_BASE  # ... H W 3
    lab = torch.stack([fixed[..., 0] * 100.0, fixed[..., 1] * 256.0 - 128.0, fixed[..., 2] * 256.0 - 128.0], -3)
    return lab  # ... 3 H W


def ab_at_resolution(lab: np.ndarray, grid_hw: tuple[int, int]) -> np.ndarray:
    """Lab ``float32 T H W 3`` -> ab ``float32 T 2 h w`` at the feature grid (area averaging: each cell's mean ab)."""
    h, w = grid_hw
    ab = [cv2.resize(frame[..., 1:], (w, h), interpolation=cv2.INTER_AREA) for frame in lab]  # h w 2 each
    return np.ascontiguousarray(np.stack(ab).transpose(0, 3, 1, 2))


def nearest_bin(ab, centroids: torch.Tensor) -> torch.Tensor:
    """ab ``... 2`` (channels last) -> ``long ...`` index of the nearest of the ``float32 K 2`` centroids (squared
    Euclidean in ab): the bin rule of `ColorQuantizer.assign`, for callers that hold the centroids tensor (the loss)."""
    ab = torch.as_tensor(ab, dtype=torch.float32, device=centroids.device)
    d2 = ((ab[..., None, :] - centroids) ** 2).sum(-1)  # ... K
    return d2.argmin(-1)


class ColorQuantizer:
    """Nearest-centroid color bins over ab (the paper's quantized color space for the cross-entropy loss).

    centroids: ``K 2`` (a, b). Works on torch tensors (numpy arrays are converted); keeps them on their device.
    """

    def __init__(self, centroids):
        c = torch.as_tensor(np.asarray(centroids) if not isinstance(centroids, torch.Tensor) else centroids)
        if c.ndim != 2 or c.shape[1] != 2 or len(c) < 1:
            raise InputError(f"color centroids must be K x 2 (a, b), got shape {tuple(c.shape)}")
        self.centroids = c.float()  # K 2

    @property
    def num_colors(self) -> int:
        return len(self.centroids)

    def to(self, device) -> ColorQuantizer:
        self.centroids = self.centroids.to(device)
        return self

    def assign(self, ab) -> torch.Tensor:
        """ab ``... 2`` (channels last) -> ``long ...`` index of the nearest centroid (squared Euclidean in ab)."""
        return nearest_bin(ab, self.centroids)

    def one_hot(self, ab) -> torch.Tensor:
        """ab ``B 2 h w`` (channels first, as in a batch) -> ``float32 B K h w`` one-hot of the nearest bin."""
        ab = torch.as_tensor(ab, dtype=torch.float32, device=self.centroids.device)
        idx = self.assign(ab.movedim(-3, -1))  # B h w
        return torch.nn.functional.one_hot(idx, self.num_colors).movedim(-1, -3).float()

    def decode(self, labels, argmax: bool = False) -> torch.Tensor:
        """Back to ab.

        - ``long ...`` bin indices -> ``float32 ... 2`` (the centroids, channels last);
        - ``float ... K h w`` bin probabilities -> ``float32 ... 2 h w``: the expected ab (sum_k p_k c_k), or the
          most likely bin's centroid with ``argmax=True`` (sharper, no desaturation by averaging).
        """
        labels = torch.as_tensor(labels, device=self.centroids.device)
        if not labels.is_floating_point():
            return self.centroids[labels]
        if argmax:
            return self.centroids[labels.argmax(-3)].movedim(-1, -3)
        return torch.einsum("...khw,kc->...chw", labels.float(), self.centroids)


def fit_centroids(ab_samples: np.ndarray, k: int = 16, seed: int = 0, n_init: int = 4) -> np.ndarray:
    """k-means (scikit-learn, fixed random_state) over ab samples ``N 2`` -> ``float32 K 2``.

    Centroids are sorted by (a, b) so the bin order does not depend on k-means' label permutation.
    """
    from sklearn.cluster import KMeans

    x = np.asarray(ab_samples, np.float32).reshape(-1, 2)
    x = x[np.isfinite(x).all(1)]
    if len(np.unique(x, axis=0)) < k:
        raise InputError(f"fit_centroids needs at least k={k} distinct ab samples, got {len(x)}; sample more pixels")
    km = KMeans(n_clusters=k, n_init=n_init, random_state=seed).fit(x)
    c = km.cluster_centers_.astype(np.float32)
    return c[np.lexsort((c[:, 1], c[:, 0]))]


def save_centroids(path: str | os.PathLike, centroids) -> Path:
    """Write ``K 2`` float32 centroids as .npy (atomic)."""
    c = np.asarray(torch.as_tensor(centroids).cpu(), np.float32)
    ColorQuantizer(c)  # same shape check as on load
    path = Path(path)
    if path.suffix != ".npy":
        raise InputError(f"{path}: color centroids are saved as .npy; give a path ending in .npy")
    with atomic_path(path) as tmp:
        np.save(tmp, c)
    return path


def load_centroids(path: str | os.PathLike) -> np.ndarray:
    """Read ``K 2`` float32 centroids from .npy; InputError naming the file if it is missing or not K x 2."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no color centroids file; run `vidcolor fit-colors` first or fix the path")
    try:
        c = np.load(path, allow_pickle=False)
    except Exception as err:
        raise InputError(
            f"{path}: not a .npy centroids file ({type(err).__name__}); re-run `vidcolor fit-colors`"
        ) from err
    if (
        c.ndim != 2
        or c.shape[1] != 2
        or len(c) < 1
        or not np.issubdtype(c.dtype, np.number)
        or not np.isfinite(c).all()
    ):
        raise InputError(
            f"{path}: expected finite K x 2 (a, b) centroids, got {c.dtype} {c.shape}; re-run `vidcolor fit-colors`"
        )
    return c.astype(np.float32)
