"""Preview one layered synthetic clip (vidcolor.data.layered): its frames and its true match field, as one PNG.

    python scripts/preview_layered.py PHOTO_DIR OUT.png [--seed N] [--size 256] [--stride 8] [--frames 4]

PHOTO_DIR: photos, e.g. from `bash scripts/fetch_package_photos.sh PHOTO_DIR`. The seed picks the two photos
(background, foreground) and the clip. Top row: the frames (the last is the target, the one before it the last
reference). Bottom row: the target with an arrow from each matched cell's centre to its match's centre in the
reference (every other cell); the displacement as a colour wheel (hue: direction, brightness: length up to
`--max-shift` px; grey: -1); the reference with the matched cells' centres marked; the target's unknown (-1) cells
in red.
"""

from __future__ import annotations

import argparse
import sys
import time

import cv2
import numpy as np

from vidcolor.data.layered import cell_centers, layered_clip, load_photos, read_photo
from vidcolor.errors import InputError


def displacement(match: np.ndarray, size: int, stride: int) -> np.ndarray:
    """``float64 N 2 (x, y)``: reference cell centre minus target cell centre (NaN where match is -1)."""
    centers = cell_centers(size, stride)  # N 2
    d = np.full_like(centers, np.nan)
    ok = match >= 0
    d[ok] = centers[match[ok]] - centers[ok]
    return d


def wheel(d: np.ndarray, n: int, max_shift: float, side: int) -> np.ndarray:
    """The displacement field ``N 2`` as an RGB colour-wheel picture ``uint8 side side 3``."""
    ok = ~np.isnan(d[:, 0])
    hsv = np.zeros((len(d), 3), np.float32)  # N 3
    hsv[:, 0] = (np.degrees(np.arctan2(np.nan_to_num(d[:, 1]), np.nan_to_num(d[:, 0]))) % 360) / 2
    hsv[:, 1] = 255
    hsv[:, 2] = 255 * np.clip(np.hypot(*np.nan_to_num(d).T) / max_shift, 0.15, 1)
    rgb = cv2.cvtColor(hsv.reshape(n, n, 3).astype(np.uint8), cv2.COLOR_HSV2RGB).reshape(-1, 3)
    rgb[~ok] = 128
    return cv2.resize(rgb.reshape(n, n, 3), (side, side), interpolation=cv2.INTER_NEAREST)


def arrows(target: np.ndarray, match: np.ndarray, stride: int) -> np.ndarray:
    """The target frame with an arrow from every other matched cell's centre to its match."""
    size = target.shape[0]
    out = (target * 0.6).astype(np.uint8)
    n = size // stride
    centers = cell_centers(size, stride)
    for q in np.flatnonzero(match >= 0):
        if (q // n) % 2 or (q % n) % 2:
            continue
        a, b = centers[q], centers[match[q]]
        cv2.arrowedLine(
            out, tuple(int(v) for v in a), tuple(int(v) for v in b), (255, 255, 0), 1, cv2.LINE_AA, tipLength=0.3
        )
    return out


def marks(reference: np.ndarray, match: np.ndarray, stride: int) -> np.ndarray:
    """The reference frame with the matched cells' centres as green dots."""
    out = (reference * 0.7).astype(np.uint8)
    centers = cell_centers(reference.shape[0], stride)
    for r in np.unique(match[match >= 0]):
        cv2.circle(out, tuple(int(v) for v in centers[r]), 1, (0, 255, 0), -1)
    return out


def unknown(target: np.ndarray, match: np.ndarray, stride: int) -> np.ndarray:
    """The target frame with its unknown (-1) cells tinted red."""
    n = target.shape[0] // stride
    bad = cv2.resize(
        (match < 0).reshape(n, n).astype(np.uint8), target.shape[:2][::-1], interpolation=cv2.INTER_NEAREST
    ).astype(bool)
    out = target.astype(np.float32)
    out[bad] = 0.4 * out[bad] + 0.6 * np.array([255, 0, 0])
    return out.astype(np.uint8)


def label(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("photo_dir")
    parser.add_argument("out")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--stride", type=int, default=8)
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--max-shift", type=float, default=32.0, help="px at full brightness in the colour wheel")
    args = parser.parse_args(argv)
    try:
        photos = load_photos(args.photo_dir).paths
        rng = np.random.default_rng(args.seed)
        i = int(rng.integers(len(photos)))
        j = (i + 1 + int(rng.integers(max(len(photos) - 1, 1)))) % len(photos)
        background, foreground = read_photo(photos[i]), read_photo(photos[j])
        t0 = time.perf_counter()
        frames, match = layered_clip(background, foreground, args.frames, args.size, args.stride, rng)
        ms = (time.perf_counter() - t0) * 1e3
    except InputError as err:
        print(f"preview_layered: {err}", file=sys.stderr)
        return 2
    n, s = args.size // args.stride, args.size
    top = [
        label(
            f, f"frame {t}" + (" (target)" if t == len(frames) - 1 else " (reference)" if t == len(frames) - 2 else "")
        )
        for t, f in enumerate(frames)
    ]
    bottom = [
        label(arrows(frames[-1], match, args.stride), "target -> reference"),
        label(wheel(displacement(match, s, args.stride), n, args.max_shift, s), "displacement"),
        label(marks(frames[-2], match, args.stride), "matched cells in ref"),
        label(unknown(frames[-1], match, args.stride), f"-1: {np.mean(match < 0):.0%} of cells"),
    ]
    cols = max(len(top), len(bottom))
    blank = np.zeros_like(frames[0])
    grid = np.vstack([np.hstack(row + [blank] * (cols - len(row))) for row in (top, bottom)])
    cv2.imwrite(args.out, cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))
    print(
        f"{args.out}: background {photos[i].name}, foreground {photos[j].name}, {len(frames)} frames of {s}x{s} "
        f"in {ms:.1f} ms, {np.sum(match >= 0)}/{match.size} cells matched"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
