"""Layered synthetic motion clips (like FlyingChairs for flow networks): a real background photo under a smooth camera
motion, with 1..N segments cut from another photo moving over it, each under its own affine motion, and the exact
cell-to-cell match between the last two frames.

Coordinates are continuous pixel coordinates ``(x, y)``, x to the right and y down, with pixel ``[i, j]`` covering
``[j, j + 1) x [i, i + 1)`` (its centre at ``(j + 0.5, i + 0.5)``); a feature cell ``[i, j]`` of stride s covers
``[j s, (j + 1) s) x [i s, (i + 1) s)`` and its centre is ``((j + 0.5) s, (i + 0.5) s)``, as in
`clips.box_correspondence`.

A `Scene` is a list of `Layer` s, bottom (the background) first, each a texture (``uint8 h w 3``), a hard shape
mask (``bool h w``; None: the whole texture) and a `Motion` that maps frame points to texture points in every frame.
`render_scene` composites the layers (anti-aliased edges, later layers over earlier ones) and applies per-frame
lighting and blur; `top_layer`, `track_points` and `cell_match` use the hard masks only, so what they say follows
from the motions exactly. `layered_clip` draws a random scene from two photos and returns its frames and match.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from vidcolor.errors import InputError

PHOTO_EXTS = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")


class SkippedPhotoWarning(UserWarning):
    """A photo left out of a photo folder: no image decoder recognises the file."""


# ---------------------------------------------------------------------------------------------------- photos


@dataclass
class PhotoList:
    """The readable photos of a folder (sorted) and the ones left out (path, reason)."""

    paths: list[Path]
    skipped: list[tuple[str, str]] = field(default_factory=list)

    @property
    def num_skipped(self) -> int:
        return len(self.skipped)


def load_photos(folder: str | os.PathLike) -> PhotoList:
    """The photos directly in `folder` (image extensions, hidden files left out), sorted by name.

    A file no OpenCV decoder recognises (checked from its header, nothing is decoded) is left out with ONE
    SkippedPhotoWarning naming it and counted in `PhotoList.num_skipped`. InputError for a missing folder or one
    with no readable photo.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such photo folder; fetch one with scripts/fetch_package_photos.sh {folder}")
    paths, skipped = [], []
    for path in sorted(p for p in folder.iterdir() if p.suffix.lower() in PHOTO_EXTS and not p.name.startswith(".")):
        if path.is_file() and path.stat().st_size > 0 and cv2.haveImageReader(str(path)):
            paths.append(path)
            continue
        skipped.append((str(path), "not an image OpenCV can read"))
        warnings.warn(f"skipping photo {path}: not an image OpenCV can read", SkippedPhotoWarning, stacklevel=2)
    if not paths:
        raise InputError(
            f"{folder}: no readable photo ({', '.join(PHOTO_EXTS)}); "
            f"fetch some with scripts/fetch_package_photos.sh {folder}"
        )
    return PhotoList(paths, skipped)


def read_photo(path: str | os.PathLike) -> np.ndarray:
    """One photo as RGB ``uint8 H W 3`` (gray and 16-bit images converted); InputError if it cannot be decoded."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)  # H W 3 BGR uint8
    if image is None:
        raise InputError(f"{path}: cannot decode this image; delete it or fetch it again")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


# ---------------------------------------------------------------------------------------------------- scene


def rotation(angle: float) -> np.ndarray:
    """``float64 2 2``: rotation by `angle` radians (from x towards y, i.e. clockwise on screen)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Motion:
    """Where a layer is in each frame: frame point ``x`` of frame t and texture point ``q`` (both ``(x, y)``) are the
    same surface point when

        x = center_xy + t * velocity_xy + scale * zoom ** t * R(angle + t * spin) @ (q - anchor_xy)

    (constant velocity, spin in radians per frame, zoom factor per frame; R: `rotation`). A static layer drawn
    1:1 with its texture's top-left corner at the frame's is ``Motion(anchor_xy=(0, 0), center_xy=(0, 0))``.
    """

    anchor_xy: tuple[float, float]
    center_xy: tuple[float, float]
    velocity_xy: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0
    spin: float = 0.0
    scale: float = 1.0
    zoom: float = 1.0

    def to_frame(self, t: int) -> np.ndarray:
        """``float64 2 3``: texture point ``(x, y, 1)`` -> its frame point in frame t."""
        lin = self.scale * self.zoom**t * rotation(self.angle + t * self.spin)  # 2 2
        center = np.asarray(self.center_xy, np.float64) + t * np.asarray(self.velocity_xy, np.float64)  # 2
        return np.concatenate([lin, (center - lin @ np.asarray(self.anchor_xy, np.float64))[:, None]], axis=1)

    def to_layer(self, t: int) -> np.ndarray:
        """``float64 2 3``: frame point ``(x, y, 1)`` of frame t -> its texture point (inverse of `to_frame`)."""
        return np.asarray(cv2.invertAffineTransform(self.to_frame(t)), np.float64)


