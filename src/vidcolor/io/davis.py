"""DAVIS roots: read frames and first/all masks, write and read results as palette PNGs.

Layout (DAVIS-2017): `<root>/JPEGImages/<resolution>/<seq>/<frame>.jpg`, `<root>/Annotations/<resolution>/<seq>/
<frame>.png`, `<root>/ImageSets/2017/<split>.txt`; results: `<results>/<seq>/<frame>.png` (DAVIS, `vidcolor eval`)
or `<results>/<seq>/masks/<frame>.png` (what `vidcolor track video=<DAVIS root>` writes), told per sequence.
Masks are `uint8 H W` object ids (0 = background), from the palette index; DAVIS-2016 gray masks (0/255) read as
object 1. Id 255 in a palette mask is DAVIS "void" and is read as background, as the official scorer does.
"""

# Function-local imports: PyYAML only when the attribute file is read.

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image

from vidcolor.errors import InputError
from vidcolor.io.images import read_label_png, read_rgb, write_label_png
from vidcolor.io.paths import input_path

VOID_ID = 255


def split_void(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """THE void rule: ``int H W`` ids -> (``uint8 H W`` ids with void (255) as background, ``bool H W`` void)."""
    void = mask == VOID_ID
    return np.where(void, 0, mask).astype(np.uint8), void


class DavisRoot:
    """A DAVIS dataset root at one resolution ("480p" or "Full-Resolution")."""

    def __init__(self, root: str | os.PathLike, resolution: str = "480p"):
        self.root = input_path(root)
        self.resolution = resolution
        if not (self.root / "JPEGImages" / resolution).is_dir():
            raise InputError(
                f"{self.root}: not a DAVIS root (no JPEGImages/{resolution}/); pass the folder holding JPEGImages/"
            )

    def frames_dir(self, seq: str) -> Path:
        return self.root / "JPEGImages" / self.resolution / seq

    def masks_dir(self, seq: str) -> Path:
        return self.root / "Annotations" / self.resolution / seq

    def sequences(self, split: str = "val") -> list[str]:
        """Sequence names from ImageSets/2017/<split>.txt, else every folder under JPEGImages/<resolution>/."""
        return self.select(split)[0]

    def select(self, split: str = "val") -> tuple[list[str], str | None]:
        """(sequence names, None) from ImageSets/2017/<split>.txt; a root without ImageSets/ gives (every folder
        under JPEGImages/<resolution>/, why: the line to warn with). A root whose ImageSets/2017/ lacks the split's
        file is one InputError naming it (the split asked for cannot be told)."""
        sets = self.root / "ImageSets" / "2017"
        listing = sets / f"{split}.txt"
        why = None
        if listing.is_file():
            names = [line.strip() for line in listing.read_text().splitlines() if line.strip()]
        elif sets.is_dir():
            known = sorted(p.stem for p in sets.glob("*.txt"))
            raise InputError(
                f"{listing}: not found, so split {split!r} cannot be told; choose davis.split from "
                f"{', '.join(known) or '(none listed)'} or list davis.sequences=[...]"
            )
        else:
            folders = self.root / "JPEGImages" / self.resolution
            names = sorted(p.name for p in folders.iterdir() if p.is_dir() and not p.name.startswith("."))
            why = (
                f"{self.root}: no ImageSets/2017/{split}.txt, so every sequence folder under {folders} is scored "
                f"({len(names)}), not split {split!r}; add the file or list davis.sequences=[...]"
            )
        if not names:
            raise InputError(f"{listing}: no sequences listed")
        return names, why

    def frame_names(self, seq: str) -> list[str]:
        """Frame stems ("00000", ...) in order, from the JPEG folder."""
        folder = self.frames_dir(seq)
        if not folder.is_dir():
            raise InputError(f"{folder}: sequence {seq!r} not found in the DAVIS root")
        names = sorted(p.stem for p in folder.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
        if not names:
            raise InputError(f"{folder}: no frames (.jpg) in the sequence folder")
        return names

    def _frame_path(self, seq: str, name: str) -> Path:
        for suffix in (".jpg", ".jpeg", ".png"):
            path = self.frames_dir(seq) / f"{name}{suffix}"
            if path.is_file():
                return path
        raise InputError(f"{self.frames_dir(seq) / name}.jpg: frame not found")

    def read_frames(self, seq: str) -> np.ndarray:
        """All frames of `seq` as `np.uint8 T H W 3` RGB."""
        frames = [read_rgb(self._frame_path(seq, n)) for n in self.frame_names(seq)]
        shapes = {f.shape for f in frames}
        if len(shapes) != 1:
            raise InputError(f"{self.frames_dir(seq)}: frames differ in size {sorted(shapes)}")
        return np.stack(frames)

    def frame_size(self, seq: str) -> tuple[int, int]:
        """(H, W) of the first frame, read from the header only."""
        with Image.open(self._frame_path(seq, self.frame_names(seq)[0])) as im:
            return im.size[1], im.size[0]

    def read_annotation(self, seq: str, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The ground truth of one frame as the official scorer reads it: (`uint8 H W` ids with void as 0,
        `bool H W` void = 255 pixels, which J and F ignore); size checked."""
        path = self.masks_dir(seq) / f"{name}.png"
        if not self.masks_dir(seq).is_dir():
            raise InputError(f"{self.masks_dir(seq)}: no annotations for sequence {seq!r}")
        raw = read_label_png(path)
        size = self.frame_size(seq)
        if raw.shape != size:
            raise InputError(f"{path}: mask is {raw.shape[1]}x{raw.shape[0]} but frames are {size[1]}x{size[0]}")
        return split_void(raw)

    def read_mask(self, seq: str, name: str) -> np.ndarray:
        """The ground-truth mask of one frame, `uint8 H W` ids, void (255) as background; size checked."""
        return self.read_annotation(seq, name)[0]

    def read_first_mask(self, seq: str) -> np.ndarray:
        """The first-frame mask (the semi-supervised input), `uint8 H W`; it must hold at least one object."""
        name = self.frame_names(seq)[0]
        mask = self.read_mask(seq, name)
        if not mask.any():
            raise InputError(f"{self.masks_dir(seq) / name}.png: first-frame mask has no object (all background)")
        return mask

    def read_annotations(self, seq: str) -> tuple[np.ndarray, np.ndarray]:
        """Ground truth of every frame: (`uint8 T H W` ids, void as 0; `bool T H W` void); all annotated."""
        ids, void = zip(*(self.read_annotation(seq, n) for n in self.frame_names(seq)))
        return np.stack(ids), np.stack(void)

    def read_masks(self, seq: str) -> np.ndarray:
        """Ground truth of every frame, `uint8 T H W` ids (void as background); every frame must be annotated."""
        return self.read_annotations(seq)[0]


def write_results(results_dir: str | os.PathLike, seq: str, frame_names: list[str], masks: np.ndarray) -> None:
    """Write predictions `int T H W` ids as `<results_dir>/<seq>/<frame>.png` palette PNGs (atomic per file)."""
    if len(frame_names) != len(masks):
        raise InputError(f"{results_dir}/{seq}: {len(masks)} masks for {len(frame_names)} frames")
    for name, mask in zip(frame_names, masks):
        write_result(results_dir, seq, name, mask)


def write_result(results_dir: str | os.PathLike, seq: str, frame_name: str, mask: np.ndarray) -> None:
    """Write one prediction `int H W` ids as `<results_dir>/<seq>/<frame_name>.png` (palette PNG, atomic)."""
    write_label_png(Path(results_dir) / seq / f"{frame_name}.png", mask)


RESULT_LAYOUTS = "<results>/<seq>/<frame>.png (DAVIS) or <results>/<seq>/masks/<frame>.png (vidcolor track)"


def sequence_results_dir(results_dir: str | os.PathLike, seq: str, first_name: str) -> Path:
    """The folder holding one sequence's predictions, told per sequence by its first asked frame `first_name`:
    ``<results>/<seq>/`` when ``<first_name>.png`` lies there (the DAVIS layout, `write_results`), else
    ``<results>/<seq>/masks/`` (the layout of a `vidcolor track` run over a DAVIS root, beside its overlay.mp4 and
    strip.png). A sequence folder with neither (or none at all) is one InputError naming both layouts."""
    folder = input_path(results_dir) / seq
    if not folder.is_dir():
        raise InputError(f"{folder}: no results for sequence {seq!r}; expected {RESULT_LAYOUTS}")
    if (folder / f"{first_name}.png").is_file():
        return folder
    if (folder / "masks").is_dir():
        return folder / "masks"
    raise InputError(f"{folder}: neither {first_name}.png nor masks/ for sequence {seq!r}; expected {RESULT_LAYOUTS}")


def read_results(
    results_dir: str | os.PathLike, seq: str, frame_names: list[str], size_hw: tuple[int, int]
) -> np.ndarray:
    """Read predictions for `frame_names` as `uint8 T H W` ids, from either layout (`sequence_results_dir`); a
    missing frame or a wrong size is an InputError."""
    if not frame_names:
        raise InputError(f"{results_dir}/{seq}: no frames asked")
    folder = sequence_results_dir(results_dir, seq, frame_names[0])
    masks = []
    for name in frame_names:
        path = folder / f"{name}.png"
        mask = read_label_png(path)
        if mask.shape != tuple(size_hw):
            raise InputError(
                f"{path}: prediction is {mask.shape[1]}x{mask.shape[0]} but frames are {size_hw[1]}x{size_hw[0]}"
            )
        masks.append(mask)
    return np.stack(masks)


Attributes = tuple[list[str], dict[str, list[str]]]  # (attribute names in file order, {sequence: [attributes]})


def read_attributes(db_info: str | os.PathLike) -> Attributes:
    """Read db_info_davis2016.yml -> (attribute names in file order, {sequence: [attributes]})."""
    import yaml

    path = Path(db_info)
    if not path.is_file():
        raise InputError(f"{path}: DAVIS attribute file not found (db_info_davis2016.yml)")
    info = yaml.safe_load(path.read_text())
    try:
        return list(info["attributes"]), {s["name"]: list(s["attributes"]) for s in info["sequences"]}
    except (KeyError, TypeError) as err:
        raise InputError(f"{path}: expected keys 'attributes' and 'sequences' [{{name, attributes}}]") from err
