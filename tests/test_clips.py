"""data/index.py, augment.py, loader.py, clips.py: the cached index, skipping bad videos, clip timing, augmentation,
the resumable order, tensors, retries and determinism."""

from __future__ import annotations

import os
import warnings

import cv2
import numpy as np
import pytest
import torch
from synthetic import (
    decode_index,
    index_frames,
    make_corrupt_video,
    make_frame_folder,
    make_index_video,
    make_kinetics_root,
    make_short_video,
)

from vidcolor.data import augment as A
from vidcolor.data import clips as C
from vidcolor.data import index as I
from vidcolor.data import loader as Ld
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
    with pytest.warns(I.SkippedVideoWarning) as record:
        index = I.build_index(root / "train", min_span_sec=0.5, cache_path=tmp_path / "index.json")
    messages = [str(w.message) for w in record if issubclass(w.category, I.SkippedVideoWarning)]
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
        I.build_index(root / "train", cache_path=cache)
    assert cache.is_file()
    calls = []
    real_probe = I.probe
    monkeypatch.setattr(I, "probe", lambda path, fps: calls.append(path) or real_probe(path, fps))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = I.build_index(root / "train", cache_path=cache)
        assert calls == [] and again.num_skipped == 1  # nothing probed again; the corrupt file is still skipped
        st = os.stat(good[0])
        os.utime(good[0], ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
        I.build_index(root / "train", cache_path=cache)
    assert calls == [good[0].resolve()]


def test_default_cache_path_is_the_user_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    path = I.default_cache_path(tmp_path)
    assert path.parent == tmp_path / "xdg" / "vidcolor" and path.name.startswith("index-")  # never in the root
    assert I.default_cache_path(tmp_path / "other") != path  # keyed by the root


def test_sample_clip_times_stay_inside_and_span():
    info = VideoInfo("v.mp4", 24.0, 49, 49 / 24, 64, 64)  # last frame at 2.0 s
    rng = np.random.default_rng(0)
    starts = []
    for _ in range(200):
        t = C.sample_clip_times(info, 4, 6.0, rng)
        assert np.allclose(np.diff(t), 1 / 6) and t[0] >= 0 and t[-1] <= 2.0 + 1e-9
        starts.append(t[0])
    assert max(starts) > 1.4 and min(starts) < 0.1  # the whole range of starts is used


def test_clip_frames_are_6fps_from_30fps(tmp_path):
    path = make_index_video(tmp_path / "v.mp4", 60, 30.0)
    info = I.probe(path)
    ds = C.ClipDataset([info], num_clips=8, size=32, stride=8)
    for key in range(8):
        rng = np.random.default_rng([0, key])
        frames = ds.read_clip(0, rng)
        idx = [decode_index(f) for f in frames]
        assert np.array_equal(np.diff(idx), [5, 5, 5]) and idx[0] >= 0 and idx[-1] <= 59


def test_item_shapes_ranges_and_determinism(tmp_path):
    paths = make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0, size=48)
    infos = [I.probe(p) for p in paths]
    ds = C.ClipDataset(infos, num_clips=4, size=32, stride=8, seed=3)
    item = ds[0]
    assert item["gray"].shape == (4, 1, 32, 32) and item["gray"].dtype == torch.float32
    assert item["ab"].shape == (4, 2, 4, 4) and item["ab"].dtype == torch.float32
    assert item["video_idx"].dtype == torch.long and item["video_idx"].ndim == 0
    assert item["gray"].min() >= -1 and item["gray"].max() <= 1 and item["gray"].max() > 0.4  # bright tinted blocks
    assert item["ab"].abs().max() > 5  # the tinted blocks carry color
    again = C.ClipDataset(infos, num_clips=4, size=32, stride=8, seed=3)[0]
    assert all(torch.equal(item[k], again[k]) for k in item)
    keys = range(6)
    other = [C.ClipDataset(infos, num_clips=4, size=32, stride=8, seed=4)[k]["gray"] for k in keys]
    assert any(not torch.equal(a, ds[k]["gray"]) for k, a in zip(keys, other))


