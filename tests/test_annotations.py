"""Masks given on any frames (annotations): the context list keeps them, a given frame is output as given, the
single first-frame annotation is today's tracker bit for bit, the frame-by-frame tracker under every batch call,
memory bounded, the baselines with corrections, the confidence and the frames suggested to fix next."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest
import torch
from synthetic import moving_texture_frames

from vidcolor.checkpoint import random_embedder
from vidcolor.errors import InputError
from vidcolor.propagate import Propagation, Propagator, propagate_video
from vidcolor.tasks.annotations import annotation_files, as_annotations, suggest_frames, uniform_frames
from vidcolor.tasks.segments import PointerSegmentTracker, StepTracker, label_confidence

PROP = Propagator(window=2, temperature=0.05, input_size=(64, 64))


def tiny_net():
    return random_embedder(0, dim=8, backbone_channels=16, head_channels=8)


def clip(num_frames=12):
    frames, _ = moving_texture_frames(num_frames, shift_xy=(2, 1), patch=12, start_xy=(6, 6))  # T 64 64 3
    masks = []
    for t in range(num_frames):
        m = np.zeros((64, 64), np.uint8)
        m[6 + t : 18 + t, 6 + 2 * t : 18 + 2 * t] = 1
        masks.append(m)
    return frames, masks


# ---- the context list ------------------------------------------------------------------------------------------


def test_annotated_frames_stay_in_context_for_the_rest_of_the_video():
    p = Propagator(window=2)
    ann = [0, 5, 9]
    assert [p.context(t, ann) for t in range(1, 13)] == [
        [0],
        [0, 1],
        [1, 2],
        [2, 3],
        [3, 4],  # the first annotation leaves with the window (keep_first off)
        [5],
        [5, 6],
        [5, 6, 7],
        [5, 7, 8],  # the window starts again at 5; 5 stays once it has passed
        [5, 9],
        [5, 9, 10],
        [5, 9, 10, 11],
    ]
    kept = Propagator(window=2, keep_first=True)
    assert kept.context(12, ann) == [0, 5, 9, 10, 11]
    assert Propagator(window=2, dilation=3).context(12, ann) == [5, 9]
    assert Propagator(window=2, dilation=3).context(16, ann) == [5, 9, 10, 13]
    for t in range(20):  # every frame a later target's context (or causal clip) names is still kept
        later = {s for u in range(t + 1, 30) for s in p.context(u, ann) if s <= t}
        assert later <= p.plan(t, 30, ann).keep
        assert len(p.plan(t, 30, ann).keep) <= 4 + len(ann)  # window (causal clip) + annotations
    # frames before the first annotation have no labels: never context
    assert [p.context(t, [4]) for t in (2, 4, 5, 6, 7)] == [[], [], [4], [4, 5], [5, 6]]
    # radius exemption (radius_first=False): the leading kept frames
    crw = Propagator(window=2, keep_first=True, radius=2, radius_first=False)
    assert crw.plan(12, annotated=ann).num_global == 3 and crw.plan(12).num_global == 1


def test_one_annotation_on_frame_zero_is_the_papers_plan():
    for p in (
        Propagator(window=3),
        Propagator(window=2, keep_first=True),
        Propagator(window=3, dilation=4),
        Propagator(window=4, keep_first=True, radius=3, radius_first=False),
    ):
        for t in range(30):
            assert p.plan(t, 30) == p.plan(t, 30, [0])
    assert Propagator(window=3).plan(5, annotated=[0]).context == [2, 3, 4]


def test_pad_first_pads_the_window_with_the_latest_annotation():
    """CRW's pad_first with corrections: always N window frames, clipped at (copies of) the latest annotation,
    after the kept ones; with frame 0 alone it is CRW's test.py context."""
    crw = Propagator(window=3, keep_first=True, pad_first=True, radius=2, radius_first=False)
    assert [crw.context(t) for t in (1, 2, 5)] == [[0, 0, 0, 0], [0, 0, 0, 1], [0, 2, 3, 4]]
    assert [crw.plan(t).num_global for t in (1, 2, 5)] == [1, 1, 1]
    ann = [0, 5]
    assert [crw.context(t, ann) for t in (5, 6, 7, 9)] == [
        [0, 2, 3, 4],
        [0, 5, 5, 5, 5],
        [0, 5, 5, 5, 6],
        [0, 5, 6, 7, 8],
    ]
    assert crw.plan(7, annotated=ann).num_global == 2  # 0 and 5 (the memory) once each
    plain = Propagator(window=2, pad_first=True)
    assert [plain.context(t, [4]) for t in (3, 5, 6, 7)] == [[], [4, 4], [4, 5], [5, 6]]
    for t in range(20):
        later = {s for u in range(t + 1, 30) for s in crw.context(u, ann) if s <= t}
        assert later <= crw.plan(t, 30, ann).keep


