"""max_frames stops decoding at that frame: reading the first N frames of a long video costs what it costs on a
short one (frames decoded, peak memory; the time is printed), for the readers of whole videos (`read_video`,
`read_video_limited`: colorize, embed-pca, track-points, the API's whole-video calls) as for the streaming one
(`iter_video`)."""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

from vidcolor.io.video import iter_video, read_video, read_video_limited, write_video

SIZE_HW = (96, 128)
MAX_FRAMES = 8


def noise_video(path, num_frames: int, seed: int = 0):
    """A video of `num_frames` random frames (hard to compress: decoding costs per frame)."""
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 256, (num_frames, *SIZE_HW, 3), dtype=np.uint8)
    return write_video(path, frames, 25.0, crf=30, preset="ultrafast")


def cost(read, repeats: int = 3) -> tuple[float, int, np.ndarray]:
    """(seconds: the best of `repeats` calls of `read`, a loaded machine stalls some; peak bytes allocated by
    Python and numpy in one call; the frames)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        read()
        times.append(time.perf_counter() - start)
    tracemalloc.start()
    frames = read()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return min(times), peak, frames


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("limit")
    return noise_video(folder / "short.mp4", 2 * MAX_FRAMES), noise_video(folder / "long.mp4", 60 * MAX_FRAMES)


class CountingContainer:
    """A PyAV container whose `decode` counts the frames it hands out (`pulled`)."""

    def __init__(self, container, pulled: list):
        self._container, self._pulled = container, pulled

    def __getattr__(self, name):
        return getattr(self._container, name)

    def decode(self, *args, **kwargs):
        for frame in self._container.decode(*args, **kwargs):
            self._pulled.append(1)
            yield frame


@pytest.mark.parametrize("reader", ["read_video", "read_video_limited", "iter_video"])
def test_max_frames_does_not_decode_the_rest(videos, reader, monkeypatch):
    short, long = videos
    read = {
        "read_video": lambda p: read_video(p, max_frames=MAX_FRAMES)[0],
        "read_video_limited": lambda p: read_video_limited(p, max_frames=MAX_FRAMES)[0],
        "iter_video": lambda p: np.stack(list(iter_video(p, max_frames=MAX_FRAMES))),
    }[reader]
    read(short)  # warm up the decoder's libraries
    short_sec, short_peak, short_frames = cost(lambda: read(short))
    long_sec, long_peak, long_frames = cost(lambda: read(long))
    whole_sec, whole_peak, whole = cost(lambda: read_video(long)[0])  # everything: what the cut used to cost
    print(
        f"{reader}: first {MAX_FRAMES} of {2 * MAX_FRAMES} frames {short_sec * 1e3:.1f} ms, "
        f"peak {short_peak / 2**20:.2f} MiB; of {60 * MAX_FRAMES} frames {long_sec * 1e3:.1f} ms, peak "
        f"{long_peak / 2**20:.2f} MiB; all {len(whole)} frames {whole_sec * 1e3:.1f} ms, peak "
        f"{whole_peak / 2**20:.2f} MiB"
    )
    assert long_frames.shape == short_frames.shape == (MAX_FRAMES, *SIZE_HW, 3)
    assert np.array_equal(long_frames, whole[:MAX_FRAMES])  # the same frames as the whole read's first
    frame_bytes = int(np.prod(SIZE_HW)) * 3
    assert long_peak < short_peak + 4 * frame_bytes  # memory: the first N frames, not the video
    assert whole_peak > 20 * long_peak  # (the whole read does hold every frame)
    # time does not grow with the length (printed above; a timing is not asserted): the frames decoded do not
    from vidcolor.io import video as video_io

    pulled: list = []
    real_open = video_io._open
    monkeypatch.setattr(video_io, "_open", lambda path: CountingContainer(real_open(path), pulled))
    read(long)
    assert MAX_FRAMES <= len(pulled) <= MAX_FRAMES + 1, len(pulled)  # not the 480 of the video


def test_a_frame_folder_reads_only_the_first_frames(tmp_path, monkeypatch):
    from vidcolor.io import video as video_io
    from vidcolor.io.images import write_rgb

    for t in range(30):
        write_rgb(tmp_path / f"{t:05d}.png", np.full((8, 8, 3), t, np.uint8))
    opened = []
    real = video_io._read_image
    monkeypatch.setattr(video_io, "_read_image", lambda p: opened.append(p) or real(p))
    frames, fps = read_video_limited(tmp_path, folder_fps=10.0, max_frames=4)
    assert frames.shape == (4, 8, 8, 3) and [int(f[0, 0, 0]) for f in frames] == [0, 1, 2, 3] and fps == 10.0
    assert len(opened) == 4
