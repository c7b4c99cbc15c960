"""Image files: RGB PNG/JPEG read and write, palette (indexed) PNG masks with the DAVIS palette. Atomic writes."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from PIL import Image

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path
from vidcolor.io.paths import input_path


def davis_palette(n: int = 256) -> np.ndarray:
    """The DAVIS (= PASCAL VOC) color map, `uint8 n 3` RGB: id 1 red (128,0,0), 2 green, 3 olive, ...

    Bit-interleaving of the id into the high bits of R, G, B, as in the VOC devkit `labelcolormap`.
    """
    ids = np.arange(n)
    palette = np.zeros((n, 3), dtype=np.int64)
    for shift in range(8):
        for channel in range(3):
            bit = (ids >> (shift * 3 + channel)) & 1
            palette[:, channel] |= bit << (7 - shift)
    return palette.astype(np.uint8)


DAVIS_PALETTE = davis_palette()  # 256 3 uint8


def open_image(path: Path, what: str = "image", size_hw: tuple[int, int] | None = None) -> Image.Image:
    """`path` opened by PIL, its header read and nothing decoded yet: refused (one InputError) when it is larger than
    PIL decodes safely (a few KB of PNG can claim 20000x20000 pixels) or, with `size_hw`, not that ``H W``."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            im = Image.open(path)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise InputError(
            f"{path}: {what} of more than {Image.MAX_IMAGE_PIXELS} pixels, refused before decoding; "
            "give one at the video's size"
        ) from None
    if size_hw is not None and (im.height, im.width) != tuple(size_hw):
        im.close()
        raise InputError(
            f"{path}: {what} is {im.width}x{im.height} but the video is {size_hw[1]}x{size_hw[0]}; "
            "give the first frame's mask at the video's size"
        )
    return im


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """Read an image as `np.uint8 H W 3` RGB."""
    path = input_path(path)
    if not path.is_file():
        raise InputError(f"{path}: image not found")
    try:
        with open_image(path) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    except OSError as err:
        raise InputError(f"{path}: cannot read image ({err}); re-export it as PNG or JPEG") from err


def write_rgb(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write `uint8 H W 3` RGB (format from the suffix), atomically."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp)


def read_label_png(path: str | os.PathLike, size_hw: tuple[int, int] | None = None) -> np.ndarray:
    """Read a mask PNG as `np.uint8 H W` object ids (`size_hw`: refused unless it is that ``H W``, before decoding).

    As the official DAVIS scorer reads them: the raw values are the ids, 255 is kept (callers treat it as void),
    for palette ('P', DAVIS-2017) and gray ('L', 'I') PNGs alike, with one exception: a gray PNG whose values are
    only 0 and 255 is a DAVIS-2016 binary mask, read as object 1 on background ('1' mode PNGs likewise).
    """
    path = input_path(path)
    if not path.is_file():
        raise InputError(f"{path}: mask not found")
    try:
        with open_image(path, "mask", size_hw) as im:
            mode = im.mode
            if mode == "P":
                return np.asarray(im, dtype=np.uint8).copy()
            if mode == "1":
                return np.asarray(im, dtype=np.uint8).copy()
            if mode in ("L", "I", "I;16"):
                arr = np.asarray(im)
                if arr.size and (arr.min() < 0 or arr.max() > 255):
                    raise InputError(
                        f"{path}: gray mask holds values {int(arr.min())}..{int(arr.max())}; object "
                        "ids must lie in 0..255 (255 = void)"
                    )
                arr = arr.astype(np.uint8)
                if np.isin(arr, (0, 255)).all():  # DAVIS-2016 form: 0 background, 255 the object
                    return (arr == 255).astype(np.uint8)
                return arr
    except OSError as err:
        raise InputError(f"{path}: cannot read mask ({err})") from err
    raise InputError(f"{path}: mask in mode {mode!r}; expected a palette ('P') or gray ('L') PNG of object ids")


def write_label_png(path: str | os.PathLike, labels: np.ndarray, palette: np.ndarray = DAVIS_PALETTE) -> None:
    """Write `int H W` object ids (0..255) as a palette PNG, atomically."""
    labels = np.asarray(labels)
    if labels.ndim != 2 or labels.min(initial=0) < 0 or labels.max(initial=0) > 255:
        raise InputError(f"{path}: labels must be H W ids in 0..255, got shape {labels.shape}")
    im = Image.fromarray(labels.astype(np.uint8))  # mode L; putpalette makes it P
    im.putpalette(np.asarray(palette, dtype=np.uint8).reshape(-1).tolist())
    with atomic_path(path) as tmp:
        im.save(tmp, format="PNG")