def test_dino_rules_run_through_the_step_tracker_with_corrections():
    """The protocol options (input short side, nearest labels down, stride up + min-max) are the rules of every
    step: annotated frames are output as given, the batch call is the steps."""
    frames, masks = clip()
    dino = Propagator(
        window=2,
        temperature=0.1,
        keep_first=True,
        topk=5,
        topk_ties=True,
        radius=3,
        normalize=True,
        input_short_side=48,
        input_multiple=16,
        input_interpolation="linear",
        labels_down="nearest",
        labels_up="stride",
        minmax=True,
    )
    tracker = PointerSegmentTracker(tiny_net(), dino)
    given = {0: masks[0], 6: masks[6]}
    out = tracker(frames, given)
    assert np.array_equal(out[0], masks[0]) and np.array_equal(out[6], masks[6])
    step = tracker.tracker(num_frames=len(frames))
    assert np.array_equal(np.stack([step.step(f, given.get(t)) for t, f in enumerate(frames)]), out)


# ---- the tracker with state --------------------------------------------------------------------------------------


def test_a_given_frame_is_output_exactly_and_a_new_object_may_start_there():
    frames, masks = clip()
    later = masks[6].copy()
    later[40:50, 40:50] = 2  # object 2 starts on frame 6
    out = PointerSegmentTracker(tiny_net(), PROP)(frames, {0: masks[0], 6: later})
    assert np.array_equal(out[0], masks[0]) and np.array_equal(out[6], later)
    assert out.dtype == np.uint8 and out.shape == frames.shape[:3]
    assert (out[:6] != 2).all()  # no mass before it was given
    step = StepTracker(tiny_net(), PROP)  # frame by frame: the same masks
    stepped = [step.step(f, {0: masks[0], 6: later}.get(t)) for t, f in enumerate(frames)]
    assert np.array_equal(np.stack(stepped), out)
    assert step.annotated == [0, 6] and step.confidence[0] == step.confidence[6] == 1.0
    assert all(0 <= c <= 1 for c in step.confidence)


class SceneEmbedder:
    """2D stand-in: frame t (its gray input the constant t) shows a scene moving one cell right per frame
    (wrapping): the embedding at (y, x) is the one-hot of the scene point there, so propagation is an exact shift."""

    stride = 8

    def __init__(self, T, h, w):
        yy, xx = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
        self.feats = torch.stack(
            [torch.nn.functional.one_hot(yy * w + (xx - t) % w, h * w).permute(2, 0, 1).float() * 30 for t in range(T)]
        )  # T D h w

    def embed_frames(self, gray):  # N 1 H W -> N D h w
        return self.feats[gray.flatten(1)[:, 0].round().long()]