def test_augment_same_crop_for_all_frames():
    frames = np.repeat(np.arange(40 * 50 * 3, dtype=np.uint32).reshape(1, 40, 50, 3) % 251, 3, 0).astype(np.uint8)
    out = A.augment_clip(frames, np.random.default_rng(0))
    assert len(out) == 3 and all(np.array_equal(out[0], f) for f in out)
    h, w, _ = out[0].shape
    assert h * w >= 0.3 * 40 * 50 and h <= 40 and w <= 50


def test_failed_decode_retries_another_video_and_counts(tmp_path):
    good = I.probe(make_index_video(tmp_path / "good.mp4", 30, 30.0))
    gone = VideoInfo(str(tmp_path / "gone.mp4"), 30.0, 30, 1.0, 64, 64)  # indexed, then deleted
    ds = C.ClipDataset([gone, good], num_clips=20, size=32)
    with pytest.warns(I.SkippedVideoWarning, match="gone.mp4"):
        items = [ds[k] for k in range(20)]
    assert all(int(it["video_idx"]) == 1 for it in items)
    assert ds.num_failures >= 3  # about half of 20 draws hit the missing file
    with pytest.raises(InputError, match="in a row"), pytest.warns(I.SkippedVideoWarning):
        C.ClipDataset([gone], num_clips=1, size=32, max_retries=2)[0]


@pytest.mark.parametrize("method", ["spawn", "forkserver"])  # not fork: forking this many-threaded process can hang
def test_workers_started_by_spawn_or_forkserver_give_the_same_clips_and_count_failures(tmp_path, method):
    """Loader workers not forked from this process: the clips of the single-process loader, and the failed decodes
    of all workers counted in the dataset the main process holds (the counter's lock must reach spawned workers)."""
    good = I.probe(make_index_video(tmp_path / "good.mp4", 30, 30.0))
    gone = VideoInfo(str(tmp_path / "gone.mp4"), 30.0, 30, 1.0, 64, 64)  # indexed, then deleted
    args = dict(num_clips=8, size=32, seed=1)
    alone = C.ClipDataset([gone, good], **args)
    with pytest.warns(I.SkippedVideoWarning):
        expected = [alone[k]["gray"] for k in range(8)]
    assert alone.num_failures > 0
    ds = C.ClipDataset([gone, good], **args)
    loader = torch.utils.data.DataLoader(
        ds, batch_size=2, num_workers=2, multiprocessing_context=method, worker_init_fn=Ld.worker_init
    )
    got = torch.cat([batch["gray"] for batch in loader])
    assert torch.equal(got, torch.stack(expected))
    assert ds.num_failures == alone.num_failures


def test_epoch_sampler_keys_differ_per_epoch():
    s = Ld.EpochSampler(3)
    assert list(s) == [0, 1, 2] and list(s) == [3, 4, 5]  # advances by itself
    s.seek(0)
    assert list(s) == [0, 1, 2] and len(s) == 3
    s.seek(1, 2)  # a resume two keys into epoch 1: the rest of it, then epoch 2 whole
    assert list(s) == [5] and list(s) == [6, 7, 8]
    assert not hasattr(s, "set_epoch")  # Lightning's epoch number must not move it (see the class docstring)


def test_epoch_sampler_shards_over_ranks(monkeypatch):
    """Under DDP each rank takes every world-th key of an epoch, the same count on every rank, all disjoint."""
    s = Ld.EpochSampler(7)
    shards = {}
    for rank in range(3):
        monkeypatch.setattr(Ld.EpochSampler, "_shard", staticmethod(lambda r=rank: (r, 3)))
        s.seek(1)
        shards[rank] = list(s)
        assert len(s) == 2
    assert shards == {0: [7, 10], 1: [8, 11], 2: [9, 12]}


