"""Masks given on any frames (annotations) and which frame to give next (numpy only).

Annotations are ``{frame index: int H W object ids}``: the first-frame mask of the paper is ``{0: mask}``; a user's
corrections add later frames (a new object id may start on any of them). Every tracker takes either form
(`as_annotations`); a folder of PNGs named by frame index (``00040.png`` or ``40.png``) reads into it
(`read_annotation_dir`).

Which frame to fix next (`suggest_frames`): a tracker's per-frame confidence (1 = sure of every label it gave; the
pointer's: `vidcolor.tasks.segments.label_confidence`) says where it drifts. Annotating frame s cuts the drift
accumulated since the previous annotation a and corrects the frames up to the next one b, so the gain of s is its
doubt 1 - c(s) times (s - a)(b - s)/(b - a): a flat confidence halves the segment (as `uniform_frames` would), a
frame of low confidence pulls the choice to it. (The first rule, doubt times the frames after s alone, chose
frames right after an annotation on davis-tune, where the pointer's confidence has a floor: docs/annotations.md.)
Several frames are chosen one at a time, each a new boundary, so they spread out.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError

FRAME_NAME = re.compile(r"^\d+$")


def as_annotations(masks) -> dict[int, np.ndarray]:
    """A first-frame mask (``int H W``) or a mapping ``{frame index: int H W}`` -> ``{t: mask}`` sorted by frame
    (indices >= 0, integers)."""
    if not isinstance(masks, Mapping):
        return {0: np.asarray(masks)}
    out = {}
    for t, mask in masks.items():
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or int(t) < 0:
            raise InputError(f"annotations: frame index {t!r} is not an integer >= 0")
        out[int(t)] = np.asarray(mask)
    if not out:
        raise InputError("annotations: no frame is given; give at least the mask of one frame")
    return dict(sorted(out.items()))


def annotation_files(folder, suffixes: tuple[str, ...] = (".png",)) -> dict[int, Path]:
    """``{frame index: file}`` of a folder of masks named by frame index (``00040.png`` or ``40.png``; points files:
    `suffixes` ``(".csv", ".json")``); one InputError for a missing folder, no such file or two files of one
    frame."""
    folder = Path(folder)
    kinds = "/".join(suffixes)
    if not folder.is_dir():
        raise InputError(
            f"{folder}: annotations folder not found; give a folder of {kinds} files named by frame "
            f"index (00040{suffixes[0]})"
        )
    files: dict[int, Path] = {}
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() not in suffixes or not FRAME_NAME.match(path.stem):
            continue
        t = int(path.stem)
        if t in files:
            raise InputError(f"{path}: frame {t} is given twice ({files[t].name} and {path.name})")
        files[t] = path
    if not files:
        raise InputError(f"{folder}: no {kinds} file named by frame index (00040{suffixes[0]}); name each by its frame")
    return dict(sorted(files.items()))


def uniform_frames(num_frames: int, k: int) -> list[int]:
    """k frames spread evenly from frame 0: round(i * T / k), i = 0 .. k-1 (each once)."""
    return sorted({int(round(i * num_frames / k)) for i in range(max(1, int(k)))} - {num_frames})


def suggest_frames(confidence, k: int = 1, annotated: Iterable[int] = (0,)) -> list[int]:
    """The k frames to annotate next, best first, from per-frame `confidence` ``float T`` in [0, 1] (NaN: a frame
    not to suggest, e.g. one before any annotation or one a protocol does not score); never an annotated frame.

    Gain of frame s between the annotated (or chosen) frames a < s < b (b: the next one, or T): (1 - c(s)) *
    (s - a) * (b - s) / (b - a), the doubt of s times how far it lies from the frames that already hold (the
    drift a correction at s cuts, the frames it corrects): with a flat confidence the segment is halved, as
    `uniform_frames` would, and a frame of low confidence pulls the choice to it. Frames are chosen one at a time,
    each a new boundary (module docstring)."""
    c = np.asarray(confidence, dtype=np.float64)
    T = len(c)
    u = np.clip(1.0 - c, 0.0, 1.0)  # T, NaN kept
    chosen = {int(s) for s in annotated if 0 <= int(s) < T}
    out: list[int] = []
    frames = np.arange(T)
    for _ in range(int(k)):
        marks = np.array(sorted(chosen))
        if len(marks) == 0:
            prev, nxt = np.zeros(T), np.full(T, T)
        else:
            i = np.searchsorted(marks, frames, side="right")  # marks[i-1] <= t < marks[i]
            prev = np.where(i > 0, marks[np.maximum(i - 1, 0)], 0)
            nxt = np.where(i < len(marks), marks[np.minimum(i, len(marks) - 1)], T)
        gain = u * (frames - prev) * (nxt - frames) / np.maximum(nxt - prev, 1)
        gain[list(chosen)] = np.nan
        if np.all(np.isnan(gain)):
            break
        s = int(np.nanargmax(gain))
        out.append(s)
        chosen.add(s)
    return out