def test_a_correction_is_tracked_from_its_frame_on_with_its_new_object():
    T, h, w = 8, 4, 10
    gray = torch.arange(T, dtype=torch.float32).reshape(T, 1, 1, 1).expand(T, 1, h * 8, w * 8)
    first = torch.zeros(h, w, dtype=torch.long)
    first[0, 0] = 1
    fix = torch.roll(first, 3, dims=1)  # frame 3: object 1 where it is...
    fix[2, 5] = 2  # ...and a new object 2
    onehot = [torch.nn.functional.one_hot(m, k).permute(2, 0, 1).float() for m, k in ((first, 2), (fix, 3))]
    state = Propagation(SceneEmbedder(T, h, w), Propagator(window=2))
    out = [state.step(gray[t], {0: onehot[0], 3: onehot[1]}.get(t)) for t in range(T)]
    assert [o.shape[0] for o in out] == [2, 2, 2, 3, 3, 3, 3, 3]
    for t in range(3, T):
        assert torch.equal(out[t].argmax(0), torch.roll(fix, t - 3, dims=1)), t


def test_frames_before_the_first_annotation_are_background():
    frames, masks = clip()
    out = PointerSegmentTracker(tiny_net(), PROP)(frames, {3: masks[3]})
    assert not out[:3].any() and np.array_equal(out[3], masks[3])
    step = StepTracker(tiny_net(), PROP)
    [step.step(f, masks[3] if t == 3 else None) for t, f in enumerate(frames[:5])]
    assert np.isnan(step.confidence[:3]).all() and step.confidence[3] == 1.0


def test_a_mapping_of_frame_zero_is_the_first_mask_bit_for_bit_and_the_steps_are_the_batch_call():
    frames, masks = clip()
    for prop in (PROP, Propagator(window=3, keep_first=True, embed_mode="causal", radius=2, input_size=(64, 64))):
        tracker = PointerSegmentTracker(tiny_net(), prop)
        want = tracker(frames, masks[0])
        assert np.array_equal(tracker(frames, {0: masks[0]}), want)
        step = tracker.tracker(num_frames=len(frames))
        assert np.array_equal(
            np.stack([step.step(f, masks[0] if t == 0 else None) for t, f in enumerate(frames)]), want
        )


def test_corrections_hold_memory_bounded_and_stream_as_stacked():
    """Only the window and the annotated frames are held; a stream gives the stacked labels."""
    net = random_embedder(0, dim=8, backbone_channels=8, head_channels=8)
    gray = torch.rand(20, 1, 32, 32) * 2 - 1  # T 1 H W
    given = {0: torch.rand(2, 4, 4), 7: torch.rand(3, 4, 4), 13: torch.rand(3, 4, 4)}  # K h w, a new channel at 7
    prop = Propagator(window=2)
    state, alive = Propagation(net, prop), []
    for t in range(len(gray)):
        frame = gray[t].clone()
        alive.append(weakref.ref(frame))
        out = state.step(frame, given.get(t))
        if t in given:
            assert torch.equal(out[: given[t].shape[0]], given[t]) and out.shape[0] == 3 if t else True
        assert out.shape[0] == (2 if t < 7 else 3)
        gc.collect()
        held = sum(r() is not None for r in alive)
        assert held <= 4 + len([s for s in given if s <= t]), (t, held)
        assert len(state.labels) <= 4 + len(given)  # the kept frames (causal clip) + given
    assert set(state.labels) >= {7, 13}  # corrections kept to the end
    stacked = list(propagate_video(net, gray, given[0], prop))
    streamed = list(propagate_video(net, iter(gray), given[0], prop, num_frames=20))
    assert all(torch.equal(a, b) for a, b in zip(stacked, streamed))


def test_bad_annotations_are_one_line():
    frames, masks = clip(4)
    tracker = PointerSegmentTracker(tiny_net(), PROP)
    step = StepTracker(tiny_net(), PROP)
    step.step(frames[0], masks[0])
    for call, message in [
        (lambda: tracker(frames, {9: masks[0]}), "frame 9"),
        (lambda: tracker(frames, {-1: masks[0]}), "frame index"),
        (lambda: tracker(frames, {}), "no frame"),
        (lambda: tracker(frames, {0: masks[0][:10]}), "sizes must match"),
        (lambda: step.step(frames[1][:10]), "as the first"),
        (lambda: step.step(frames[1], masks[1][:10]), "sizes must match"),
    ]:
        with pytest.raises(InputError, match=message) as err:
            call()
        assert "\n" not in str(err.value)


