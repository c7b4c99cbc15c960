"""Atomic writes: a reader never sees a half-written output under its final name.

A write that fails for a reason of the machine (disk full, read-only or missing folder, a file where a folder
should be) is one `InputError` naming the path and the reason, not a traceback; `writable_dir` checks an output
folder before the work starts.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import math
import os
import re
import shutil
from pathlib import Path

from vidcolor.errors import InputError, WriteError, shown


def _write_error(path: Path, err: OSError) -> WriteError:
    reason = err.strerror or type(err).__name__
    return WriteError(
        f"{path}: cannot write ({reason}); free space, fix the folder's permissions or choose another output path"
    )


def _discard(tmp: Path) -> None:
    """Remove a temporary file or folder if it is there; a failure here never masks the error being raised."""
    with contextlib.suppress(OSError):
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists() or tmp.is_symlink():
            tmp.unlink()


TMP_NAME_MAX = 200  # a temporary name longer than this is shortened (a file system takes names up to 255 bytes)


def _tmp_name(name: str, tag: str, suffix: str = "") -> str:
    """``.<name>.<tag>-<pid><suffix>``, `name` cut (with a hash of it) so that the whole stays short enough."""
    if len(name.encode()) > TMP_NAME_MAX - 40:
        name = f"{name[:80]}~{hashlib.sha1(name.encode()).hexdigest()[:10]}"
    return f".{name}.{tag}-{os.getpid()}{suffix}"


def _resolved(path) -> Path | None:
    try:
        return Path(path).resolve()
    except (OSError, ValueError, RuntimeError):  # a name too long, a NUL byte, a link loop: the readers say so
        return None


def check_apart(out, inputs: dict, out_key: str = "out") -> None:
    """Refuse an output folder that is, lies inside or holds one of the `inputs` ({key: path}; None and missing
    paths pass): its outputs would land among the input's files (a frame folder gaining masks/ and strip.png) or
    replace them. One InputError naming both, before anything is written."""
    target = _resolved(out)
    if target is None:
        return
    for key, value in inputs.items():
        if value is None or not isinstance(value, (str, os.PathLike)) or str(value) in ("", "???"):
            continue
        source = _resolved(value)
        try:
            if source is None or not source.exists():
                continue
        except OSError:
            continue
        if target == source:
            relation = "is"
        elif source in target.parents:
            relation = "lies inside"
        elif target in source.parents:
            relation = "holds"
        else:
            continue
        raise InputError(
            f"{out_key}={shown(out)}: the output folder {relation} the input {key}={shown(value)}; "
            f"its outputs would mix with or replace the input's files: choose an {out_key}= outside it"
        )


def writable_dir(path: str | os.PathLike) -> Path:
    """Create folder `path` (and its parents) and check that a file can be written in it, before any work."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise _write_error(path, err) from err
    return path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside `path`; on success rename it onto `path`, on failure remove it.

    The temporary name keeps the suffix, so writers that pick a format from it (cv2, PIL, PyAV) still work.
    """
    path = Path(path)
    tmp = path.with_name(_tmp_name(path.stem, "tmp", path.suffix))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield tmp
        os.replace(tmp, path)
    except OSError as err:
        raise _write_error(path, err) from err
    finally:
        _discard(tmp)


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike):
    """Yield a temporary folder beside `path`; when the block ends without error it replaces `path` as a whole
    (an older `path` is removed first), else it is removed: a folder of outputs is complete or absent."""
    path = Path(path)
    tmp = path.with_name(_tmp_name(path.name, "partial"))
    remove_stale(path)
    try:
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        yield tmp
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    except OSError as err:
        raise _write_error(path, err) from err
    finally:
        _discard(tmp)


def partial_folders(path: str | os.PathLike) -> list[Path]:
    """The temporary folders `atomic_dir(path)` of any process has left beside `path` (``.<name>.partial-<pid>``)."""
    path = Path(path)
    prefix = _tmp_name(path.name, "partial").rsplit("-", 1)[0]
    return sorted(path.parent.glob(f"{glob.escape(prefix)}-*"))


def is_running(pid: int) -> bool:
    """True when process `pid` exists (this machine; another user's counts as running)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """The temporaries of `path` that `atomic_path` / `atomic_dir` of processes no longer running left beside it
    (``.<stem>.tmp-<pid><suffix>``, ``.<name>.partial-<pid>``): a killed run's; never this process's or a live
    one's."""
    path = Path(path)
    found = []
    for name, tag, suffix in ((path.stem, "tmp", path.suffix), (path.name, "partial", "")):
        prefix = _tmp_name(name, tag, suffix).rsplit("-", 1)[0] + "-"
        pattern = re.compile(re.escape(prefix) + r"(\d+)" + re.escape(suffix) + "$")
        try:
            candidates = list(path.parent.glob(f"{glob.escape(prefix)}*"))
        except OSError:
            continue
        for candidate in candidates:
            match = pattern.match(candidate.name)
            if match and int(match.group(1)) != os.getpid() and not is_running(int(match.group(1))):
                found.append(candidate)
    return sorted(found)


def remove_stale(path: str | os.PathLike) -> int:
    """Remove `stale_temporaries(path)` (a killed run's half-written checkpoint, masks folder, video); how many.
    Called by `atomic_dir`, the video writer and the checkpoint saver before they write `path`."""
    stale = stale_temporaries(path)
    for tmp in stale:
        _discard(tmp)
    return len(stale)


def finite_or_none(x):
    """NaN / inf -> None (JSON null) inside nested dicts and lists, so the file stays strict JSON."""
    if isinstance(x, dict):
        return {k: finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_or_none(v) for v in x]
    return None if isinstance(x, float) and not math.isfinite(x) else x


def write_strict_json(path: str | os.PathLike, data) -> Path:
    """Write `data` as indented strict JSON (NaN -> null), atomically."""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(finite_or_none(data), indent=1, allow_nan=False))
    return Path(path)
