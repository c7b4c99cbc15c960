"""The public API (vidcolor.api): the same masks, points and colors as the commands bit for bit, every input form,
one-line errors, a light `import vidcolor`, and the shipped model's message when it is absent."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vidcolor
from vidcolor.errors import CheckpointError, InputError
from vidcolor.io.images import read_label_png, write_label_png

VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))
FRAMES = 5  # frames of davis-mini `dog` tracked: enough for every propagation step of the shipped preset


def run_cli(*args) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "2", "MKL_NUM_THREADS": "2"}
    done = subprocess.run([VIDCOLOR, *map(str, args)], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


@pytest.fixture(scope="module")
def model():
    # the shipped model's own tracker: its stored adaptation (about 80 s a video) is tested in test_adapt.py and by
    # test_the_shipped_model_adapts_by_default; the commands below get adapt=none likewise
    return vidcolor.load(device="cpu", adapt="none")


def test_the_shipped_model_adapts_by_default():
    stored = vidcolor.load(device="cpu").adaptation
    assert (stored.kind, stored.steps, stored.lr, stored.params) == ("first_mask", 200, 1e-4, "all")
    assert not vidcolor.load(device="cpu", adapt="none").adaptation.active


@pytest.fixture(scope="module")
def dog(davis_root):
    return davis_root / "JPEGImages" / "480p" / "dog", davis_root / "Annotations" / "480p" / "dog" / "00000.png"


def test_import_is_light():
    code = "import sys, vidcolor; print(sorted(m for m in ('torch', 'hydra', 'lightning') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert {"load", "Model", "PointTracks", "InputError"} <= set(dir(vidcolor))
    with pytest.raises(AttributeError):
        vidcolor.no_such_name  # noqa: B018


@pytest.mark.shared_data
@pytest.mark.parametrize("preset", [None, "crw"])
def test_track_equals_the_track_command_bit_for_bit(tmp_path, model, dog, preset):
    video, mask = dog
    extra = [f"propagator={preset}"] if preset else []
    frames = 3 if preset else FRAMES  # crw embeds 480p as read: slower
    run_cli(
        "track",
        f"video={video}",
        f"mask={mask}",
        f"out={tmp_path}",
        f"max_frames={frames}",
        "device=cpu",
        "adapt=none",
        *extra,
    )
    expected = np.stack([read_label_png(p) for p in sorted((tmp_path / "masks").glob("*.png"))])  # T H W
    masks = model.track(video, mask, max_frames=frames, propagator=preset)
    assert masks.dtype == np.uint8 and masks.shape == expected.shape
    np.testing.assert_array_equal(masks, expected)
    if preset is None:  # the same masks from the parts by hand (checkpoint, Propagator, PointerSegmentTracker)
        from vidcolor.checkpoint import load_checkpoint
        from vidcolor.io.video import read_video
        from vidcolor.propagate import Propagator
        from vidcolor.resources import shipped_model
        from vidcolor.tasks.segments import PointerSegmentTracker

        embedder = load_checkpoint(shipped_model()).net
        tracker = PointerSegmentTracker(embedder, Propagator(temperature=0.05, input_size=(256, 256)))
        first = read_label_png(mask)
        np.testing.assert_array_equal(tracker(read_video(video)[0][:frames], first), expected)


@pytest.mark.shared_data
def test_every_video_and_mask_form_gives_the_same_masks(tmp_path, model, dog):
    from vidcolor.io.video import read_video

    video, mask = dog
    frames = read_video(video)[0][:3]  # T H W 3
    first = read_label_png(mask)
    reference = model.track(video, mask, max_frames=3)
    np.testing.assert_array_equal(model.track(frames, first), reference)  # arrays
    np.testing.assert_array_equal(model.track(iter(list(frames)), first.astype(np.int64)), reference)  # iterator
    streamed = model.stream(frames, mask)
    assert not isinstance(streamed, np.ndarray)
    np.testing.assert_array_equal(np.stack(list(streamed)), reference)  # one mask at a time
    out = model.track_to(video, first, tmp_path / "out", max_frames=3)  # the command's outputs
    written = np.stack([read_label_png(p) for p in sorted((out / "masks").glob("*.png"))])
    np.testing.assert_array_equal(written, reference)
    assert (out / "overlay.mp4").is_file() and (out / "strip.png").is_file()
    # a mapping of fields changes the model's preset, as propagator.KEY=VALUE does on the command line
    assert model.resolve_propagator({"temperature": 0.1}).temperature == 0.1
    assert model.resolve_propagator({"temperature": 0.1}).input_size == model.propagator.input_size


@pytest.mark.shared_data
def test_track_points_equals_the_track_points_command(tmp_path, model, dog):
    video, _ = dog
    points = tmp_path / "points.json"
    points.write_text(json.dumps([{"name": "head", "x": 330.0, "y": 150.5}, {"name": "tail", "x": 560, "y": 260}]))
    run_cli(
        "track-points",
        f"video={video}",
        f"points={points}",
        f"out={tmp_path / 'cli'}",
        f"max_frames={FRAMES}",
        "device=cpu",
        "adapt=none",
    )
    written = json.loads((tmp_path / "cli" / "points.json").read_text())
    tracks = model.track_points(video, points, max_frames=FRAMES)
    assert tracks.names == ["head", "tail"] and tracks.xy.shape == (FRAMES, 2, 2)
    for t, frame in enumerate(written["frames"]):
        np.testing.assert_array_equal(
            np.round(tracks.xy[t, :, 0].astype(np.float64), 4), np.array(frame["x"], dtype=np.float64)
        )  # null: NaN
        np.testing.assert_array_equal(
            np.round(tracks.xy[t, :, 1].astype(np.float64), 4), np.array(frame["y"], dtype=np.float64)
        )
        assert tracks.visible[t].tolist() == frame["visible"]
    same = model.track_points(video, {"head": (330.0, 150.5), "tail": (560, 260)}, max_frames=FRAMES)
    np.testing.assert_array_equal(same.xy, tracks.xy)
    unnamed = model.track_points(video, [[330.0, 150.5], [560, 260]], max_frames=FRAMES)
    assert unnamed.names == ["0", "1"]
    np.testing.assert_array_equal(unnamed.xy, tracks.xy)


@pytest.mark.shared_data
def test_colorize_and_embed_equal_the_library_path_of_the_commands(model, dog):
    from vidcolor.inference import embed_video, embedder_input
    from vidcolor.io.video import read_video_limited
    from vidcolor.tasks.colors import Colorizer

    video, _ = dog
    frames, _ = read_video_limited(video, 30, 4, 160)  # T H W 3, small
    colors = model.colorize(frames, [0])
    expected = Colorizer(model.embedder, model.propagator, model.centroids)(frames, {0: frames[0]})
    assert colors.dtype == np.uint8 and colors.shape == frames.shape
    np.testing.assert_array_equal(colors, expected)
    feats = model.embed(frames)
    assert tuple(feats.shape) == (4, 64, (frames.shape[1] + 7) // 8, (frames.shape[2] + 7) // 8)
    np.testing.assert_array_equal(
        feats.numpy(), embed_video(model.embedder, embedder_input(model.embedder, frames)[0]).numpy()
    )


def test_random_model_tracks_a_synthetic_video_and_bad_input_is_one_line(tmp_path):
    model = vidcolor.load(
        "random",
        embedder={"net": {"dim": 8, "backbone_channels": 16, "head_channels": 16}},
        propagator={"input_size": [64, 64]},
        device="cpu",
    )
    assert model.centroids is None and model.propagator.input_size == (64, 64)
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (3, 40, 48, 3), dtype=np.uint8)  # T H W 3
    first = np.zeros((40, 48), np.uint8)
    first[10:20, 10:20], first[0, 0] = 1, 255  # an object and a void pixel
    masks = model.track(frames, first)
    assert masks.shape == (3, 40, 48) and masks[0, 0, 0] == 0 and set(np.unique(masks)) <= {0, 1}
    write_label_png(tmp_path / "first.png", first)
    np.testing.assert_array_equal(model.track(frames, tmp_path / "first.png"), masks)
    assert model.colorize(frames, [0], num_colors=4).shape == frames.shape  # bins fitted on frame 0
    bad = [
        (lambda: model.track(frames, first[:20]), "sizes|is 48x20"),
        (lambda: model.track(frames, np.zeros_like(first)), "no object"),
        (lambda: model.track(frames[..., 0], first), "uint8 T H W 3"),
        (lambda: model.track(iter([]), first), "no frames"),
        (lambda: model.track(frames, first, propagator={"temprature": 0.1}), "not known"),
        (lambda: model.track(frames, first, propagator="no_such_preset"), "no_such_preset"),
        (lambda: model.track_points(frames, [[100, 5]]), "outside"),
        (lambda: model.track_points(frames, [1, 2, 3]), "J 2"),
        (lambda: model.colorize(frames, [5]), "0..2"),
        (lambda: model.track(tmp_path / "missing.mp4", first), "does not exist"),
    ]
    for call, message in bad:
        with pytest.raises(InputError, match=message) as err:
            call()
        assert "\n" not in str(err.value)
    with pytest.raises(CheckpointError, match="checkpoint not found"):
        vidcolor.load(tmp_path / "missing.ckpt")


def test_a_missing_shipped_model_names_every_place_looked(tmp_path, monkeypatch):
    from vidcolor import checkpoint, resources

    monkeypatch.setattr(resources, "PACKAGE_DIR", tmp_path / "site-packages" / "vidcolor")
    monkeypatch.setattr(resources, "CHECKOUT_ROOT", tmp_path / "checkout")
    monkeypatch.delenv(resources.MODEL_ENV, raising=False)
    places = resources.model_locations()
    assert resources.shipped_model() == str(places[-1])
    with pytest.raises(CheckpointError, match="the shipped model is not installed") as err:
        checkpoint.read_checkpoint(resources.shipped_model())
    assert all(str(p) in str(err.value) for p in places) and "\n" not in str(err.value)
    monkeypatch.setenv(resources.MODEL_ENV, str(tmp_path / "mine.ckpt"))
    (tmp_path / "mine.ckpt").write_bytes(b"")
    assert resources.shipped_model(required=True) == str(tmp_path / "mine.ckpt")
