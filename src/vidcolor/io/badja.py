"""BADJA reader: animal joints on DAVIS sequences, mapped onto the DAVIS 480p frames.

`<badja_root>/joint_annotations/<seq>.json` is a list over sparse frames (about every 5th) of
    {"image_path": "DAVIS/JPEGImages/Full-Resolution/<seq>/<frame>.jpg", "segmentation_path": ...,
     "joints": 37 x [row, col] (Full-Resolution px, 1920x1080), "visibility": 37 x bool}
Only about 20 of the 37 SMAL joint slots are ever annotated; the rest are always invisible (kept, so joint indices
stay BADJA's).

Returned coordinates: `(x, y)` 0-based px at 480p = (col, row) * 480/1080 (the same factor on both axes, as the
DAVIS 480p frames are 1920x1080 scaled to height 480; width 854 vs 853.3 differs by < 0.7 px at the far edge).
Frames and masks come from the DAVIS 480p root (`JPEGImages/480p/<seq>/%05d.jpg`, `Annotations/480p/...png`),
from the first annotated frame to the last one: a tracker starts from the first annotated frame.
"""

# Function-local imports: Pillow only when BADJA is read.

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.davis import DavisRoot
from vidcolor.io.paths import input_path

FULL_RES_TO_480P = 480.0 / 1080.0
NUM_JOINT_SLOTS = 37


@dataclass
class BadjaSequence:
    """One sequence from its first to its last annotated frame.

    frames: uint8 T H W 3 RGB (480p); frame_numbers: int T (DAVIS frame index of each);
    annotated: int A (indices into frames, annotated[0] == 0); keypoints: float64 A J 2 (x, y) px at 480p;
    visible: bool A J; masks: bool A H W (DAVIS foreground at the annotated frames); mask_area: float64 A (px).
    """

    name: str
    frames: np.ndarray
    frame_numbers: np.ndarray
    annotated: np.ndarray
    keypoints: np.ndarray
    visible: np.ndarray
    masks: np.ndarray
    mask_area: np.ndarray

    def dense_keypoints(self) -> tuple[np.ndarray, np.ndarray]:
        """Ground truth on every frame: (keypoints T J 2 with NaN off the annotated frames, visible T J)."""
        T, J = len(self.frames), self.keypoints.shape[1]
        kp = np.full((T, J, 2), np.nan)
        vis = np.zeros((T, J), dtype=bool)
        kp[self.annotated], vis[self.annotated] = self.keypoints, self.visible
        return kp, vis


def list_sequences(badja_root: str | Path) -> list[str]:
    folder = Path(badja_root) / "joint_annotations"
    if not folder.is_dir():
        raise InputError(f"{folder}: not found; pass the BADJA root that holds joint_annotations/")
    return sorted(p.stem for p in folder.glob("*.json"))


def read_annotations(json_path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frame_numbers int A, keypoints float64 A J 2 (x, y) at 480p, visible bool A J), sorted by frame."""
    json_path = Path(json_path)
    if not json_path.is_file():
        raise InputError(f"{json_path}: BADJA annotation file not found")
    try:
        entries = json.loads(json_path.read_text())
        numbers = [int(Path(e["image_path"]).stem) for e in entries]
        joints = np.asarray([e["joints"] for e in entries], dtype=np.float64)  # A J 2 (row, col) full res
        visible = np.asarray([e["visibility"] for e in entries], dtype=bool)  # A J
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{json_path}: not a BADJA annotation list ({type(err).__name__}: {err})") from None
    if not entries or joints.ndim != 3 or joints.shape[2] != 2 or visible.shape != joints.shape[:2]:
        raise InputError(f"{json_path}: expected a non-empty list with joints J x [row, col] and visibility J")
    order = np.argsort(numbers)
    keypoints = joints[order][..., ::-1] * FULL_RES_TO_480P  # (row, col) -> (x, y), 480p
    return np.asarray(numbers)[order], np.ascontiguousarray(keypoints), visible[order]


def _read_rgb(path: Path) -> np.ndarray:
    from PIL import Image

    if not path.is_file():
        raise InputError(f"{path}: DAVIS frame not found; pass the DAVIS root with JPEGImages/480p/ of this sequence")
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _read_mask(path: Path) -> np.ndarray:
    """Foreground bool H W from a DAVIS palette PNG (ids > 0) or a DAVIS-2016 'L' PNG (255)."""
    from PIL import Image

    if not path.is_file():
        raise InputError(f"{path}: DAVIS mask not found; pass the DAVIS root with Annotations/480p/")
    with Image.open(path) as im:
        return np.asarray(im) > 0 if im.mode in ("P", "L") else np.asarray(im.convert("L")) > 0


def read_sequence(badja_root: str | Path, davis_root: str | Path, seq: str) -> BadjaSequence:
    numbers, keypoints, visible = read_annotations(input_path(badja_root) / "joint_annotations" / f"{seq}.json")
    davis = davis_root if isinstance(davis_root, DavisRoot) else DavisRoot(davis_root)  # 480p
    frame_numbers = np.arange(numbers[0], numbers[-1] + 1)
    frames = np.stack([_read_rgb(davis.frames_dir(seq) / f"{n:05d}.jpg") for n in frame_numbers])
    masks = np.stack([_read_mask(davis.masks_dir(seq) / f"{n:05d}.png") for n in numbers])
    if masks.shape[1:] != frames.shape[1:3]:
        raise InputError(f"{davis.masks_dir(seq)}: masks {masks.shape[1:]} but frames {frames.shape[1:3]}")
    return BadjaSequence(
        seq,
        frames,
        frame_numbers,
        numbers - numbers[0],
        keypoints,
        visible,
        masks,
        masks.sum(axis=(1, 2)).astype(np.float64),
    )