@dataclass(frozen=True)
class Layer:
    """A texture ``uint8 h w 3`` (RGB), the hard shape of the layer on it (``bool h w``; None: the whole texture)
    and its `Motion`. A frame point belongs to the layer when its texture point lies inside the texture and, with a
    mask, in a True pixel of it (the pixel containing the point)."""

    texture: np.ndarray
    motion: Motion
    mask: np.ndarray | None = None

    def contains(self, t: int, points_xy: np.ndarray) -> np.ndarray:
        """``bool N``: which frame points ``float N 2 (x, y)`` of frame t the layer covers (hard ownership)."""
        q = apply_affine(self.motion.to_layer(t), points_xy)  # N 2
        h, w = self.texture.shape[:2]
        inside = (q[:, 0] >= 0) & (q[:, 0] < w) & (q[:, 1] >= 0) & (q[:, 1] < h)
        if self.mask is None:
            return inside
        col = np.clip(np.floor(q[:, 0]).astype(np.int64), 0, w - 1)
        row = np.clip(np.floor(q[:, 1]).astype(np.int64), 0, h - 1)
        return inside & self.mask[row, col]


@dataclass(frozen=True)
class Scene:
    """`num_frames` frames of `size` x `size` pixels: `layers` bottom first (layers[0]: the background), and
    per-frame photometric changes: RGB gain ``float T 3``, bias ``float T 3`` (0..255 scale: out = in * gain + bias)
    and Gaussian blur sigma ``float T`` in pixels (0: none)."""

    size: int
    num_frames: int
    layers: list[Layer]
    gain: np.ndarray
    bias: np.ndarray
    blur: np.ndarray

    @classmethod
    def plain(cls, size: int, num_frames: int, layers: list[Layer]) -> Scene:
        """A scene without lighting change or blur."""
        return cls(
            size, num_frames, list(layers), np.ones((num_frames, 3)), np.zeros((num_frames, 3)), np.zeros(num_frames)
        )


def apply_affine(matrix: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """``float64 2 3`` affine map applied to points ``float N 2 (x, y)`` -> ``float64 N 2 (x, y)``."""
    p = np.asarray(points_xy, np.float64).reshape(-1, 2)  # N 2
    return p @ matrix[:, :2].T + matrix[:, 2]


def pixel_affine(matrix: np.ndarray) -> np.ndarray:
    """A frame -> texture map in continuous coordinates (``float64 2 3``) as cv2.warpAffine's inverse map, which
    works on pixel indices (pixel centres at integers): q_idx = A (x_idx + 0.5) - 0.5."""
    lin = matrix[:, :2]
    return np.concatenate([lin, (lin @ np.full(2, 0.5) + matrix[:, 2] - 0.5)[:, None]], axis=1)


def warp(image: np.ndarray, matrix: np.ndarray, box: tuple[int, int, int, int], border: int) -> np.ndarray:
    """`image` (``h w`` or ``h w C``) seen through the frame -> texture map `matrix`, over the frame pixels
    ``box = (x0, y0, x1, y1)``, bilinear: ``float32 (y1-y0) (x1-x0) [C]``."""
    x0, y0, x1, y1 = box
    shifted = matrix.copy()
    shifted[:, 2] += matrix[:, :2] @ np.array([x0, y0], np.float64)  # box pixel (0, 0) is frame pixel (x0, y0)
    return cv2.warpAffine(
        image,
        pixel_affine(shifted),
        (x1 - x0, y1 - y0),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=border,
    ).astype(np.float32)


def layer_box(layer: Layer, t: int, size: int) -> tuple[int, int, int, int]:
    """The frame pixels ``(x0, y0, x1, y1)`` that the layer's texture reaches in frame t, within the frame (with
    room for the bilinear fringe: half a texture pixel beyond its edge, + 1 px)."""
    h, w = layer.texture.shape[:2]
    to_frame = layer.motion.to_frame(t)
    corners = apply_affine(to_frame, np.array([[0, 0], [w, 0], [0, h], [w, h]], np.float64))  # 4 2
    pad = 1 + 0.5 * np.abs(to_frame[:, :2]).sum(axis=1)  # 2 (x, y)
    lo = np.clip(np.floor(corners.min(0) - pad), 0, size).astype(int)
    hi = np.clip(np.ceil(corners.max(0) + pad), 0, size).astype(int)
    return int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1])