def test_resumable_loader_state_maps_batches_to_epoch_and_offset():
    ds = list(range(100))
    loader = Ld.ResumableLoader(ds, batch_size=2, sampler=Ld.EpochSampler(8), drop_last=True, batches_done=lambda: 6)
    assert loader.state_dict() == {"batches_done": 6, "batches_per_epoch": 4, "batch_size": 2}
    fresh = Ld.ResumableLoader(ds, batch_size=2, sampler=Ld.EpochSampler(8), drop_last=True)
    fresh.load_state_dict(loader.state_dict())  # 6 batches done = epoch 1, 2 of its 4 batches
    assert [b.tolist() for b in fresh] == [[12, 13], [14, 15]]
    with pytest.raises(InputError, match="clips_per_epoch"):
        Ld.ResumableLoader(ds, batch_size=4, sampler=Ld.EpochSampler(8)).load_state_dict(loader.state_dict())


def test_sample_ab_pixels(tmp_path):
    paths = make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0)
    ds = C.ClipDataset([I.probe(p) for p in paths], num_clips=3, size=32, stride=8)
    ab = C.sample_ab_pixels(ds, num_clips=3, pixels_per_clip=10)
    assert ab.shape == (30, 2) and ab.dtype == np.float32 and np.abs(ab).max() > 5


def _coordinate_frames(num_frames: int, h: int = 200, w: int = 240) -> np.ndarray:
    """uint8 T H W 3 whose pixel (y, x) holds (x, y, 0): a crop's first pixel tells where it was cut."""
    yy, xx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    frame = np.stack([xx, yy, np.zeros_like(xx)], axis=-1).astype(np.uint8)
    return np.repeat(frame[None], num_frames, 0)


def _origin(crop: np.ndarray) -> tuple[int, int]:
    return int(crop[0, 0, 0]), int(crop[0, 0, 1])  # (x0, y0) of the box it was cut from (no flip)


def test_moved_box_shifts_scales_and_stays_inside():
    assert A.moved_box((50, 40, 100, 80), 200, 240, (10, -6)) == (60, 34, 100, 80)  # centre moved by (10, -6)
    assert A.moved_box((50, 40, 100, 80), 200, 240, (0, 0), 0.5) == (75, 60, 50, 40)  # same centre, half size
    assert A.moved_box((50, 40, 100, 80), 200, 240, (1000, -1000)) == (140, 0, 100, 80)  # pushed back inside
    assert A.moved_box((0, 0, 240, 200), 200, 240, (0, 0), 2.0) == (0, 0, 240, 200)  # capped at the frame


def test_target_jitter_moves_only_the_target_by_the_amount_asked():
    frames = _coordinate_frames(4)
    shifts = []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        box = A.random_crop_box(200, 240, np.random.default_rng(seed))
        out = A.augment_clip(frames, rng, flip=False, target_shift=0.2)
        assert all(np.array_equal(out[0], f) for f in out[:3])  # the references share one crop
        assert _origin(out[0]) == box[:2] and out[0].shape[:2] == (box[3], box[2])
        # the same draws, replayed: the target's box is the references' box moved by jittered_box
        replay = np.random.default_rng(seed)
        A.random_crop_box(200, 240, replay)  # flip=False draws no flip
        want = A.jittered_box(box, 200, 240, replay, 0.2, 0.0)
        assert _origin(out[3]) == want[:2] and out[3].shape[:2] == (want[3], want[2])
        dx, dy = want[0] - box[0], want[1] - box[1]
        assert abs(dx) <= 0.2 * box[2] + 1 and abs(dy) <= 0.2 * box[3] + 1  # never more than asked
        shifts.append(max(abs(dx) / box[2], abs(dy) / box[3]))
    assert max(shifts) > 0.1  # and it does move (by up to 0.2 of the side, cut short only at the frame border)
    plain = A.augment_clip(frames, np.random.default_rng(0), flip=False)
    assert all(np.array_equal(plain[0], f) for f in plain)  # off: all four frames share the crop