# ---- baselines with the same frames --------------------------------------------------------------------------------


def test_identity_copies_the_nearest_earlier_annotation_and_flow_restarts_there():
    from vidcolor.baselines.flow import FlowSegmentTracker
    from vidcolor.baselines.identity import IdentitySegmentTracker

    frames, masks = clip(8)
    given = {2: masks[2], 5: masks[5]}
    ident = IdentitySegmentTracker()(frames, given)
    assert not ident[:2].any() and all(np.array_equal(ident[t], masks[2]) for t in (2, 3, 4))
    assert all(np.array_equal(ident[t], masks[5]) for t in (5, 6, 7))
    assert np.array_equal(IdentitySegmentTracker()(frames, masks[0]), IdentitySegmentTracker()(frames, {0: masks[0]}))
    flow = FlowSegmentTracker()
    out = flow(frames, given)
    assert not out[:2].any() and np.array_equal(out[2], masks[2]) and np.array_equal(out[5], masks[5])
    assert np.array_equal(out[6:], flow(frames[5:], masks[5])[1:])  # the warping restarted at frame 5
    assert np.array_equal(flow(frames, masks[0]), flow(frames, {0: masks[0]}))


# ---- confidence and the frames to fix next -------------------------------------------------------------------------


def test_label_confidence_known_values():
    sure = torch.zeros(2, 4, 4)
    sure[0], sure[1, :2] = 1, 1
    sure[0, :2] = 0  # 8 object cells, all sure
    assert label_confidence(sure) == 1.0 and label_confidence(sure, torch.tensor([8.0])) == 1.0
    half = sure.clone()
    half[:, 0] = 0.5  # 4 cells 50/50 of 8 object cells + 2
    assert label_confidence(half) == pytest.approx(1 - 2.0 / 6.0)
    assert label_confidence(sure, torch.tensor([16.0])) == pytest.approx(0.5)  # half its mass lost
    assert label_confidence(sure, torch.tensor([4.0])) == pytest.approx(0.5)  # twice its mass
    assert label_confidence(sure, torch.tensor([0.0])) == 1.0  # absent there: not counted
    gone = torch.zeros(2, 4, 4)
    gone[0] = 1
    assert label_confidence(gone) == 0.0 and label_confidence(torch.ones(1, 4, 4)) == 1.0


def test_suggest_frames_weighs_doubt_by_the_drift_it_cuts_and_the_frames_it_fixes():
    flat = np.full(21, 0.8)  # no signal: halve the segment
    assert suggest_frames(flat, 1) == [10] and suggest_frames(flat, 1, annotated=[0, 10]) == [15]
    sudden = np.full(21, 0.9)
    sudden[14:] = 0.2  # a failure at 14: annotate there
    assert suggest_frames(sudden, 1) == [14]
    two = suggest_frames(flat, 3)
    assert two == [10, 15, 5]  # one at a time, each a new boundary
    with_nan = flat.copy()
    with_nan[10] = np.nan  # a frame not to suggest
    assert 10 not in suggest_frames(with_nan, 3, annotated=[0, 4])
    assert 4 not in suggest_frames(with_nan, 3, annotated=[0, 4])
    assert suggest_frames(np.ones(5), 1) == [1] and suggest_frames([1.0], 1) == []
    assert uniform_frames(50, 3) == [0, 17, 33] and uniform_frames(10, 1) == [0]


def test_annotation_files_and_forms(tmp_path):
    from vidcolor.io.images import write_label_png

    m = np.zeros((8, 8), np.uint8)
    m[2:4, 2:4] = 1
    write_label_png(tmp_path / "00000.png", m)
    write_label_png(tmp_path / "7.png", m)
    (tmp_path / "notes.png").write_bytes(b"")
    assert list(annotation_files(tmp_path)) == [0, 7]
    write_label_png(tmp_path / "007.png", m)
    with pytest.raises(InputError, match="twice"):
        annotation_files(tmp_path)
    assert list(as_annotations(m)) == [0] and list(as_annotations({4: m, 1: m})) == [1, 4]