def render_frame(scene: Scene, t: int) -> np.ndarray:
    """Frame t of the scene: layers composited bottom to top with anti-aliased edges (the bilinearly warped hard
    mask as alpha), then ``* gain + bias`` and the frame's blur: ``uint8 S S 3``."""
    s = scene.size
    frame = np.zeros((s, s, 3), np.float32)  # S S 3
    for layer in scene.layers:
        to_layer = layer.motion.to_layer(t)
        box = layer_box(layer, t, s)
        x0, y0, x1, y1 = box
        if x1 <= x0 or y1 <= y0:
            continue
        color = warp(layer.texture, to_layer, box, cv2.BORDER_REFLECT_101)  # h' w' 3
        mask = np.ones(layer.texture.shape[:2], np.uint8) if layer.mask is None else layer.mask.astype(np.uint8)
        alpha = warp(mask * np.uint8(255), to_layer, box, cv2.BORDER_CONSTANT)[..., None] / 255.0  # h' w' 1
        under = frame[y0:y1, x0:x1]  # h' w' 3
        frame[y0:y1, x0:x1] = under + (color - under) * alpha
    frame = frame * scene.gain[t].astype(np.float32) + scene.bias[t].astype(np.float32)
    if scene.blur[t] > 0:
        frame = cv2.GaussianBlur(frame, (0, 0), sigmaX=float(scene.blur[t]))
    return np.clip(np.rint(frame), 0, 255).astype(np.uint8)


def render_scene(scene: Scene) -> np.ndarray:
    """All frames of the scene: ``uint8 T S S 3`` (RGB)."""
    return np.stack([render_frame(scene, t) for t in range(scene.num_frames)])


def top_layer(scene: Scene, t: int, points_xy: np.ndarray) -> np.ndarray:
    """``int64 N``: index in ``scene.layers`` of the top layer at each frame point ``float N 2 (x, y)`` of frame
    t by hard ownership (the last layer that `Layer.contains` it), -1 where none does."""
    points_xy = np.asarray(points_xy, np.float64).reshape(-1, 2)  # N 2
    owner = np.full(len(points_xy), -1, np.int64)
    for i, layer in enumerate(scene.layers):
        owner[layer.contains(t, points_xy)] = i
    return owner


def track_points(scene: Scene, points_xy: np.ndarray, src: int, dst: int) -> tuple[np.ndarray, np.ndarray]:
    """Where the surface points at ``float N 2 (x, y)`` of frame `src` are in frame `dst`.

    -> (``float64 N 2 (x, y)``: each point moved by the motion of its top layer in `src`; ``bool N`` visible: the
    point has a top layer in `src`, lands inside the frame in `dst`, and the same layer is on top there).
    """
    points_xy = np.asarray(points_xy, np.float64).reshape(-1, 2)  # N 2
    owner = top_layer(scene, src, points_xy)  # N
    moved = np.full_like(points_xy, np.nan)  # N 2
    for i in np.unique(owner[owner >= 0]):
        motion = scene.layers[i].motion
        sel = owner == i
        moved[sel] = apply_affine(motion.to_frame(dst), apply_affine(motion.to_layer(src), points_xy[sel]))
    s = scene.size
    inside = np.all((moved >= 0) & (moved < s), axis=1)  # N (False for NaN)
    visible = inside & (owner >= 0)
    visible[visible] = top_layer(scene, dst, moved[visible]) == owner[visible]
    return moved, visible


