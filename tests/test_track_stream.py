"""Streaming `vidcolor track` (decode -> embed -> propagate -> write frame by frame) and folder tracking.

Streaming must give the outputs of an in-memory reference written here (the whole clip propagated as one tensor,
torch's arg-max, the in-memory overlay and strip writers) frame for frame and hold only the propagator's context; a
folder run loads the model once, writes each video atomically with a marker last, skips
finished videos on a rerun, reports a bad video in one line and goes on; bad folder inputs are one line, exit 2.
"""

from __future__ import annotations

import gc
import os
import re
import subprocess
import sys
import weakref
from pathlib import Path

import numpy as np
import pytest
import torch
from synthetic import make_corrupt_video, make_moving_texture_video, moving_texture_frames

from vidcolor.io.images import read_label_png, read_rgb, write_label_png, write_rgb

VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))
TINY_NET = ["+net.dim=8", "+net.backbone_channels=16", "+net.head_channels=16"]
PATCH, SHIFT, START = 12, (2, 1), (6, 6)


def vidcolor(*args) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.run([VIDCOLOR, *map(str, args)], capture_output=True, text=True, env=env, timeout=180)


def compose_track(overrides):
    from vidcolor.config import compose

    return compose("track", overrides=overrides)


def patch_mask(t: int, size_hw=(64, 64)) -> np.ndarray:
    m = np.zeros(size_hw, np.uint8)
    x, y = START[0] + t * SHIFT[0], START[1] + t * SHIFT[1]
    m[y : y + PATCH, x : x + PATCH] = 1
    m[44:60, 40:60] = 2  # a static second object
    return m


def make_video(path, num_frames=14, seed=0):
    video, _ = make_moving_texture_video(
        path, num_frames=num_frames, shift_xy=SHIFT, patch=PATCH, start_xy=START, seed=seed
    )
    write_label_png(Path(path).with_suffix(".png"), patch_mask(0))
    return video, Path(path).with_suffix(".png")


def read_outputs(out: Path):
    from vidcolor.io.video import read_video

    masks = np.stack([read_label_png(p) for p in sorted((out / "masks").glob("*.png"))])  # T H W
    return masks, read_video(out / "overlay.mp4")[0], read_rgb(out / "strip.png")


# ---- streaming equals in memory -------------------------------------------------------------------------------


def in_memory_reference(net, propagator, frames: np.ndarray, first_mask: np.ndarray) -> np.ndarray:
    """The masks of the whole clip propagated as one tensor and arg-maxed by torch (the in-memory algorithm, kept
    here as the reference of `PointerSegmentTracker`, whose `__call__` is now its `stream`)."""
    from vidcolor.inference import embedder_input
    from vidcolor.propagate import grid_to_image, labels_to_grid, propagate_video
    from vidcolor.tasks.segments import mask_to_onehot

    gray, grid_hw = embedder_input(net, frames, propagator.input_size)  # T C H' W'
    labels0 = labels_to_grid(mask_to_onehot(first_mask, int(first_mask.max())), grid_hw)  # K h w
    out = [first_mask.astype(np.uint8)]
    for probs in list(propagate_video(net, gray, labels0, propagator))[1:]:  # K h w
        out.append(grid_to_image(probs, frames.shape[1:3]).argmax(0).numpy().astype(np.uint8))
    return np.stack(out)  # T H W