# ---- the track command and the API with annotations ------------------------------------------------------------------


def test_track_command_takes_annotations_dir_as_the_api_and_writes_confidence(tmp_path, monkeypatch):
    from synthetic import make_moving_texture_video

    import vidcolor
    from vidcolor import presets
    from vidcolor.cli.track import run
    from vidcolor.config import compose
    from vidcolor.io.images import read_label_png, write_label_png
    from vidcolor.io.video import iter_video
    from vidcolor.tasks.videos import open_video

    preset = ["propagator.input_size=[64,64]", "propagator.temperature=0.05"]
    monkeypatch.setattr(presets, "command_line_overrides", lambda cfg=None: list(preset))
    video, _ = make_moving_texture_video(
        tmp_path / "clip.mp4", num_frames=10, shift_xy=(2, 1), patch=12, start_xy=(6, 6)
    )
    _, masks = clip(10)
    later = masks[6].copy()
    later[40:56, 40:56] = 2  # a new object on frame 6
    (tmp_path / "ann").mkdir()
    write_label_png(tmp_path / "ann" / "00000.png", masks[0])
    write_label_png(tmp_path / "ann" / "6.png", later)
    net = ["ckpt=random", "+net.dim=8", "+net.backbone_channels=16", "+net.head_channels=16", "device=cpu"]
    cfg = compose(
        "track",
        overrides=[f"video={video}", f"annotations={tmp_path / 'ann'}", *net, *preset, f"out={tmp_path / 'out'}"],
    )
    run(cfg)
    out = np.stack([read_label_png(p) for p in sorted((tmp_path / "out" / "masks").glob("*.png"))])
    assert np.array_equal(out[0], masks[0]) and np.array_equal(out[6], later)
    rows = (tmp_path / "out" / "confidence.csv").read_text().splitlines()
    assert rows[0] == "frame,confidence,given,suggested" and len(rows) == 11
    assert [r.split(",")[2] for r in rows[1:]] == ["1", "0", "0", "0", "0", "0", "1", "0", "0", "0"]
    assert (tmp_path / "out" / "confidence.png").is_file()
    model = vidcolor.load(
        "random",
        embedder={"net": {"dim": 8, "backbone_channels": 16, "head_channels": 16}},
        propagator={"input_size": [64, 64], "temperature": 0.05},
        device="cpu",
    )
    api, confidence = model.track(video, {0: masks[0], 6: tmp_path / "ann" / "6.png"}, return_confidence=True)
    assert np.array_equal(api, out) and confidence.shape == (10,) and confidence[6] == 1.0
    assert np.array_equal(model.track(video, tmp_path / "ann"), out)  # a folder of masks as well
    frames = np.stack(list(iter_video(video, 30.0, None)))
    assert np.array_equal(model.track(frames, tmp_path / "ann"), out)  # with the frames in memory
    assert np.array_equal(model.track(video, {0: masks[0]}), model.track(video, masks[0]))
    step = model.tracker()
    stepped = [step.step(f, {0: masks[0], 6: later}.get(t)) for t, f in enumerate(iter_video(video, 30.0, None))]
    assert np.array_equal(np.stack(stepped), out)
    assert len(step.suggest_frames(2)) == 2 and vidcolor.suggest_frames(confidence, 1, [0, 6])[0] not in (0, 6)
    for call, message in [
        (lambda: open_video(video, tmp_path / "ann" / "00000.png", annotations=tmp_path / "ann"), "twice"),
        (lambda: open_video(video, None, annotations={12: masks[0]}), "frame 12"),
        (lambda: open_video(video, None, annotations={0: np.zeros_like(masks[0])}), "no object"),
        (lambda: open_video(video, None, annotations=tmp_path / "nothere"), "not found"),
    ]:
        with pytest.raises(InputError, match=message):
            call()
    assert list(open_video(video, None, annotations={0: masks[0], 3: np.zeros_like(masks[0])}).annotations) == [0, 3]


