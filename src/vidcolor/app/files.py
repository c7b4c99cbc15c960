"""Which files the app may read: its upload area and the folders it was started with, nothing else.

A page names a file by a name listed from a configured folder (a video, a model, a run), or hands over an upload
(which the server has put in its upload area). `inside` resolves either and refuses anything else: absolute paths
elsewhere, ``..``, links that lead out of the folder. Every path the app opens passes through it.
"""

# Function-local imports: vidcolor.export (torch) only when models are listed.

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from vidcolor.errors import InputError
from vidcolor.io.video import VIDEO_EXTS, list_frames

MODEL_EXTS = (".ckpt", ".pt", ".pth")


def inside(path, roots) -> Path:
    """`path` resolved (links followed) if it lies in one of `roots`, else one InputError. A relative path is taken
    relative to the first root."""
    roots = [Path(r).resolve() for r in roots if r]
    if not roots:
        raise InputError(f"{path}: no folder is open to the app for this")
    candidate = Path(path)
    if not candidate.is_absolute():
        candidate = roots[0] / candidate
    resolved = candidate.resolve()
    if not any(resolved == root or resolved.is_relative_to(root) for root in roots):
        raise InputError(f"{path}: outside the folders this app may read; pick a listed file or upload one")
    return resolved


@dataclass(frozen=True)
class Video:
    name: str  # as listed: "blackswan", "clip.mp4"
    path: Path  # a video file or a frame folder
    mask: Path | None = None  # its first-frame annotation (DAVIS Annotations/, or <name>.png beside it)
    davis_root: Path | None = None  # ground truth for J&F: the DAVIS root it comes from
    seq: str | None = None


def list_videos(folder, resolution: str = "480p") -> list[Video]:
    """The videos of a configured folder: a DAVIS root's sequences (with their first-frame annotation and ground
    truth), else video files and frame folders in it (a ``<name>.png`` beside one is its first-frame mask)."""
    if not folder:
        return []
    root = Path(folder).resolve()
    if not root.is_dir():
        return []
    frames_root = root / "JPEGImages" / resolution
    if frames_root.is_dir():
        out = []
        for seq in sorted(p for p in frames_root.iterdir() if p.is_dir() and not p.name.startswith(".")):
            frames = list_frames(seq)
            if frames:
                mask = root / "Annotations" / resolution / seq.name / f"{frames[0].stem}.png"
                out.append(Video(seq.name, seq, mask if mask.is_file() else None, root, seq.name))
        return out
    out = []
    for p in sorted(root.iterdir()):
        if p.name.startswith("."):
            continue
        if (p.is_file() and p.suffix.lower() in VIDEO_EXTS) or (p.is_dir() and list_frames(p)):
            stem = p.stem if p.is_file() else p.name
            mask = p.with_name(f"{stem}.png")
            out.append(Video(p.name, p, mask if mask.is_file() else None))
    return out


def find_video(folder, name: str, resolution: str = "480p") -> Video:
    """The listed video called `name` (a name the page sent back; anything not listed is refused)."""
    for video in list_videos(folder, resolution):
        if video.name == name:
            inside(video.path, [folder])
            return video
    raise InputError(f"{name}: not a video of the app's video folder; pick one from the list")


def walk(roots, max_depth: int | None = None):
    """THE folder walk of the app's lists: ``(root, folder, subfolders, files)`` for every folder under each existing
    root (resolved), in name order, hidden names left out, at most `max_depth` levels down (None: all). Clearing
    `subfolders` (a list) stops the walk below that folder."""
    for given in roots or []:
        root = Path(given).resolve()
        if not root.is_dir():
            continue
        for dirpath, dirnames, filenames in os.walk(root):
            here = Path(dirpath)
            deeper = max_depth is None or len(here.relative_to(root).parts) < max_depth
            dirnames[:] = sorted(d for d in dirnames if not d.startswith(".")) if deeper else []
            yield root, here, dirnames, sorted(f for f in filenames if not f.startswith("."))


def list_models(folders) -> list[str]:
    """Checkpoints (.ckpt/.pt/.pth) and export folders (embedder.json) under the configured model folders, as
    absolute paths (what the page lists)."""
    from vidcolor.export import MANIFEST

    found = []
    for _, here, subfolders, files in walk(folders):
        if MANIFEST in files:
            found.append(str(here))
            subfolders.clear()
            continue
        found += [str(here / f) for f in files if f.endswith(MODEL_EXTS)]
    return found
