"""Clip augmentation in pixels: crop boxes (random, moved, jittered), the same crop over a clip, a photo under a
known motion with its cell correspondence, rescaling, and photometric jitter of the lightness.

A box is ``(x0, y0, width, height)`` in pixels of the frame as read; a frame is ``uint8 H W 3`` RGB.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

Box = tuple[int, int, int, int]  # x0, y0, width, height in pixels of the frame as read


def random_crop_box(
    h: int, w: int, rng: np.random.Generator, min_area: float = 0.4, max_aspect: float = 4 / 3, side: int | None = None
) -> Box:
    """A random box covering min_area..1 of an h x w frame, aspect (width / height) within 1/max_aspect..max_aspect.
    side: a square box of side x side pixels instead (capped at the frame), at a random place."""
    if side is not None:
        cw, ch = min(int(side), w), min(int(side), h)
        return int(rng.integers(0, w - cw + 1)), int(rng.integers(0, h - ch + 1)), cw, ch
    area = rng.uniform(min_area, 1.0) * h * w
    aspect = np.exp(rng.uniform(-np.log(max_aspect), np.log(max_aspect)))  # width / height
    cw = int(round(min(np.sqrt(area * aspect), w)))
    ch = int(round(min(np.sqrt(area / aspect), h)))
    x0, y0 = int(rng.integers(0, w - cw + 1)), int(rng.integers(0, h - ch + 1))
    return x0, y0, cw, ch


def moved_box(box: Box, h: int, w: int, shift_xy_px: tuple[float, float] = (0.0, 0.0), scale: float = 1.0) -> Box:
    """`box` with its centre moved by ``(dx, dy)`` pixels and its sides multiplied by `scale` (capped at the frame),
    then pushed back inside the h x w frame where it sticks out (its size is kept, its move is cut short)."""
    x0, y0, cw, ch = box
    nw, nh = min(max(int(round(cw * scale)), 1), w), min(max(int(round(ch * scale)), 1), h)
    cx, cy = x0 + cw / 2 + shift_xy_px[0], y0 + ch / 2 + shift_xy_px[1]
    nx = int(np.clip(round(cx - nw / 2), 0, w - nw))
    ny = int(np.clip(round(cy - nh / 2), 0, h - nh))
    return nx, ny, nw, nh


def jittered_box(box: Box, h: int, w: int, rng: np.random.Generator, shift: float, scale: float) -> Box:
    """`box` moved by up to ``shift`` of its width / height in x / y (uniform) and scaled by a factor drawn
    log-uniformly in [1 / (1 + scale), 1 + scale]: the target frame's own crop against its references' `box`."""
    dx, dy = rng.uniform(-shift, shift, size=2) * (box[2], box[3])
    s = float(np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale))))
    return moved_box(box, h, w, (float(dx), float(dy)), s)


def crop_frames(frames: Sequence[np.ndarray], boxes: Sequence[Box], flip: bool = False) -> list[np.ndarray]:
    """Frame t cropped to boxes[t] (``uint8 h_t w_t 3`` each; sizes may differ), mirrored left-right if `flip`."""
    out = []
    for frame, (x0, y0, cw, ch) in zip(frames, boxes):
        crop = frame[y0 : y0 + ch, x0 : x0 + cw]
        out.append(np.ascontiguousarray(crop[:, ::-1] if flip else crop))
    return out


def augment_clip(
    frames: np.ndarray,
    rng: np.random.Generator,
    min_area: float = 0.4,
    max_aspect: float = 4 / 3,
    flip: bool = True,
    target_shift: float = 0.0,
    target_scale: float = 0.0,
    side: int | None = None,
) -> list[np.ndarray]:
    """Random resized crop and horizontal flip, the SAME for every frame of the clip (so motion stays intact).

    frames: ``uint8 T H W 3`` -> T crops ``uint8 h' w' 3`` (a box covering min_area..1 of the frame area).
    target_shift / target_scale > 0 (off in the paper): the LAST frame (the target) gets its own box, the
    references' box moved by up to target_shift of its sides and scaled by up to 1 + target_scale
    (`jittered_box`), so copying colors "from the same place" is wrong by a random displacement.
    side: square crops of side x side pixels (`random_crop_box`), i.e. no rescaling by the crop.
    """
    t, h, w, _ = frames.shape
    box = random_crop_box(h, w, rng, min_area, max_aspect, side)
    mirror = bool(flip and rng.random() < 0.5)
    boxes = [box] * t
    if target_shift > 0 or target_scale > 0:
        boxes[-1] = jittered_box(box, h, w, rng, target_shift, target_scale)
    return crop_frames(frames, boxes, mirror)


def photo_clip(
    image: np.ndarray,
    num_frames: int,
    rng: np.random.Generator,
    shift: float = 0.05,
    scale: float = 0.05,
    min_area: float = 0.3,
    max_aspect: float = 4 / 3,
    side: int | None = None,
) -> tuple[list[np.ndarray], list[Box], bool]:
    """A clip made from ONE real image under a known random motion: a random box (`random_crop_box`) moving at a
    constant velocity of up to `shift` of its sides per frame and zooming by a constant factor of up to
    1 + `scale` per frame (frame t: box moved by t * v, scaled by s ** t), all mirrored or none.

    image ``uint8 H W 3`` -> (`num_frames` crops ``uint8 h_t w_t 3``, their boxes, mirrored).
    """
    h, w, _ = image.shape
    box = random_crop_box(h, w, rng, min_area, max_aspect, side)
    v = rng.uniform(-shift, shift, size=2) * (box[2], box[3])  # px per frame (x, y)
    s = float(np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale))))
    boxes = [moved_box(box, h, w, (float(v[0] * i), float(v[1] * i)), s**i) for i in range(num_frames)]
    mirror = bool(rng.random() < 0.5)
    return crop_frames([image] * num_frames, boxes, flip=mirror), boxes, mirror


def rescale_frames(frames: np.ndarray, short_side: float) -> np.ndarray:
    """Frames ``uint8 T H W 3`` resized (aspect kept) so that min(H, W) = round(short_side): ``uint8 T H' W' 3``."""
    h, w = frames.shape[1:3]
    f = float(short_side) / min(h, w)
    size_wh = (max(int(round(w * f)), 1), max(int(round(h * f)), 1))
    interp = cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR
    return np.stack([cv2.resize(frame, size_wh, interpolation=interp) for frame in frames])


def jitter_lightness(L: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """Independent photometric changes of each frame's lightness, so that matching cannot rely on equal
    intensities (a moved photo is otherwise pixel-identical to itself): L ``float T H W`` in [0, 100] -> same.

    Per frame, with s = `strength`: contrast about the frame mean x e^U(-s, s), brightness + U(-s, s) * 25,
    gamma e^U(-s, s), a Gaussian blur of sigma U(0, 5 s) px half of the time, noise of std U(0, 10 s); clipped.
    """
    out = np.empty_like(L, dtype=np.float32)
    for t, frame in enumerate(np.asarray(L, np.float32)):
        c, b, g = (
            np.exp(rng.uniform(-strength, strength)),
            rng.uniform(-strength, strength) * 25,
            np.exp(rng.uniform(-strength, strength)),
        )
        x = (frame - frame.mean()) * c + frame.mean() + b
        x = 100.0 * (np.clip(x, 0, 100) / 100.0) ** g
        if rng.random() < 0.5:
            x = cv2.GaussianBlur(x, (0, 0), sigmaX=max(float(rng.uniform(0, 5 * strength)), 1e-3))
        x = x + rng.normal(0.0, rng.uniform(0, 10 * strength), size=x.shape)
        out[t] = np.clip(x, 0, 100)
    return out


def box_correspondence(src: Box, dst: Box, size: int, stride: int, flip: bool = False) -> np.ndarray:
    """Where each feature cell of the crop `src` is in the crop `dst` of the same image, both resized to
    size x size (``h = w = size // stride`` cells, row-major; mirrored when `flip`): ``int64 h*w``, the index of
    the `dst` cell holding the image point at the `src` cell's centre, -1 where it falls outside `dst`."""
    n = size // stride
    c = (np.arange(n) + 0.5) * stride  # cell centres, px of the resized crop
    idx = []
    for axis in (0, 1):  # x, then y
        u = size - c if (flip and axis == 0) else c  # un-mirrored coordinate in the resized crop
        world = src[axis] + u * src[2 + axis] / size  # px of the image
        v = (world - dst[axis]) * size / dst[2 + axis]  # in the resized dst crop
        v = size - v if (flip and axis == 0) else v
        cell = np.floor(v / stride).astype(np.int64)
        idx.append(np.where((cell >= 0) & (cell < n), cell, -1))
    cx, cy = np.meshgrid(idx[0], idx[1], indexing="xy")  # n n each, [row = y, col = x]
    return np.where((cx >= 0) & (cy >= 0), cy * n + cx, -1).reshape(-1)