@pytest.mark.parametrize(
    "preset",
    [
        ["propagator=paper", "propagator.input_size=[128,96]", "propagator.temperature=0.05"],  # clip, N 3, resized
        [
            "propagator=crw",
            "propagator.window=4",
            "propagator.radius=4",  # causal, keep first, radius,
            "propagator.input_size=[128,128]",
        ],  # top-k
    ],
)
def test_streaming_track_equals_in_memory_frame_for_frame(tmp_path, preset, monkeypatch):
    import functools

    from hydra.utils import instantiate

    from vidcolor import presets
    from vidcolor.cli.track import run
    from vidcolor.embedders import from_config
    from vidcolor.io.video import VideoWriter, read_video
    from vidcolor.tasks import videos
    from vidcolor.tasks.segments import PointerSegmentTracker
    from vidcolor.viz.overlay import write_overlay_video, write_strip

    # one encoder thread: libx264's frame threads are not bit-reproducible on a loaded machine (io.video.VideoWriter)
    monkeypatch.setattr(videos, "VideoWriter", functools.partial(VideoWriter, threads=1))
    # the preset as if given on the command line (in process there is none: the shipped model's stored one would win)
    monkeypatch.setattr(presets, "command_line_overrides", lambda cfg=None: [*preset, "adapt=none"])

    video, mask = make_video(tmp_path / "clip.mp4")
    cfg = compose_track(
        [f"video={video}", f"mask={mask}", "device=cpu", *preset, "adapt=none", f"out={tmp_path / 'stream'}"]
    )
    run(cfg)  # the shipped model, streamed
    masks, overlay_frames, strip_image = read_outputs(tmp_path / "stream")
    assert masks.shape == (14, 64, 64)
    frames, fps = read_video(video)
    net, propagator = from_config(cfg).net, instantiate(cfg.propagator)
    expected = in_memory_reference(net, propagator, frames, patch_mask(0))
    np.testing.assert_array_equal(masks, expected)
    np.testing.assert_array_equal(PointerSegmentTracker(net, propagator)(frames, patch_mask(0)), expected)
    memory = tmp_path / "memory"  # the in-memory writers on those masks
    write_overlay_video(memory / "overlay.mp4", frames, expected, fps=fps)
    write_strip(memory / "strip.png", frames, expected)
    np.testing.assert_array_equal(overlay_frames, read_video(memory / "overlay.mp4")[0])
    np.testing.assert_array_equal(strip_image, read_rgb(memory / "strip.png"))
    assert len(np.unique(masks[1:])) > 1  # something is tracked


def test_propagate_video_stream_pulls_lazily_and_holds_only_the_context():
    """Frame t is read when target t comes, and frames no later target needs are let go."""
    from vidcolor.checkpoint import random_embedder
    from vidcolor.propagate import Propagator, propagate_video

    net = random_embedder(0, dim=8, backbone_channels=8, head_channels=8)
    gray = torch.rand(12, 1, 32, 32) * 2 - 1  # T 1 H W
    labels0 = torch.rand(2, 4, 4)  # K h w
    for prop in (Propagator(window=3), Propagator(window=2, keep_first=True, embed_mode="causal")):
        alive, pulled = [], []

        def frames(alive=alive, pulled=pulled):
            for t in range(len(gray)):
                frame = gray[t].clone()  # 1 H W, a fresh tensor each time
                alive.append(weakref.ref(frame))
                pulled.append(t)
                yield frame

        want = list(propagate_video(net, gray, labels0, prop))
        for t, labels in enumerate(propagate_video(net, frames(), labels0, prop, num_frames=len(gray))):
            assert pulled[-1] == t  # no read-ahead
            torch.testing.assert_close(labels, want[t], rtol=0, atol=0)
            gc.collect()
            held = sum(r() is not None for r in alive)
            assert held <= max(prop.window, 4) + 2, (t, held)


def test_video_writer_is_atomic_and_equals_write_video(tmp_path):
    from vidcolor.errors import InputError
    from vidcolor.io.video import VideoWriter, read_video, write_video

    frames, _ = moving_texture_frames(5)
    write_video(tmp_path / "a.mp4", frames, 10, threads=1)  # 1 encoder thread: bit-reproducible under load
    with VideoWriter(tmp_path / "b.mp4", 10, threads=1) as out:
        for f in frames:
            out.write(f)
    np.testing.assert_array_equal(read_video(tmp_path / "a.mp4")[0], read_video(tmp_path / "b.mp4")[0])
    with pytest.raises(RuntimeError), VideoWriter(tmp_path / "c.mp4", 10) as out:
        out.write(frames[0])
        raise RuntimeError("stop")
    with pytest.raises(InputError, match="32x32"), VideoWriter(tmp_path / "d.mp4", 10) as out:
        out.write(frames[0])
        out.write(frames[0][:32, :32])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4", "b.mp4"]  # no partial files left


