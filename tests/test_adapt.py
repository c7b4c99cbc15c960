"""Test-time adaptation (vidcolor/adapt.py): a copy is trained, the loaded net never changes, the same seed gives the
same masks, the time limit stops adapting and tracking goes on, adapt=none is today's tracker bit for bit, and the
first-mask signal's known matches are exact."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
import torch
from synthetic import moving_texture_frames

from vidcolor.adapt import Adaptation, adapt_embedder, as_adaptation, clip_starts, first_mask_pair, trainable
from vidcolor.checkpoint import random_embedder
from vidcolor.errors import InputError
from vidcolor.propagate import Propagator
from vidcolor.tasks.segments import PointerSegmentTracker

PROP = Propagator(temperature=0.05, input_size=(64, 64))
FAST = dict(steps=3, clips_per_step=1, max_frames=12, shift_cells=2, clip_stride=2)


def tiny_net(seed: int = 0):
    return random_embedder(seed, dim=8, backbone_channels=16, head_channels=8, coords=False, temporal=False)


def clip(num_frames: int = 12):
    frames, _ = moving_texture_frames(num_frames, shift_xy=(2, 1), size_hw=(64, 64), patch=16, seed=3)  # T H W 3
    mask = np.zeros((64, 64), np.uint8)
    mask[8:24, 8:24] = 1
    return frames, mask


def centroids():
    return torch.tensor([[0.0, 0.0], [20.0, 10.0], [-15.0, 25.0], [30.0, -20.0]])


def state(net) -> dict:
    return {k: v.clone() for k, v in net.state_dict().items()}


@pytest.mark.parametrize("kind", ["colorize", "first_mask", "both"])
def test_adapted_track_leaves_the_loaded_weights_bit_for_bit(kind):
    net = tiny_net()
    before = state(net)
    frames, mask = clip()
    tracker = PointerSegmentTracker(net, PROP, adaptation=Adaptation(kind=kind, lr=1e-2, **FAST), centroids=centroids())
    tracker(frames, mask)
    after = net.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)
    adapted = tracker.last_adapted
    assert adapted is not None and adapted.steps == 3 and adapted.embedder is not net
    moved = [k for k, v in adapted.embedder.state_dict().items() if not torch.equal(v, before[k])]
    assert moved  # the copy did learn something
    assert all(not p.requires_grad for p in adapted.embedder.parameters())


def test_same_seed_same_masks_other_seed_other_weights():
    frames, mask = clip()
    cfg = Adaptation(kind="both", lr=1e-2, **FAST)

    def run(seed):
        tracker = PointerSegmentTracker(
            tiny_net(), PROP, adaptation=dataclasses.replace(cfg, seed=seed), centroids=centroids()
        )
        return tracker(frames, mask), state(tracker.last_adapted.embedder)

    masks_a, weights_a = run(0)
    masks_b, weights_b = run(0)
    _, weights_c = run(1)
    assert np.array_equal(masks_a, masks_b)
    assert all(torch.equal(weights_a[k], weights_b[k]) for k in weights_a)
    assert any(not torch.equal(weights_a[k], weights_c[k]) for k in weights_a)


def test_adapt_none_is_todays_tracker_bit_for_bit():
    frames, mask = clip()
    net = tiny_net()
    today = PointerSegmentTracker(net, PROP)(frames, mask)
    tracker = PointerSegmentTracker(net, PROP, adaptation=Adaptation(kind="none", steps=50), centroids=centroids())
    assert np.array_equal(tracker(frames, mask), today)
    assert tracker.last_adapted is None
    zero_steps = PointerSegmentTracker(net, PROP, adaptation=Adaptation(kind="both", steps=0))
    assert np.array_equal(zero_steps(frames, mask), today)


def test_time_limit_stops_adaptation_and_tracking_goes_on():
    frames, mask = clip()
    tracker = PointerSegmentTracker(
        tiny_net(),
        PROP,
        centroids=centroids(),
        adaptation=Adaptation(
            kind="colorize", steps=10_000, time_limit_sec=0.5, **{k: v for k, v in FAST.items() if k != "steps"}
        ),
    )
    t0 = time.perf_counter()
    masks = tracker(frames, mask)
    assert time.perf_counter() - t0 < 60  # not 10 000 steps
    assert tracker.last_adapted.stopped_by_limit and 0 < tracker.last_adapted.steps < 10_000
    assert masks.shape == frames.shape[:3] and np.array_equal(masks[0], mask)
    stopped = PointerSegmentTracker(
        tiny_net(), PROP, centroids=centroids(), adaptation=Adaptation(kind="colorize", time_limit_sec=0, **FAST)
    )
    assert np.array_equal(stopped(frames, mask), PointerSegmentTracker(tiny_net(), PROP)(frames, mask))
    assert stopped.last_adapted.steps == 0


@pytest.mark.parametrize("dy,dx", [(0, 0), (2, -1), (-2, 2), (1, 0)])
def test_first_mask_pair_matches_are_exact(dy, dx):
    gen = torch.Generator().manual_seed(0)
    h, w, s, m = 9, 11, 8, 2
    x0 = torch.rand(1, h * s - 3, w * s - 5, generator=gen)  # a frame not a whole number of cells
    labels0 = torch.rand(3, h, w, generator=gen)
    ref, tgt, ref_l, tgt_l, match = first_mask_pair(x0, labels0, dy, dx, m, s)
    hh, ww = h - 1 - 2 * m, w - 1 - 2 * m  # whole cells only (the last is partial)
    assert ref.shape == tgt.shape == (1, hh * s, ww * s) and match.shape == (hh * ww,)
    cells_ref = ref.reshape(1, hh, s, ww, s)
    cells_tgt = tgt.reshape(1, hh, s, ww, s)
    checked = 0
    for q in range(hh * ww):
        i, j = divmod(q, ww)
        if match[q] < 0:
            assert not (0 <= i + dy < hh and 0 <= j + dx < ww)
            continue
        ri, rj = divmod(int(match[q]), ww)
        assert torch.equal(cells_tgt[:, i, :, j], cells_ref[:, ri, :, rj])  # the same pixels
        assert torch.equal(tgt_l[:, i, j], ref_l[:, ri, rj])  # the same labels
        checked += 1
    assert checked == (hh - abs(dy)) * (ww - abs(dx))


def test_adaptation_values_are_checked_in_one_line():
    for bad in (
        dict(kind="colourise"),
        dict(steps=-1),
        dict(steps=2.5),
        dict(lr=0),
        dict(lr=float("nan")),
        dict(params="everything"),
        dict(clip_len=1),
        dict(radius=-2),
        dict(time_limit_sec=-1),
        dict(seed=True),
    ):
        with pytest.raises(InputError, match=r"^adapt\."):
            Adaptation(**bad)
    with pytest.raises(InputError, match="not known; choose among"):
        as_adaptation({"kind": "colorize", "stepz": 3})
    assert as_adaptation("first_mask", Adaptation(steps=7)) == Adaptation(kind="first_mask", steps=7)
    assert as_adaptation({"steps": 5}).steps == 5 and as_adaptation(None).kind == "none"


def test_what_adapts():
    net = tiny_net()
    norm = trainable(net, "norm")
    head = trainable(net, "head")
    assert 0 < len(norm) < len(list(net.parameters())) and all(p.ndim == 1 for p in norm)
    assert {id(p) for p in head} == {id(p) for p in net.head.parameters()}
    frames, mask = clip()
    before = state(net)
    adapted = adapt_embedder(
        net, Adaptation(kind="colorize", params="norm", lr=1e-2, **FAST), frames[0], None, PROP, centroids(), frames
    ).embedder
    changed = {k.rsplit(".", 1)[0] for k, v in adapted.state_dict().items() if not torch.equal(v, before[k])}
    modules = dict(adapted.named_modules())
    assert changed and all(isinstance(modules[name], torch.nn.modules.batchnorm._BatchNorm) for name in changed)
    assert all(torch.equal(adapted.state_dict()[k], before[k]) for k in before if "running" in k)


def test_colorize_refuses_a_net_fed_color_and_short_videos_skip_it():
    from vidcolor.embedders import FrameEmbedder

    rgb_net = FrameEmbedder(torch.nn.Conv2d(3, 4, 8, stride=8), input="rgb")
    frames, mask = clip()
    with pytest.raises(InputError, match="sees the colors|would see the colors"):
        adapt_embedder(rgb_net, Adaptation(kind="colorize", **FAST), frames[0], None, PROP, None, frames)
    short = adapt_embedder(tiny_net(), Adaptation(kind="colorize", **FAST), frames[0], None, PROP, None, frames[:2])
    assert short.steps == 0
    assert clip_starts(3, 4, 4) == (0, 1) and clip_starts(10, 4, 4) == (1, 3)
    assert clip_starts(13, 4, 4) == (1, 4) and clip_starts(100, 4, 4) == (88, 4)


def test_streaming_adaptation_reads_ahead_and_gives_back_every_frame():
    frames, mask = clip()
    cfg = Adaptation(kind="colorize", lr=1e-2, **FAST)
    whole = PointerSegmentTracker(tiny_net(), PROP, adaptation=cfg, centroids=centroids())(frames, mask)
    tracker = PointerSegmentTracker(tiny_net(), PROP, adaptation=cfg, centroids=centroids())
    pairs = list(tracker.stream(iter(list(frames)), mask, num_frames=len(frames)))  # read once, held ahead
    assert len(pairs) == len(frames) and all(np.array_equal(f, g) for (f, _), g in zip(pairs, frames))
    assert np.array_equal(np.stack([m for _, m in pairs]), whole)
    reread = PointerSegmentTracker(tiny_net(), PROP, adaptation=cfg, centroids=centroids())
    again = [m for _, m in reread.stream(iter(frames), mask, reread=lambda: iter(frames))]
    assert np.array_equal(np.stack(again), whole)


def test_api_adapts_a_copy_and_shows_progress(capsys):
    import vidcolor

    model = vidcolor.load("random", propagator={"input_size": [64, 64], "temperature": 0.05})
    frames, mask = clip()
    before = state(model.embedder)
    plain = model.track(frames, mask)
    adapted = model.track(frames, mask, adapt={"kind": "first_mask", "lr": 1e-2, **FAST}, progress=True)
    assert adapted.shape == plain.shape
    assert all(torch.equal(before[k], v) for k, v in model.embedder.state_dict().items())
    assert "adapting" in capsys.readouterr().err
    assert np.array_equal(model.track(frames, mask, adapt="none"), plain)
    with pytest.raises(InputError, match="adapt"):
        model.track(frames, mask, adapt=3)


def test_a_stored_adaptation_is_the_default_and_the_command_line_wins(tmp_path):
    from test_preset import compose, ship_model, tiny_checkpoint

    from vidcolor.api import Model

    src = tiny_checkpoint(tmp_path / "src.ckpt")
    shipped = tmp_path / "adapting.ckpt"
    assert (
        ship_model(src, shipped, "--preset", "cpu_track", "--adapt", "first_mask", "--adapt-overrides", "steps=7") == 0
    )
    stored = Model.from_config(compose("track", [f"ckpt={shipped}", "video=x"]), [])
    assert (stored.adaptation.kind, stored.adaptation.steps) == ("first_mask", 7)
    off = Model.from_config(compose("track", [f"ckpt={shipped}", "video=x", "adapt=none"]), ["adapt=none"])
    assert not off.adaptation.active
    keyed = ["adapt.steps=3"]
    on_top = Model.from_config(compose("track", [f"ckpt={shipped}", "video=x", *keyed]), keyed)
    assert (on_top.adaptation.kind, on_top.adaptation.steps) == ("first_mask", 3)
    plain = Model.from_config(compose("track", [f"ckpt={src}", "video=x"]), [])
    assert plain.adaptation.kind == "none"
    assert ship_model(src, tmp_path / "bad.ckpt", "--adapt", "first_mask") == 2  # needs --preset


def test_track_command_adapts_shows_progress_and_records_it(tmp_path):
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from synthetic import make_moving_texture_video

    from vidcolor.io.images import write_label_png

    (tmp_path / "videos").mkdir()
    video, _ = make_moving_texture_video(tmp_path / "videos" / "v.mp4", num_frames=8)
    mask = np.zeros((64, 64), np.uint8)
    mask[8:24, 8:24] = 1
    write_label_png(tmp_path / "videos" / "v.png", mask)
    cmd = [
        str(Path(sys.executable).with_name("vidcolor")),
        "track",
        f"video={tmp_path / 'videos'}",
        "ckpt=random",
        "+net.dim=8",
        "+net.backbone_channels=16",
        "+net.head_channels=16",
        "propagator.input_size=[64,64]",
        "adapt=both",
        "adapt.steps=2",
        "adapt.clips_per_step=1",
        "adapt.shift_cells=2",
        "adapt.clip_stride=1",
        f"out={tmp_path / 'out'}",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "adapting" in done.stderr
    settings = json.loads((tmp_path / "out" / "v" / "done.json").read_text())["settings"]
    assert settings["adapt"]["kind"] == "both" and settings["adapt"]["steps"] == 2
    again = subprocess.run(
        cmd[:-2] + ["adapt=none", f"out={tmp_path / 'out'}"], capture_output=True, text=True, env=env, timeout=300
    )
    assert again.returncode == 2 and "adapt" in again.stderr  # finished with another adaptation: one line


def test_adaptation_feeds_the_propagators_input_rule():
    """A propagator that sizes frames by their short side (propagator=dino's rule): the adaptation embeds frame 0
    on the grid its labels are on, as the tracker does."""
    frames, mask = clip()
    short = Propagator(
        temperature=0.05,
        input_short_side=48,
        input_multiple=16,
        input_interpolation="linear",
        labels_down="nearest",
        labels_up="stride",
        minmax=True,
    )
    tracker = PointerSegmentTracker(
        tiny_net(), short, adaptation=Adaptation(kind="both", lr=1e-2, **FAST), centroids=centroids()
    )
    out = tracker(frames, mask)
    assert tracker.last_adapted is not None and tracker.last_adapted.steps == 3
    assert np.array_equal(out[0], mask) and out.shape == frames.shape[:3]


def test_the_same_first_mask_adaptation_is_reused_and_equals_training_again():
    import vidcolor.adapt as adapt

    frames, mask = clip()
    cfg = Adaptation(kind="first_mask", lr=1e-2, **FAST)
    net = tiny_net()
    first = PointerSegmentTracker(net, PROP, adaptation=cfg)
    masks = first(frames, mask)
    assert not first.last_adapted.reused
    again = PointerSegmentTracker(net, PROP, adaptation=cfg)
    assert np.array_equal(again(frames, mask), masks) and again.last_adapted.reused  # no training
    adapt._LAST.clear()  # trained again
    fresh = PointerSegmentTracker(net, PROP, adaptation=cfg)
    assert np.array_equal(fresh(frames, mask), masks) and not fresh.last_adapted.reused
    other = mask.copy()
    other[30:40, 30:40] = 1  # another mask
    moved = PointerSegmentTracker(net, PROP, adaptation=cfg)
    moved(frames, other)
    assert not moved.last_adapted.reused
    with torch.no_grad():  # other weights
        next(net.parameters()).add_(1.0)
    changed = PointerSegmentTracker(net, PROP, adaptation=cfg)
    changed(frames, mask)
    assert not changed.last_adapted.reused
