"""Synthetic fixtures made in code, shared by all test files.

- `index_frames` / `make_index_video`: each frame shows its own index as a 4x4 grid of black/white blocks
  (16 bits, row-major, most significant bit first), so a decoded frame is identified exactly by
  `decode_index`, even through a lossy codec.
- `moving_texture_frames` / `make_moving_texture_video`: a random textured patch moving by a known shift per frame
  over a static textured background; returns the patch's top-left `(x, y)` per frame.
- `make_frame_folder`, `make_corrupt_video`, `make_short_video`, `make_kinetics_root`: small dataset layouts.
- `kill_at_callback`: a crash mid-run; `run_process_group`: a multi-process command whose hang fails with stacks.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np

from vidcolor.io.video import write_video

GRID = 4  # 4x4 blocks = 16 bits


def index_frames(num_frames: int, size: int = 64, color: bool = False) -> np.ndarray:
    """``np.uint8 T size size 3``: frame i shows i in binary (white block = 1). ``color`` tints blocks per frame
    (red/green/blue cycling) so Lab ab is non-zero while the index still reads from brightness."""
    assert num_frames < 2 ** (GRID * GRID) and size % GRID == 0
    block = size // GRID
    frames = np.zeros((num_frames, size, size, 3), np.uint8)
    tints = np.array([[255, 160, 160], [160, 255, 160], [160, 160, 255]], np.uint8)
    for i in range(num_frames):
        for bit in range(GRID * GRID):
            if (i >> (GRID * GRID - 1 - bit)) & 1:
                r, c = divmod(bit, GRID)
                frames[i, r * block : (r + 1) * block, c * block : (c + 1) * block] = tints[i % 3] if color else 255
    return frames


def decode_index(frame: np.ndarray) -> int:
    """Inverse of `index_frames` for one ``H W 3`` frame (any size: blocks are read by their central area)."""
    gray = frame.astype(np.float32).mean(-1)
    h, w = gray.shape
    value = 0
    for bit in range(GRID * GRID):
        r, c = divmod(bit, GRID)
        y0, y1 = int((r + 0.25) * h / GRID), int((r + 0.75) * h / GRID)
        x0, x1 = int((c + 0.25) * w / GRID), int((c + 0.75) * w / GRID)
        value = (value << 1) | int(gray[y0:y1, x0:x1].mean() > 100)
    return value


def make_index_video(
    path, num_frames: int, fps: float, size: int = 64, codec: str = "libx264", color: bool = False
) -> Path:
    """Write an index video (see `index_frames`); `codec` 'libx264' (mp4/mkv) or 'mpeg4' (avi/mp4)."""
    return write_video(path, index_frames(num_frames, size, color), fps, codec=codec)


def moving_texture_frames(
    num_frames: int, shift_xy=(2, 1), size_hw=(64, 64), patch: int = 16, start_xy=(8, 8), seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(``np.uint8 T H W 3`` frames, ``float T 2`` patch top-left ``(x, y)`` in pixels).

    The patch moves by `shift_xy` pixels per frame (integer shifts keep it exact); the caller keeps it inside.
    Textures are smoothed random noise so that blocks are distinguishable yet survive compression.
    """
    rng = np.random.default_rng(seed)
    h, w = size_hw

    def texture(th, tw):
        noise = rng.integers(0, 256, (th // 4 + 1, tw // 4 + 1, 3)).astype(np.uint8)
        return cv2.resize(noise, (tw, th), interpolation=cv2.INTER_NEAREST)

    background = (texture(h, w) // 3).astype(np.uint8)  # dark background, bright patch
    tex = np.clip(texture(patch, patch).astype(np.int32) // 2 + 128, 0, 255).astype(np.uint8)
    frames, positions = [], []
    for t in range(num_frames):
        x, y = start_xy[0] + t * shift_xy[0], start_xy[1] + t * shift_xy[1]
        assert x >= 0 and x + patch <= w and y >= 0 and y + patch <= h, "patch leaves the frame; shorten the video"
        frame = background.copy()
        frame[y : y + patch, x : x + patch] = tex
        frames.append(frame)
        positions.append((x, y))
    return np.stack(frames), np.asarray(positions, np.float64)


def make_moving_texture_video(
    path,
    num_frames: int = 10,
    fps: float = 30.0,
    shift_xy=(2, 1),
    size_hw=(64, 64),
    patch: int = 16,
    start_xy=(8, 8),
    seed: int = 0,
    codec: str = "libx264",
) -> tuple[Path, np.ndarray]:
    """Write a moving-texture video; returns (path, ``float T 2`` patch top-left ``(x, y)`` per frame)."""
    frames, positions = moving_texture_frames(num_frames, shift_xy, size_hw, patch, start_xy, seed)
    return write_video(path, frames, fps, codec=codec), positions


def make_frame_folder(folder, frames: np.ndarray, ext: str = ".png") -> Path:
    """Write ``T H W 3`` RGB frames as ``00000.png, 00001.png, ...`` (png keeps them exact)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for i, frame in enumerate(frames):
        cv2.imwrite(str(folder / f"{i:05d}{ext}"), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    return folder


def make_corrupt_video(path, num_bytes: int = 4096, seed: int = 0) -> Path:
    """Random bytes under a video name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(np.random.default_rng(seed).integers(0, 256, num_bytes, dtype=np.uint8).tobytes())
    return path


def make_short_video(path, num_frames: int = 3, fps: float = 30.0) -> Path:
    """A valid video shorter than a 4-frame 6 fps clip (which spans 0.5 s)."""
    return make_index_video(path, num_frames, fps, size=32)


def make_kinetics_root(
    root,
    num_videos: int = 4,
    num_frames: int = 30,
    fps: float = 30.0,
    size: int = 64,
    classes=("a", "b"),
    split: str = "train",
) -> list[Path]:
    """``<root>/<split>/<class>/vNN.mp4`` color index videos (class round-robin); returns their paths."""
    paths = []
    for i in range(num_videos):
        path = Path(root) / split / classes[i % len(classes)] / f"v{i:02d}.mp4"
        paths.append(make_index_video(path, num_frames, fps, size=size, color=True))
    return paths


def kill_at_callback(step: int):
    """A Lightning callback that SIGKILLs its own process (no cleanup, no final checkpoint) when training step
    `step` ends: a crash in the middle of an epoch, for the resume tests (Hydra builds it in a child run)."""
    import os
    import signal

    import lightning as L

    class KillAt(L.Callback):
        def on_train_batch_end(self, trainer, *args, **kwargs):
            if trainer.global_step >= step:
                os.kill(os.getpid(), signal.SIGKILL)

    return KillAt()


def _group_members(pgid: int) -> list[tuple[int, str]]:
    """The processes of process group `pgid`: (pid, "pid parent: command line"), by pid."""
    members = []
    for entry in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError):
            continue  # gone
        if int(stat[2]) == pgid:
            members.append((int(entry), f"{entry} {stat[1]}: {cmdline[:300]}"))
    return sorted(members)


def run_process_group(cmd: list[str], env: dict, timeout: float) -> subprocess.CompletedProcess:
    """`subprocess.run` for a command that starts processes of its own (DDP ranks, data-loader workers): it runs
    in a process group of its own with faulthandler on; past `timeout` each process of the group in turn prints the
    Python stacks of all its threads (SIGABRT, one process a second so that the dumps do not interleave), all are
    killed, and the test fails with each process's command line and stacks: a hang says where each process waited.
    Whatever of the group outlives the command is killed too: no rank or loader worker is left to disturb later
    tests."""
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**env, "PYTHONFAULTHANDLER": "1"},
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        members = _group_members(proc.pid)
        for pid, _ in members:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGABRT)
            time.sleep(1)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        log, *dumps = err.split("Fatal Python error: Aborted")
        stacks = [
            "\n".join(line for line in dump.splitlines() if not line.startswith("Extension modules:")) for dump in dumps
        ]  # in the order of the signals, when every process is Python
        listing = "\n".join(f"  {k}: {desc}" for k, (_, desc) in enumerate(members))
        raise AssertionError(
            f"{' '.join(cmd[:2])} timed out after {timeout} s; its processes (pid, parent, "
            f"command):\n{listing}\n"
            + "".join(f"--- stacks {k} ---{dump}\n" for k, dump in enumerate(stacks))
            + f"--- the end of its log ---\n{log[-2000:]}"
        ) from None
    with contextlib.suppress(ProcessLookupError):  # what outlived it (a killed run's loader worker)
        os.killpg(proc.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)
