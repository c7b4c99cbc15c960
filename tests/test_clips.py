"""data/clips.py: the cached index, skipping bad videos, clip timing, tensors, retries and determinism."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
import torch

from synthetic import (decode_index, index_frames, make_corrupt_video, make_frame_folder, make_index_video,
                       make_kinetics_root, make_short_video)
from vidcolor.data import clips as C
from vidcolor.errors import InputError
from vidcolor.io.video import VideoInfo


def _layout(tmp_path):
    root = tmp_path / "root"
    good = make_kinetics_root(root, num_videos=2, num_frames=30, fps=30.0)
    folder = make_frame_folder(root / "train" / "c" / "frames", index_frames(20))
    bad = make_corrupt_video(root / "train" / "c" / "corrupt.mp4")
    short = make_short_video(root / "train" / "c" / "short.mp4", num_frames=3)
    (root / "train" / "c" / "notes.txt").write_text("not a video")
    return root, good, folder, bad, short


def test_index_skips_corrupt_and_short_with_one_warning_each(tmp_path):
    root, good, folder, bad, short = _layout(tmp_path)
    with pytest.warns(C.SkippedVideoWarning) as record:
        index = C.build_index(root / "train", min_span_sec=0.5, cache_path=tmp_path / "index.json")
    messages = [str(w.message) for w in record if issubclass(w.category, C.SkippedVideoWarning)]
    assert len(messages) == 2
    assert any("corrupt.mp4" in m for m in messages) and any("short.mp4" in m and "too short" in m for m in messages)
    assert index.num_skipped == 2
    assert sorted(v.path for v in index.videos) == sorted(str(p.resolve()) for p in [*good, folder])
    frames_info = next(v for v in index.videos if v.path.endswith("frames"))
    assert (frames_info.num_frames, frames_info.fps) == (20, 30.0)


def test_index_is_cached_and_invalidated_by_mtime(tmp_path, monkeypatch):
    root, good, *_ = _layout(tmp_path)
    cache = tmp_path / "index.json"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        C.build_index(root / "train", cache_path=cache)
    assert cache.is_file()
    calls = []
    real_probe = C.probe
    monkeypatch.setattr(C, "probe", lambda path, fps: calls.append(path) or real_probe(path, fps))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = C.build_index(root / "train", cache_path=cache)
        assert calls == [] and again.num_skipped == 1  # nothing probed again; the corrupt file is still skipped
        st = os.stat(good[0])
        os.utime(good[0], ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
        C.build_index(root / "train", cache_path=cache)
    assert calls == [good[0].resolve()]


def test_default_cache_path_falls_back_when_root_read_only(tmp_path, monkeypatch):
    assert C.default_cache_path(tmp_path) == tmp_path.resolve() / ".vidcolor_index.json"
    monkeypatch.setattr(C.os, "access", lambda *a: False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    path = C.default_cache_path(tmp_path)
    assert path.parent == tmp_path / "xdg" / "vidcolor" and path.name.startswith("index-")


def test_sample_clip_times_stay_inside_and_span():
    info = VideoInfo("v.mp4", 24.0, 49, 49 / 24, 64, 64)  # last frame at 2.0 s
    rng = np.random.default_rng(0)
    starts = []
    for _ in range(200):
        t = C.sample_clip_times(info, 4, 6.0, rng)
        assert np.allclose(np.diff(t), 1 / 6) and 0 <= t[0] and t[-1] <= 2.0 + 1e-9
        starts.append(t[0])
    assert max(starts) > 1.4 and min(starts) < 0.1  # the whole range of starts is used


def test_clip_frames_are_6fps_from_30fps(tmp_path):
    path = make_index_video(tmp_path / "v.mp4", 60, 30.0)
    info = C.probe(path)
    ds = C.ClipDataset([info], num_clips=8, size=32, stride=8)
    for key in range(8):
        rng = np.random.default_rng([0, key])
        frames = ds.read_clip(0, rng)
        idx = [decode_index(f) for f in frames]
        assert np.array_equal(np.diff(idx), [5, 5, 5]) and 0 <= idx[0] and idx[-1] <= 59


def test_item_shapes_ranges_and_determinism(tmp_path):
    paths = make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0, size=48)
    infos = [C.probe(p) for p in paths]
    ds = C.ClipDataset(infos, num_clips=4, size=32, stride=8, seed=3)
    item = ds[0]
    assert item["gray"].shape == (4, 1, 32, 32) and item["gray"].dtype == torch.float32
    assert item["ab"].shape == (4, 2, 4, 4) and item["ab"].dtype == torch.float32
    assert item["video_idx"].dtype == torch.long and item["video_idx"].ndim == 0
    assert -1 <= item["gray"].min() and item["gray"].max() <= 1 and item["gray"].max() > 0.4  # bright tinted blocks
    assert item["ab"].abs().max() > 5  # the tinted blocks carry color
    again = C.ClipDataset(infos, num_clips=4, size=32, stride=8, seed=3)[0]
    assert all(torch.equal(item[k], again[k]) for k in item)
    keys = range(6)
    other = [C.ClipDataset(infos, num_clips=4, size=32, stride=8, seed=4)[k]["gray"] for k in keys]
    assert any(not torch.equal(a, ds[k]["gray"]) for k, a in zip(keys, other))


def test_augment_same_crop_for_all_frames():
    frames = np.repeat(np.arange(40 * 50 * 3, dtype=np.uint32).reshape(1, 40, 50, 3) % 251, 3, 0).astype(np.uint8)
    out = C.augment_clip(frames, np.random.default_rng(0))
    assert out.shape[0] == 3 and all(np.array_equal(out[0], f) for f in out)
    assert out.shape[1] * out.shape[2] >= 0.3 * 40 * 50 and out.shape[1] <= 40 and out.shape[2] <= 50


def test_failed_decode_retries_another_video_and_counts(tmp_path):
    good = C.probe(make_index_video(tmp_path / "good.mp4", 30, 30.0))
    gone = VideoInfo(str(tmp_path / "gone.mp4"), 30.0, 30, 1.0, 64, 64)  # indexed, then deleted
    ds = C.ClipDataset([gone, good], num_clips=20, size=32)
    with pytest.warns(C.SkippedVideoWarning, match="gone.mp4"):
        items = [ds[k] for k in range(20)]
    assert all(int(it["video_idx"]) == 1 for it in items)
    assert ds.num_failures >= 3  # about half of 20 draws hit the missing file
    with pytest.raises(InputError, match="in a row"), pytest.warns(C.SkippedVideoWarning):
        C.ClipDataset([gone], num_clips=1, size=32, max_retries=2)[0]


def test_epoch_sampler_keys_differ_per_epoch():
    s = C.EpochSampler(3)
    assert list(s) == [0, 1, 2] and list(s) == [3, 4, 5]  # advances by itself
    s.set_epoch(0)
    assert list(s) == [0, 1, 2] and len(s) == 3


def test_sample_ab_pixels(tmp_path):
    paths = make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0)
    ds = C.ClipDataset([C.probe(p) for p in paths], num_clips=3, size=32, stride=8)
    ab = C.sample_ab_pixels(ds, num_clips=3, pixels_per_clip=10)
    assert ab.shape == (30, 2) and ab.dtype == np.float32 and np.abs(ab).max() > 5