def test_target_jitter_scale_changes_the_target_size():
    frames = _coordinate_frames(4)
    ratios = []
    for seed in range(30):
        out = A.augment_clip(frames, np.random.default_rng(seed), flip=False, min_area=0.2, target_scale=0.3)
        ratios.append(out[3].shape[1] / out[0].shape[1])
    assert min(ratios) < 0.95 and max(ratios) > 1.05 and min(ratios) >= 1 / 1.3 - 0.02


def test_photo_clip_moves_one_image_at_constant_velocity():
    image = _coordinate_frames(1)[0]
    checked = 0
    for seed in range(40):
        out, boxes, mirrored = A.photo_clip(image, 4, np.random.default_rng(seed), shift=0.05, scale=0.0, min_area=0.2)
        assert {f.shape for f in out} == {out[0].shape}  # scale 0: the box keeps its size
        h, w, _ = out[0].shape
        origins = np.array([_origin(f) for f in out])  # T 2 (x0, y0)
        assert mirrored == (out[0][0, 0, 0] > out[0][0, -1, 0])
        at_border = (origins.min() == 0) or (origins[:, 0] + w >= 240).any() or (origins[:, 1] + h >= 200).any()
        if mirrored or at_border:  # mirrored: the first pixel is the top-right; at the border moves are cut
            continue
        steps = np.diff(origins, axis=0)  # the same move every frame (+-1 px of rounding)
        assert np.abs(steps - steps[0]).max() <= 1 and np.abs(steps[0]).max() <= 0.05 * max(h, w) + 1
        checked += 1
    assert checked >= 5


def test_dataset_jitter_is_off_by_default_and_deterministic(tmp_path):
    good = [I.probe(p) for p in make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0)]
    plain = C.ClipDataset(good, num_clips=3, size=32, stride=8, augment=True)[1]
    again = C.ClipDataset(good, num_clips=3, size=32, stride=8, augment=True, target_shift=0.0)[1]
    assert torch.equal(plain["gray"], again["gray"])  # options off: the paper's clips, draw for draw
    jit = C.ClipDataset(good, num_clips=3, size=32, stride=8, augment=True, target_shift=0.3, photo_prob=0.5)
    assert torch.equal(jit[1]["gray"], jit[1]["gray"]) and jit[1]["gray"].shape == plain["gray"].shape
    with pytest.raises(InputError, match="target_shift"):
        C.ClipDataset(good, num_clips=3, size=32, target_shift=1.5)
    with pytest.raises(InputError, match="photo_prob"):
        C.ClipDataset(good, num_clips=3, size=32, photo_prob=2)


@pytest.mark.parametrize("flip", [False, True])
def test_box_correspondence_finds_the_same_image_point(flip):
    image = _coordinate_frames(1, 200, 240)[0].astype(np.float32)  # pixel (y, x) holds (x, y)
    src, dst = (30, 40, 128, 96), (50, 30, 160, 120)
    size, stride = 64, 8
    match = A.box_correspondence(src, dst, size, stride, flip)
    crops = [
        cv2.resize(np.ascontiguousarray(c), (size, size), interpolation=cv2.INTER_LINEAR)
        for c in A.crop_frames([image, image], [src, dst], flip)
    ]
    cell = lambda crop: crop.reshape(8, 8, 8, 8, 3).mean(axis=(1, 3))  # 8 x 8 cells: mean (x, y) image coords
    a, b = cell(crops[0]).reshape(64, 3), cell(crops[1]).reshape(64, 3)
    assert (match >= 0).sum() > 30 and (match == -1).sum() > 0  # some of src lies outside dst
    ok = match >= 0
    gap = np.abs(a[ok, :2] - b[match[ok], :2])  # image coordinates of matched cells: within a dst cell's extent
    assert gap[:, 0].max() <= 160 / 8 and gap[:, 1].max() <= 120 / 8
    inside = (a[:, 0] > 50 + 10) & (a[:, 0] < 210 - 10) & (a[:, 1] > 30 + 8) & (a[:, 1] < 150 - 8)
    assert np.all(ok[inside])  # every src cell well inside dst is matched