def test_points_given_on_later_frames_are_output_as_given_and_named_ones_may_be_left_out(tmp_path):
    import json as jsonlib

    from synthetic import make_moving_texture_video

    import vidcolor
    from vidcolor.cli.track_points import run
    from vidcolor.config import compose
    from vidcolor.tasks.keypoints import PointerKeypointTracker

    frames, _ = clip(8)
    tracker = PointerKeypointTracker(tiny_net(), PROP)
    xy0 = np.array([[10.0, 10.0], [40.0, 40.0]])
    plain = tracker.track(frames, xy0)
    same = tracker.track(frames, xy0, None, {})
    assert np.array_equal(plain.xy, same.xy, equal_nan=True) and np.array_equal(plain.score, same.score)
    later = tracker.track(frames, xy0, None, {5: (np.array([[20.0, 14.0], [41.0, 40.0]]), np.array([True, False]))})
    assert np.array_equal(later.xy[:5], plain.xy[:5], equal_nan=True)  # before it: unchanged
    assert np.allclose(later.xy[5, 0], [20.0, 14.0]) and np.isnan(later.xy[5:, 1]).all()
    assert later.visible[:5].all() and not later.visible[5:, 1].any()
    with pytest.raises(InputError, match="frame 9"):
        tracker.track(frames, xy0, None, {9: (xy0, np.ones(2, bool))})
    model = vidcolor.load(
        "random",
        embedder={"net": {"dim": 8, "backbone_channels": 16, "head_channels": 16}},
        propagator={"input_size": [64, 64], "temperature": 0.05},
        device="cpu",
    )
    tracks = model.track_points(frames, {"a": [10, 10], "b": [40, 40]}, annotations={5: {"a": [20, 14]}})
    assert np.allclose(tracks.xy[5, 0], [20, 14]) and not tracks.visible[5:, 1].any()
    with pytest.raises(InputError, match="not among"):
        model.track_points(frames, {"a": [10, 10]}, annotations={5: {"c": [20, 14]}})
    video, _ = make_moving_texture_video(
        tmp_path / "clip.mp4", num_frames=8, shift_xy=(2, 1), patch=12, start_xy=(6, 6)
    )
    (tmp_path / "first.json").write_text(jsonlib.dumps({"a": [10, 10], "b": [40, 40]}))
    (tmp_path / "ann").mkdir()
    (tmp_path / "ann" / "00005.csv").write_text("name,x,y\na,20,14\n")
    net = [
        "ckpt=random",
        "+net.dim=8",
        "+net.backbone_channels=16",
        "+net.head_channels=16",
        "device=cpu",
        "propagator.input_size=[64,64]",
    ]
    cfg = compose(
        "track_points",
        overrides=[
            f"video={video}",
            f"points={tmp_path / 'first.json'}",
            f"annotations={tmp_path / 'ann'}",
            *net,
            f"out={tmp_path / 'out'}",
        ],
    )
    xy = run(cfg, [])
    assert np.allclose(xy[5, 0], [20, 14]) and np.isnan(xy[5:, 1]).all()


# ---- backward propagation from later annotations ------------------------------------------------------------------


class GrayScene(SceneEmbedder):
    """`SceneEmbedder` for RGB frames: frame t is a flat gray of its own level, which names t."""

    def __init__(self, frames, h, w):
        from vidcolor.data.color import gray_input

        super().__init__(len(frames), h, w)
        self.levels = torch.as_tensor(gray_input(frames)[:, 0, 0, 0])  # T

    def embed_frames(self, gray):  # N 1 H W -> N D h w
        return self.feats[(gray[:, 0, 0, 0, None] - self.levels).abs().argmin(1)]