# ---- folders ----------------------------------------------------------------------------------------------------


def make_davis(root: Path, seqs=("alpha", "beta", "gamma"), num_frames=6) -> Path:
    for i, seq in enumerate(seqs):
        frames, _ = moving_texture_frames(num_frames, SHIFT, (64, 64), PATCH, START, seed=i)
        for t, frame in enumerate(frames):
            write_rgb(root / "JPEGImages" / "480p" / seq / f"{t:05d}.jpg", frame)
        write_label_png(root / "Annotations" / "480p" / seq / "00000.png", patch_mask(0))
    return root


def test_folder_run_loads_the_model_once_and_resumes_after_an_interruption(tmp_path, monkeypatch):
    from vidcolor.cli import track
    from vidcolor.cli.track import run
    from vidcolor.tasks import videos

    root, out = make_davis(tmp_path / "davis"), tmp_path / "out"
    loads, real_build = [], track.build_tracker  # builds the tracker, loads the model
    monkeypatch.setattr(track, "build_tracker", lambda cfg: loads.append(1) or real_build(cfg))
    real_track, seen = videos.track_video, []

    def interrupted(tracker, opened, dest, *args, **kwargs):  # Ctrl-C during the second video
        seen.append(opened.video.name)
        if len(seen) == 2:
            real_track(tracker, opened, dest, max_frames=3)  # part of it written...
            raise KeyboardInterrupt
        return real_track(tracker, opened, dest, *args, **kwargs)

    monkeypatch.setattr(videos, "track_video", interrupted)
    cfg = compose_track([f"video={root}", "ckpt=random", *TINY_NET, "device=cpu", f"out={out}"])
    with pytest.raises(KeyboardInterrupt):
        run(cfg)
    assert sorted(p.name for p in out.iterdir()) == ["alpha"]  # ...but nothing of it is left
    assert (out / "alpha" / "done.json").is_file() and len(loads) == 1
    stamp = (out / "alpha" / "done.json").stat().st_mtime_ns
    monkeypatch.setattr(videos, "track_video", real_track)
    report = run(cfg)  # the rerun
    assert report.skipped == ["alpha"] and report.done == ["beta", "gamma"] and not report.failed
    assert (out / "alpha" / "done.json").stat().st_mtime_ns == stamp  # the finished video was not redone
    assert len(loads) == 2  # once per run, not per video
    for seq in ("alpha", "beta", "gamma"):
        masks, overlay, _ = read_outputs(out / seq)
        assert [p.name for p in sorted((out / seq / "masks").glob("*.png"))] == [f"{t:05d}.png" for t in range(6)]
        assert overlay.shape == (6, 64, 64, 3) and (masks[0] == patch_mask(0)).all()
        assert videos.read_done(out / seq)["frames"] == 6
    assert run(cfg).skipped == ["alpha", "beta", "gamma"]  # a third run does nothing


def test_folder_of_videos_a_bad_video_is_reported_and_the_rest_complete(tmp_path):
    folder = tmp_path / "videos"
    make_video(folder / "first.mp4", num_frames=5)
    make_video(folder / "second.mp4", num_frames=5, seed=1)
    make_corrupt_video(folder / "broken.mp4")
    write_label_png(folder / "broken.png", patch_mask(0))
    write_label_png(folder / "small.png", np.ones((32, 32), np.uint8))  # a mask of the wrong size
    make_moving_texture_video(folder / "small.mp4", num_frames=5, shift_xy=SHIFT, patch=PATCH, start_xy=START)
    out = tmp_path / "out"
    res = vidcolor("track", f"video={folder}", "method=identity", f"out={out}", f"hydra.run.dir={tmp_path / 'run'}")
    assert res.returncode == 1, res.stderr
    lines = re.findall(r"vidcolor track: [^\r\n]*", res.stderr)  # between the progress bars
    assert len(lines) == 3, res.stderr
    assert lines[0].startswith("vidcolor track: broken: failed: ") and "broken.mp4" in lines[0]
    assert lines[1].startswith("vidcolor track: small: failed: ") and "small.png" in lines[1]
    assert lines[2].startswith("vidcolor track: error: 2 of 4 videos failed: broken, small")
    assert "Traceback" not in res.stderr
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["first", "second", "summary.json"]
    for name in ("first", "second"):
        assert (out / name / "done.json").is_file() and len(list((out / name / "masks").glob("*.png"))) == 5