@pytest.mark.shared_data
def test_dataset_returns_the_true_match_of_moved_photo_clips(kinetics_root):
    infos = [I.probe(p) for p in I.find_videos(kinetics_root / "train")[:3]]
    ds = C.ClipDataset(infos, num_clips=6, size=64, stride=8, photo_prob=1.0, photo_shift=0.1)
    for key in range(6):
        item = ds[key]
        match = item["match"]  # Q
        assert match.shape == (64,) and (match >= 0).sum() > 20
        # the gray value of a matched target cell is the gray value of its match in the last reference
        g_t = item["gray"][3, 0].reshape(8, 8, 8, 8).mean((1, 3)).reshape(-1)
        g_r = item["gray"][2, 0].reshape(8, 8, 8, 8).mean((1, 3)).reshape(-1)
        ok = match >= 0
        err = (g_t[ok] - g_r[match[ok]]).abs().mean()  # the true match: the same content, up to resampling
        shuffled = (g_t[ok] - g_r[match[ok]][torch.randperm(int(ok.sum()))]).abs().mean()  # any other cell
        assert err < 0.5 * shuffled
    plain = C.ClipDataset(infos, num_clips=2, size=64, stride=8)
    assert "match" not in plain[0]  # off: the paper's batch has no match key


def test_gray_jitter_changes_each_frames_gray_input_only():
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (4, 32, 32, 3), dtype=np.uint8)
    plain = C.clip_tensors(frames, 32, 8)
    jit = C.clip_tensors(frames, 32, 8, gray_jitter=0.3, rng=np.random.default_rng(1))
    again = C.clip_tensors(frames, 32, 8, gray_jitter=0.3, rng=np.random.default_rng(1))
    assert torch.equal(jit["ab"], plain["ab"])  # the color targets are untouched
    assert torch.equal(jit["gray"], again["gray"]) and jit["gray"].dtype == torch.float32  # drawn from rng alone
    diff = (jit["gray"] - plain["gray"]).abs().mean(dim=(1, 2, 3))  # per frame
    assert (diff > 0.01).all() and jit["gray"].min() >= -1 and jit["gray"].max() <= 1
    moved = (jit["gray"] - plain["gray"]).mean(dim=(1, 2, 3))
    assert len(set(np.round(moved.numpy(), 4))) == 4  # every frame changed its own way
    zero = C.clip_tensors(frames, 32, 8, gray_jitter=0.0, rng=np.random.default_rng(1))
    assert torch.equal(zero["gray"], plain["gray"])
    with pytest.raises(InputError, match="gray_jitter"):
        C.ClipDataset([VideoInfo("x", 24.0, 10, 0.4, 32, 32)], num_clips=1, gray_jitter=2)


def test_rescale_crops_squares_at_the_scale_asked_without_resizing():
    frames = np.random.default_rng(0).integers(0, 256, (4, 96, 160, 3), dtype=np.uint8)
    scaled = A.rescale_frames(frames, 64)
    assert scaled.shape == (4, 64, 107, 3)  # short side 64, aspect kept (160 * 64 / 96 = 106.7)
    assert np.array_equal(scaled[2], cv2.resize(frames[2], (107, 64), interpolation=cv2.INTER_AREA))
    for seed in range(10):
        box = A.random_crop_box(64, 107, np.random.default_rng(seed), side=48)
        assert box[2:] == (48, 48) and 0 <= box[0] <= 107 - 48 and 0 <= box[1] <= 16
    out = A.augment_clip(scaled, np.random.default_rng(3), flip=False, side=48)
    x0, y0, _, _ = A.random_crop_box(64, 107, np.random.default_rng(3), side=48)  # the same draw, replayed
    assert all(np.array_equal(f, s[y0 : y0 + 48, x0 : x0 + 48]) for f, s in zip(out, scaled))  # one box, no resize