def scene_clip(T=7, h=4, w=10):
    frames = np.stack([np.full((h * 8, w * 8, 3), 20 + 25 * t, np.uint8) for t in range(T)])  # T H W 3
    return frames, GrayScene(frames, h, w)


def cell_mask(h, w, cells):
    """uint8 ``8h 8w``: object 1 on the given grid cells (y, x)."""
    m = np.zeros((h * 8, w * 8), np.uint8)
    for y, x in cells:
        m[8 * y : 8 * y + 8, 8 * x : 8 * x + 8] = 1
    return m


def test_backward_merge_by_distance_has_the_known_answer_on_a_moving_scene():
    """The scene moves one cell right per frame, so forward from frame 0 the object sits at x = t, and backward
    from a correction on frame 6 that puts it at x = 8 it sits at x = 2 + t. Merged by distance, the nearer
    annotation wins: frames 1-2 show the forward cell, 4-5 the backward one; without `backward` only the forward."""
    T, h, w = 7, 4, 10
    frames, net = scene_clip(T, h, w)
    given = {0: cell_mask(h, w, [(1, 0)]), 6: cell_mask(h, w, [(1, 8)])}
    fwd = PointerSegmentTracker(net, Propagator(window=2))(frames, given)
    both = PointerSegmentTracker(net, Propagator(window=2, backward="distance"))(frames, given)
    centre = lambda x: (8 + 4, 8 * x + 4)  # noqa: E731 (pixel of cell (1, x))
    for t in range(1, 6):
        assert fwd[t][centre(t)] == 1 and fwd[t].sum() > 0 and fwd[t][centre(2 + t)] == 0, t
    for t in (1, 2):
        assert both[t][centre(t)] == 1 and both[t][centre(2 + t)] == 0, t
    for t in (4, 5):
        assert both[t][centre(2 + t)] == 1 and both[t][centre(t)] == 0, t
    for t in (0, 6):
        assert np.array_equal(both[t], given[t])
    # frames before the first annotation: background forward only, the backward labels with it
    late = {3: cell_mask(h, w, [(1, 5)])}
    assert not PointerSegmentTracker(net, Propagator(window=2))(frames, late)[:3].any()
    back = PointerSegmentTracker(net, Propagator(window=2, backward="confidence"))(frames, late)
    for t in range(3):
        assert back[t][centre(2 + t)] == 1 and back[t].sum() == fwd[1].sum(), t  # one cell's blob, as forward
    # after the last annotation: forward only, as without the option
    assert np.array_equal(
        PointerSegmentTracker(net, Propagator(window=2, backward="distance"))(frames, late)[3:],
        PointerSegmentTracker(net, Propagator(window=2))(frames, late)[3:],
    )


def test_merge_directions_weights_known_values():
    from vidcolor.tasks.segments import merge_directions

    f = torch.tensor([[[1.0]], [[0.0]]])  # 2 1 1: background
    b = torch.tensor([[[0.0]], [[0.0]], [[1.0]]])  # 3 1 1: object 2, new at b
    m, c = merge_directions(f, b, t=3, a=1, b=5, c_forward=0.9, c_backward=0.3, rule="distance")
    assert torch.allclose(m[:, 0, 0], torch.tensor([0.5, 0.0, 0.5])) and c == pytest.approx(0.6)
    m, c = merge_directions(f, b, t=3, a=1, b=5, c_forward=0.9, c_backward=0.3, rule="confidence")
    assert torch.allclose(m[:, 0, 0], torch.tensor([0.75, 0.0, 0.25])) and c == pytest.approx(0.75)
    m, c = merge_directions(f, b, t=4, a=1, b=5, c_forward=0.0, c_backward=0.0, rule="confidence")
    assert torch.allclose(m[:, 0, 0], torch.tensor([0.25, 0.0, 0.75]))  # both 0: by distance
    m, c = merge_directions(None, b, t=2, a=None, b=5, c_forward=0.0, c_backward=0.3, rule="distance")
    assert m is b and c == 0.3
    with pytest.raises(InputError, match="backward must be one of"):
        Propagator(backward="both")