def cell_centers(size: int, stride: int) -> np.ndarray:
    """``float64 (h*w) 2 (x, y)``: centres of the feature cells, row-major, h = w = size // stride."""
    c = (np.arange(size // stride) + 0.5) * stride
    cx, cy = np.meshgrid(c, c, indexing="xy")  # h w each, [row = y, col = x]
    return np.stack([cx.reshape(-1), cy.reshape(-1)], axis=1)


def cell_match(
    scene: Scene, stride: int, margin: float | None = None, target: int = -1, reference: int = -2
) -> np.ndarray:
    """The true match of each feature cell of frame `target` in frame `reference` (default: the last frame and the
    one before it), ``int64 h*w`` (h = w = size // stride, row-major; `clips.box_correspondence`'s convention):
    the index of the reference cell holding the same surface point, -1 where unknown.

    Rule (hard ownership, `top_layer`): take the cell centre c and the four probes c + (+-m, +-m), m = `margin`
    pixels (default stride / 4; 0: the centre alone). The cell is matched when all five have the same top layer L
    in the target, and all five moved by L's motion (`track_points`) are inside the reference frame with L on top
    there; the match is the reference cell containing the moved centre. Otherwise -1: the point is occluded in the
    reference or leaves the frame, or the cell lies on a layer boundary in either frame.
    """
    n = scene.size // stride
    t, r = target % scene.num_frames, reference % scene.num_frames
    m = stride / 4 if margin is None else float(margin)
    centers = cell_centers(scene.size, stride)  # N 2
    offsets = np.array([[0, 0], [-m, -m], [m, -m], [-m, m], [m, m]])  # 5 2
    probes = (offsets[:, None, :] + centers[None]).reshape(-1, 2)  # (5 N) 2
    owner = top_layer(scene, t, probes).reshape(5, -1)  # 5 N
    moved, visible = track_points(scene, probes, t, r)  # (5 N) 2, (5 N)
    ok = np.all(visible.reshape(5, -1), axis=0) & np.all(owner == owner[:1], axis=0)  # N
    cell = np.floor(np.nan_to_num(moved[: len(centers)]) / stride).astype(np.int64)  # N 2 (x, y)
    cell = np.clip(cell, 0, n - 1)
    return np.where(ok, cell[:, 1] * n + cell[:, 0], -1).astype(np.int64)


# ---------------------------------------------------------------------------------------------- random scenes


def polar(rng: np.random.Generator, max_length: float) -> np.ndarray:
    """``float64 2 (x, y)``: a vector of length U(0, max_length) in a uniform direction."""
    a = rng.uniform(-np.pi, np.pi)
    return rng.uniform(0.0, max_length) * np.array([np.cos(a), np.sin(a)])


def log_uniform(rng: np.random.Generator, change: float) -> float:
    """A factor drawn log-uniformly in [1 / (1 + change), 1 + change]."""
    return float(np.exp(rng.uniform(-np.log1p(change), np.log1p(change))))


def resize_to(image: np.ndarray, size_wh: tuple[int, int]) -> np.ndarray:
    """`image` resized to (width, height): area averaging when shrinking, bilinear when enlarging."""
    shrink = size_wh[0] < image.shape[1] and size_wh[1] < image.shape[0]
    return cv2.resize(image, size_wh, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def polygon_mask(side: int, rng: np.random.Generator) -> np.ndarray:
    """``bool side side``: a random star-shaped polygon of 3..9 vertices, 0.25..0.45 of the side from the centre."""
    k = int(rng.integers(3, 10))
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    radii = rng.uniform(0.25, 0.45, k) * side
    pts = side / 2 + radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)  # k 2 (x, y)
    mask = np.zeros((side, side), np.uint8)
    cv2.fillPoly(mask, [np.round(pts * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


def ellipse_mask(side: int, rng: np.random.Generator) -> np.ndarray:
    """``bool side side``: a filled ellipse with random half-axes (0.2..0.45 of the side) and orientation."""
    axes = (rng.uniform(0.2, 0.45, 2) * side * 16).round().astype(int)
    mask = np.zeros((side, side), np.uint8)
    center = (int(side * 8), int(side * 8))
    cv2.ellipse(
        mask,
        center,
        (int(axes[0]), int(axes[1])),
        float(rng.uniform(0, 180)),
        0,
        360,
        1,
        -1,
        lineType=cv2.LINE_8,
        shift=4,
    )
    return mask.astype(bool)


def blob_mask(side: int, rng: np.random.Generator) -> np.ndarray:
    """``bool side side``: smoothed noise under a radial window (radius 0.45 of the side), thresholded; its
    largest connected part."""
    g = int(rng.integers(3, 7))
    noise = cv2.resize(rng.uniform(0, 1, (g, g)).astype(np.float32), (side, side), interpolation=cv2.INTER_CUBIC)
    yy, xx = np.mgrid[0:side, 0:side]
    r2 = ((xx + 0.5 - side / 2) ** 2 + (yy + 0.5 - side / 2) ** 2) / (0.45 * side) ** 2
    heat = noise * np.clip(1.0 - r2, 0, None)  # side side
    mask = (heat > np.quantile(heat, rng.uniform(0.55, 0.8))).astype(np.uint8)
    num, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
    if num <= 1:
        return ellipse_mask(side, rng)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


SHAPES = (polygon_mask, ellipse_mask, blob_mask)


def random_mask(side: int, rng: np.random.Generator) -> np.ndarray:
    """``bool side side``: a polygon, an ellipse or a blob (equally likely)."""
    return SHAPES[int(rng.integers(len(SHAPES)))](side, rng)


def frame_corners(size: int) -> np.ndarray:
    """``float64 4 2 (x, y)``: the corners of a size x size frame."""
    return np.array([[0, 0], [size, 0], [0, size], [size, size]], np.float64)


def camera_layer(
    photo: np.ndarray,
    size: int,
    num_frames: int,
    rng: np.random.Generator,
    crop: tuple[float, float],
    shift: float,
    zoom: float,
    spin: float,
) -> Layer:
    """The background: a crop of `photo` (``uint8 H W 3``) seeing crop[0]..crop[1] of its short side across the
    frame at t = 0, under a camera motion of constant velocity (up to `shift` x size px per frame), zoom (up to
    1 + `zoom` per frame) and spin (up to `spin` rad per frame), placed so that every frame sees only the photo
    (zoomed further into the photo where the motion would leave it)."""
    h, w = photo.shape[:2]
    velocity, spin_, zoom_ = polar(rng, shift * size), float(rng.uniform(-spin, spin)), log_uniform(rng, zoom)
    side = min(h, w) * rng.uniform(*crop)  # photo px across the frame at t = 0
    motion = Motion((0.0, 0.0), (size / 2, size / 2), tuple(velocity), 0.0, spin_, 1.0, zoom_)
    offsets = np.concatenate([apply_affine(motion.to_layer(t), frame_corners(size)) for t in range(num_frames)])
    margin = 2.0
    while True:  # texture = the photo scaled by f = size / side; offsets are relative to the anchor
        f = size / side
        lo, hi = margin - offsets.min(0), np.array([w * f, h * f]) - margin - offsets.max(0)
        if np.all(lo <= hi) or side < 8:
            break
        side *= 0.8
    anchor = rng.uniform(lo, np.maximum(lo, hi))  # 2 (x, y), texture px of the whole scaled photo
    seen = (offsets + anchor) / f  # (4 T) 2, photo px
    x0, y0 = np.maximum(np.floor(seen.min(0) - margin / f), 0).astype(int)
    x1, y1 = np.minimum(np.ceil(seen.max(0) + margin / f), (w, h)).astype(int)
    tw, th = max(int(round((x1 - x0) * f)), 1), max(int(round((y1 - y0) * f)), 1)
    texture = resize_to(photo[y0:y1, x0:x1], (tw, th))  # th tw 3
    scale_xy = np.array([tw / (x1 - x0), th / (y1 - y0)])
    anchor_crop = (anchor / f - (x0, y0)) * scale_xy
    return Layer(texture, Motion(tuple(anchor_crop), (size / 2, size / 2), tuple(velocity), 0.0, spin_, 1.0, zoom_))


def segment_layer(
    photo: np.ndarray,
    size: int,
    num_frames: int,
    rng: np.random.Generator,
    extent: tuple[float, float],
    crop: tuple[float, float],
    shift: float,
    zoom: float,
    spin: float,
) -> Layer:
    """A foreground segment: a random shape (`random_mask`) extent[0]..extent[1] of the frame across, cut from a
    random place of `photo` (``uint8 H W 3``) seen at the scale of a crop covering crop[0]..crop[1] of its short
    side, moving at a constant velocity (up to `shift` x size px per frame) with spin and zoom (up to `spin` rad and
    1 + `zoom` per frame), centred at a uniform place of the middle 80% of the frame halfway through the clip."""
    h, w = photo.shape[:2]
    side = max(int(round(rng.uniform(*extent) * size)), 4)  # texture px = frame px at t = 0
    src = min(side * min(h, w) * rng.uniform(*crop) / size, min(h, w))  # photo px across the texture
    x0, y0 = int(rng.uniform(0, w - src + 1)), int(rng.uniform(0, h - src + 1))
    n = max(int(round(src)), 1)
    texture = resize_to(photo[y0 : y0 + n, x0 : x0 + n], (side, side))  # side side 3
    mask = random_mask(side, rng)  # side side
    velocity = polar(rng, shift * size)
    middle = rng.uniform(0.1, 0.9, 2) * size - velocity * (num_frames - 1) / 2
    motion = Motion(
        (side / 2, side / 2),
        tuple(middle),
        tuple(velocity),
        float(rng.uniform(-0.2, 0.2)),
        float(rng.uniform(-spin, spin)),
        1.0,
        log_uniform(rng, zoom),
    )
    return Layer(texture, motion, mask)


def random_scene(
    background: np.ndarray,
    foreground: np.ndarray,
    num_frames: int,
    size: int,
    rng: np.random.Generator,
    num_layers: tuple[int, int] = (1, 4),
    bg_crop: tuple[float, float] = (0.5, 1.0),
    bg_shift: float = 0.03,
    bg_zoom: float = 0.02,
    bg_spin: float = 0.02,
    fg_extent: tuple[float, float] = (0.2, 0.5),
    fg_crop: tuple[float, float] = (0.3, 1.0),
    fg_shift: float = 0.08,
    fg_zoom: float = 0.05,
    fg_spin: float = 0.05,
    lighting: float = 0.05,
    blur_prob: float = 0.2,
    blur_sigma: tuple[float, float] = (0.3, 1.5),
) -> Scene:
    """A random layered scene, drawn from `rng` only (the same rng state gives the same scene).

    background, foreground: RGB photos ``uint8 H W 3`` (any sizes). The background is `camera_layer`; over it
    num_layers[0]..num_layers[1] (inclusive) `segment_layer` s cut from `foreground`, in the order drawn (later ones
    on top). Motions are per frame, shifts in fractions of the frame side (defaults: real 6 fps clips, the camera
    up to 3% of the frame per frame, segments up to 8%), spins in radians per frame, zooms as factors 1 + z.
    Lighting per frame: gain e^(U(-l, l) + U(-l/2, l/2) per channel), bias U(-l, l) * 100 (l = `lighting`,
    0: none); each frame is blurred with probability `blur_prob` by a Gaussian of sigma U(*blur_sigma) px.
    """
    if background.ndim != 3 or foreground.ndim != 3:
        raise InputError(f"photos must be H W 3 RGB arrays, got shapes {background.shape} and {foreground.shape}")
    if num_frames < 2 or not 0 <= num_layers[0] <= num_layers[1]:
        raise InputError(
            f"a layered clip needs num_frames >= 2 and 0 <= num_layers[0] <= num_layers[1], got "
            f"{num_frames} and {tuple(num_layers)}"
        )
    layers = [camera_layer(background, size, num_frames, rng, bg_crop, bg_shift, bg_zoom, bg_spin)]
    for _ in range(int(rng.integers(num_layers[0], num_layers[1] + 1))):
        layers.append(segment_layer(foreground, size, num_frames, rng, fg_extent, fg_crop, fg_shift, fg_zoom, fg_spin))
    gain = np.exp(
        rng.uniform(-lighting, lighting, (num_frames, 1)) + rng.uniform(-lighting / 2, lighting / 2, (num_frames, 3))
    )  # T 3
    bias = np.repeat(rng.uniform(-lighting, lighting, (num_frames, 1)) * 100, 3, axis=1)  # T 3
    blur = np.where(rng.random(num_frames) < blur_prob, rng.uniform(*blur_sigma, num_frames), 0.0)  # T
    return Scene(size, num_frames, layers, gain, bias, blur)


def layered_clip(
    background: np.ndarray,
    foreground: np.ndarray,
    num_frames: int,
    size: int,
    stride: int,
    rng: np.random.Generator,
    num_layers: tuple[int, int] = (1, 4),
    margin: float | None = None,
    **scene_kwargs,
) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic clip with a known motion: background, foreground ``uint8 H W 3`` RGB photos ->
    (frames ``uint8 T size size 3`` RGB, match ``int64 h*w``, h = w = size // stride).

    The scene is `random_scene` (scene_kwargs: its motion, lighting and blur options); match[q] is the cell of the
    second-to-last frame (the last reference) holding the surface point at the centre of cell q (row-major) of
    the last frame (the target), -1 where it is occluded there, outside the frame, or on a layer boundary
    (`cell_match`'s rule, `margin` its probe offset). Everything is drawn from `rng`.
    """
    if size % stride:
        raise InputError(f"clip size {size} must be a multiple of the feature stride {stride}")
    scene = random_scene(background, foreground, num_frames, size, rng, num_layers, **scene_kwargs)
    return render_scene(scene), cell_match(scene, stride, margin)