def test_dataset_rescale_keeps_the_pixel_scale_of_the_chosen_short_side(tmp_path):
    good = [I.probe(p) for p in make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0)]
    h, w = good[0].height, good[0].width
    ds = C.ClipDataset(good, num_clips=4, size=32, stride=8, augment=True, rescale=[h, h])  # short side as read
    item, plain = ds[1], C.ClipDataset(good, num_clips=4, size=32, stride=8, augment=True)[1]
    assert item["gray"].shape == plain["gray"].shape == (4, 1, 32, 32)
    # at the native scale a 32 px crop is a 32 px window of the frame as read: find it in the decoded frames
    rng = np.random.default_rng([0, 1])
    video = int(rng.integers(2))
    frames = ds.read_clip(video, rng)
    rng.uniform(h, h)  # the rescale draw
    x0, y0, cw, ch = A.random_crop_box(h, w, rng, side=32)
    mirror = rng.random() < 0.5
    crop = frames[0, y0 : y0 + 32, x0 : x0 + 32]
    want = C.clip_tensors([crop[:, ::-1] if mirror else crop], 32, 8)["gray"][0]
    assert torch.allclose(item["gray"][0], want)
    with pytest.raises(InputError, match="rescale"):
        C.ClipDataset(good, num_clips=3, size=32, rescale=[16, 64])  # a short side below the crop


def test_lab_input_is_the_lab_formula_and_channel_dropout_zeroes_one_channel_per_frame():
    from vidcolor.data.color import lab_input

    frames = np.random.default_rng(0).integers(0, 256, (4, 32, 32, 3), dtype=np.uint8)
    plain = C.clip_tensors(frames, 32, 8)
    assert "lab" not in plain  # the paper's gray input only
    lab = C.clip_tensors(frames, 32, 8, input="lab")
    assert lab["lab"].shape == (4, 3, 32, 32) and torch.equal(lab["gray"], plain["gray"])
    assert torch.allclose(lab["lab"], lab_input(frames)) and torch.equal(lab["lab"][:, :1], plain["gray"])
    assert torch.equal(lab["ab"], plain["ab"])
    off = C.clip_tensors(frames, 32, 8, rng=np.random.default_rng(5), input="lab", channel_dropout=0.0)
    assert torch.equal(off["lab"], lab["lab"])
    drop = C.clip_tensors(frames, 32, 8, rng=np.random.default_rng(5), input="lab", channel_dropout=1.0)
    zeroed = (drop["lab"] == 0).flatten(2).all(-1)  # T 3: which channels are all zero
    assert zeroed.sum(1).tolist() == [1, 1, 1, 1]  # every frame loses exactly one channel ...
    rng = np.random.default_rng(5)
    chosen = []
    for _ in range(4):  # ... the one drawn from rng, in order
        rng.random()
        chosen.append(int(rng.integers(3)))
    assert zeroed.float().argmax(1).tolist() == chosen
    kept = ~zeroed[:, :, None, None].expand_as(drop["lab"])
    assert torch.equal(drop["lab"][kept], lab["lab"][kept]) and torch.equal(drop["ab"], plain["ab"])  # targets intact
    info = [VideoInfo("x", 24.0, 10, 0.4, 32, 32)]
    with pytest.raises(InputError, match="model.net.input=lab"):
        C.ClipDataset(info, num_clips=1, channel_dropout=0.5)  # dropout of the gray input: not an option
    with pytest.raises(InputError, match="channel_dropout"):
        C.ClipDataset(info, num_clips=1, input="lab", channel_dropout=1.5)
