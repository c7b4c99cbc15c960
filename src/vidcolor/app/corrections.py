"""Corrections in the page: the masks given on frames after the first, as `vidcolor track annotations=DIR` takes
them, and what a job's folder says about its frames.

A job tracks with a folder of given masks (`write_given`: ``given/00000.png`` the first-frame mark, then one PNG
per corrected frame, named by frame index, and ``given.csv``: which frames were given and how), so that the page's
masks are the command's for the same folder (`vidcolor track video=... annotations=<job>/given`). The download
(`zip_results`) holds every tracked frame's mask, the given masks and their record, and the per-frame confidence.
"""

# Function-local imports: the image and video modules load when a handler needs them.

from __future__ import annotations

import itertools
import shutil
import zipfile
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path

GIVEN = "given"  # the annotations folder of a job (beside its track/ output)
RECORD = "given.csv"  # frame,source: which frames were given, and how (the first-frame mark or a correction)


def frame_name(t: int) -> str:
    return f"{int(t):05d}.png"


def frame_at(video, t: int) -> np.ndarray:
    """Frame `t` (from 0) of a video or frame folder, ``uint8 H W 3``, the frame `track` reads as frame t."""
    from vidcolor.io.video import iter_video

    t = int(t)
    if t < 0:
        raise InputError(f"frame {t}: frames count from 0")
    for frame in itertools.islice(iter_video(video, max_frames=t + 1), t, None):
        return frame
    raise InputError(f"{Path(video).name}: has no frame {t} (frames count from 0)")


def read_mask(path, size_hw: tuple[int, int] | None = None) -> np.ndarray:
    """A mask PNG as ``uint8 H W`` object ids, as `track` reads it (refused unless it is ``size_hw``)."""
    from vidcolor.io.images import read_label_png

    return read_label_png(path, tuple(size_hw) if size_hw is not None else None)


def tracked_mask(out, t: int) -> np.ndarray | None:
    """The mask a job wrote for frame t (out/masks/<t>.png), None when it did not track that frame."""
    from vidcolor.io.images import read_label_png

    path = Path(out) / "masks" / frame_name(t)
    return read_label_png(path) if path.is_file() else None


def tracked_count(out) -> int:
    return len(list((Path(out) / "masks").glob("*.png")))


def write_given(folder, first_mask, corrections: dict, sources: dict | None = None) -> Path:
    """folder/given/: the first-frame mark as 00000.png, each correction {t: PNG path} (t > 0) as <t>.png, and
    given.csv (frame,source); returns the folder to give `track` as annotations=."""
    given = Path(folder) / GIVEN
    given.mkdir(parents=True, exist_ok=True)
    frames = {0: Path(first_mask), **{int(t): Path(p) for t, p in corrections.items() if int(t) > 0}}
    labels = {0: "first-frame mark", **(sources or {})}
    for t, src in sorted(frames.items()):
        with atomic_path(given / frame_name(t)) as tmp:
            shutil.copyfile(src, tmp)
    with atomic_path(given / RECORD) as tmp:
        Path(tmp).write_text("frame,source\n" + "".join(f"{t},{labels.get(t, 'correction')}\n" for t in sorted(frames)))
    return given


def read_given(given) -> list[int]:
    """The frames of a given/ folder's record (given.csv), in order."""
    path = Path(given) / RECORD
    if not path.is_file():
        return []
    return [int(line.split(",")[0]) for line in path.read_text().splitlines()[1:] if line]


def suggested(out) -> list[int]:
    """The frames to fix next that `track` wrote in out/confidence.csv (best first; [] without one)."""
    from vidcolor.tasks.videos import read_suggested

    return read_suggested(out)


def zip_results(out, given) -> Path:
    """out/masks.zip: masks/<t>.png (every tracked frame, as `track` wrote them, byte for byte), given/<t>.png and
    given/given.csv (the frames given and how), confidence.csv when `track` wrote one; written atomically."""
    out, given = Path(out), Path(given)
    dest = out / "masks.zip"
    with atomic_path(dest) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as archive:
        for png in sorted((out / "masks").glob("*.png")):
            archive.write(png, f"masks/{png.name}")
        for path in sorted(given.glob("*.png")) + [given / RECORD]:
            if path.is_file():
                archive.write(path, f"{GIVEN}/{path.name}")
        if (out / "confidence.csv").is_file():
            archive.write(out / "confidence.csv", "confidence.csv")
    return dest