def _bad_folders(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    no_mask = tmp_path / "no_mask"
    make_video(no_mask / "a.mp4", num_frames=3)
    make_moving_texture_video(no_mask / "b.mp4", num_frames=3)  # no b.png beside it
    davis = make_davis(tmp_path / "davis", seqs=("alpha",), num_frames=3)
    (davis / "Annotations" / "480p" / "alpha" / "00000.png").unlink()
    return {
        "missing_folder": ([f"video={tmp_path / 'nothere'}"], tmp_path / "nothere"),
        "no_videos": ([f"video={empty}"], empty),
        "mask_missing": ([f"video={no_mask}"], no_mask / "b.png"),
        "davis_mask_missing": ([f"video={davis}"], davis / "Annotations" / "480p" / "alpha" / "00000.png"),
        "mask_with_folder": ([f"video={empty}", f"mask={tmp_path / 'm.png'}"], tmp_path / "m.png"),
    }


@pytest.mark.parametrize(
    "case", ["missing_folder", "no_videos", "mask_missing", "davis_mask_missing", "mask_with_folder"]
)
def test_folder_bad_input_is_one_line_exit_2(tmp_path, case):
    overrides, named = _bad_folders(tmp_path)[case]
    res = vidcolor(
        "track", *overrides, "method=identity", f"out={tmp_path / 'out'}", f"hydra.run.dir={tmp_path / 'run'}"
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("vidcolor track: error: ") and str(named) in lines[0]
    assert not [p for p in (tmp_path / "out").iterdir()]  # nothing written


# ---- fast paths against their references --------------------------------------------------------------------


def test_first_argmax_equals_torch_argmax_with_ties():
    from vidcolor.propagate import first_argmax

    g = torch.Generator().manual_seed(0)
    for K in (1, 2, 5):
        scores = torch.rand(K, 37, 53, generator=g)
        scores[:, :5] = 0.5  # ties: the first channel wins
        scores[-1, 7:9] = scores[0, 7:9]
        assert torch.equal(first_argmax(scores), scores.argmax(0))


def test_overlay_equals_the_every_pixel_reference():
    from vidcolor.viz.overlay import overlay, overlay_reference

    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, (48, 80, 3)).astype(np.uint8)
    mask = np.zeros((48, 80), np.uint8)
    mask[5:30, 10:40], mask[20:45, 50:75] = 1, 3
    for alpha in (0.5, 0.3):
        np.testing.assert_array_equal(overlay(frame, mask, alpha), overlay_reference(frame, mask, alpha))
    np.testing.assert_array_equal(overlay(frame, mask * 0), frame)


def test_cached_local_tile_masks_give_the_uncached_result():
    from vidcolor import pointer

    g = torch.Generator().manual_seed(0)
    feats, labels, tgt = (
        torch.randn(4, 8, 13, 19, generator=g),
        torch.rand(4, 3, 13, 19, generator=g),
        torch.randn(8, 13, 19, generator=g),
    )
    args = (feats, tgt, labels, 0.1, 4, 5, "disc", 1, 8)
    cached = pointer.copy_labels_local(*args)
    assert pointer.local_tile_bias.cache_info().currsize > 0
    fresh, pointer.local_tile_bias = pointer.local_tile_bias, pointer.local_tile_bias.__wrapped__
    try:
        assert torch.equal(pointer.copy_labels_local(*args), cached)
    finally:
        pointer.local_tile_bias = fresh
