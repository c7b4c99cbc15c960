"""The training videos of a split: found, probed once and cached on disk (path + mtime + size) in the user's cache
folder (``$XDG_CACHE_HOME/vidcolor``, never inside the data), short or broken ones left out with one warning each.

Layout: ``<root>/<split>/<class>/<video>``, a video being a file (mp4/avi/mkv/webm/mov) or a folder of frames.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path
from vidcolor.io.paths import input_path
from vidcolor.io.video import DEFAULT_FOLDER_FPS, VIDEO_EXTS, VideoInfo, list_frames, probe

INDEX_VERSION = 1


class SkippedVideoWarning(UserWarning):
    """A video left out of the index (corrupt, empty or shorter than a clip), or one that failed to decode."""


def find_videos(split_dir: str | os.PathLike) -> list[Path]:
    """Videos under ``<split_dir>/<class>/``, sorted: files with a video extension and folders holding frames."""
    split_dir = input_path(split_dir)
    if not split_dir.is_dir():
        raise InputError(f"{split_dir}: no such split folder; expected <root>/<split>/<class>/<video>")
    found = []
    for class_dir in sorted(p for p in split_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for entry in sorted(class_dir.iterdir()):
            if entry.name.startswith("."):
                continue
            if (entry.is_file() and entry.suffix.lower() in VIDEO_EXTS) or (entry.is_dir() and list_frames(entry)):
                found.append(entry)
    return found


def cache_home() -> Path:
    """The user's cache folder of vidcolor: ``$XDG_CACHE_HOME/vidcolor`` (``~/.cache/vidcolor`` by default)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vidcolor"


def default_cache_path(root: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> Path:
    """``<cache_dir or cache_home()>/index-<hash of the root's resolved path>.json``: never inside the data root (a
    user's, shared or read-only data folder gains no file)."""
    root = Path(root).resolve()
    name = f"index-{hashlib.sha1(str(root).encode()).hexdigest()[:12]}.json"
    return Path(cache_dir if cache_dir is not None else cache_home()) / name


def _stat_key(path: Path, folder_fps: float) -> dict:
    """What invalidates a cached probe: modification time and size (for a frame folder: its frame count and fps)."""
    st = path.stat()
    if path.is_dir():
        return {"mtime_ns": st.st_mtime_ns, "size": len(list_frames(path)), "folder_fps": folder_fps}
    return {"mtime_ns": st.st_mtime_ns, "size": st.st_size}


def _load_cache(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
        if data.get("version") == INDEX_VERSION and isinstance(data.get("entries"), dict):
            return data["entries"]
    except (OSError, ValueError, AttributeError):
        pass  # a missing or unreadable cache is rebuilt, never an error
    return {}


@dataclass
class VideoIndex:
    """The usable videos of one split and the ones left out (path, reason)."""

    videos: list[VideoInfo]
    skipped: list[tuple[str, str]] = field(default_factory=list)
    cache_path: Path | None = None

    @property
    def num_skipped(self) -> int:
        return len(self.skipped)


def build_index(
    split_dir: str | os.PathLike,
    min_span_sec: float = 0.0,
    folder_fps: float = DEFAULT_FOLDER_FPS,
    cache_path: str | os.PathLike | None = None,
) -> VideoIndex:
    """Probe every video of a split once (cached by path + mtime + size) and keep those long enough for a clip.

    A video is usable when its last frame lies at least ``min_span_sec`` after its first. Each left-out video
    gives ONE SkippedVideoWarning naming it. ``cache_path=None`` uses `default_cache_path` of the split's root.
    """
    split_dir = Path(split_dir).resolve()
    cache_path = Path(cache_path) if cache_path is not None else default_cache_path(split_dir.parent)
    cache = _load_cache(cache_path)
    changed = False
    videos, skipped = [], []
    for path in find_videos(split_dir):
        key = _stat_key(path, folder_fps)
        entry = cache.get(str(path))
        if entry is None or entry.get("key") != key:
            try:
                entry = {"key": key, "info": probe(path, folder_fps).to_dict(), "error": None}
            except InputError as err:
                entry = {"key": key, "info": None, "error": str(err)}
            cache[str(path)] = entry
            changed = True
        if entry["info"] is None:
            reason = entry["error"]
        else:
            info = VideoInfo(**entry["info"])
            if info.last_frame_sec + 1e-6 >= min_span_sec:
                videos.append(info)
                continue
            reason = (
                f"{path}: too short for a clip ({info.num_frames} frames at {info.fps:g} fps span "
                f"{info.last_frame_sec:.3f} s < {min_span_sec:.3f} s)"
            )
        skipped.append((str(path), reason))
        warnings.warn(f"skipping video {reason}", SkippedVideoWarning, stacklevel=2)
    if changed:
        try:
            with atomic_path(cache_path) as tmp:
                tmp.write_text(json.dumps({"version": INDEX_VERSION, "entries": cache}, indent=0))
        except OSError as err:  # a read-only cache place only costs a re-probe next time
            warnings.warn(f"{cache_path}: cannot write the video index cache ({err})", RuntimeWarning, stacklevel=2)
    return VideoIndex(videos, skipped, cache_path)
