"""The console commands end to end on tiny fixtures made in tmp_path: `track`, `eval` (one run and a multirun sweep),
`fit-colors` and the dispatcher. Input errors must come out as ONE stderr line naming the file, exit status 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from synthetic import make_corrupt_video, make_kinetics_root, make_moving_texture_video, moving_texture_frames

from vidcolor.io.images import read_label_png, read_rgb, write_label_png, write_rgb

VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))
TINY_NET = ["+net.dim=8", "+net.backbone_channels=16", "+net.head_channels=16"]  # a small random net
PATCH, SHIFT, START = 16, (2, 1), (8, 8)  # the moving texture patch


def vidcolor(*args, cwd=None) -> subprocess.CompletedProcess:
    """Run the console script; single-threaded torch so that parallel engineers' CPUs are spared."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.run([VIDCOLOR, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


def patch_mask(t: int, size_hw=(64, 64)) -> np.ndarray:
    """``uint8 H W``: id 1 on the moving patch of frame t, 0 elsewhere."""
    m = np.zeros(size_hw, np.uint8)
    x, y = START[0] + t * SHIFT[0], START[1] + t * SHIFT[1]
    m[y : y + PATCH, x : x + PATCH] = 1
    return m


@pytest.fixture
def video_and_mask(tmp_path):
    video, _ = make_moving_texture_video(
        tmp_path / "clip.mp4", num_frames=6, shift_xy=SHIFT, patch=PATCH, start_xy=START
    )
    mask = tmp_path / "first.png"
    write_label_png(mask, patch_mask(0))
    return video, mask


# ---------------------------------------------------------------------------------------------------------------
# track
# ---------------------------------------------------------------------------------------------------------------


def compose_track(overrides):
    from vidcolor.config import compose

    return compose("track", overrides=overrides, return_hydra_config=True)  # the overrides as a command line's


def check_track_outputs(out: Path, num_frames: int) -> np.ndarray:
    """The three outputs exist and are readable; returns the masks ``uint8 T H W``."""
    from PIL import Image

    from vidcolor.io.video import read_video

    names = sorted((out / "masks").glob("*.png"))
    assert [p.name for p in names] == [f"{i:05d}.png" for i in range(num_frames)]
    with Image.open(names[0]) as im:
        assert im.mode == "P"  # palette PNGs, DAVIS style
    overlay, _ = read_video(out / "overlay.mp4")
    assert overlay.shape == (num_frames, 64, 64, 3)
    assert read_rgb(out / "strip.png").shape[0] >= 64
    return np.stack([read_label_png(p) for p in names])


def test_track_identity_repeats_first_mask(tmp_path, video_and_mask):
    from vidcolor.cli.track import run

    video, mask = video_and_mask
    out = tmp_path / "out"
    run(compose_track([f"video={video}", f"mask={mask}", "method=identity", f"out={out}"]))
    masks = check_track_outputs(out, 6)
    assert (masks == patch_mask(0)[None]).all()


def test_track_random_net_writes_outputs(tmp_path, video_and_mask):
    from vidcolor.cli.track import run

    video, mask = video_and_mask
    out = tmp_path / "out"
    run(
        compose_track(
            [f"video={video}", f"mask={mask}", "ckpt=random", *TINY_NET, "device=cpu", "max_frames=4", f"out={out}"]
        )
    )
    masks = check_track_outputs(out, 4)
    assert set(np.unique(masks)) <= {0, 1}
    assert (masks[0] == patch_mask(0)).all()  # frame 0 is the given mask


def test_track_reads_gray_id_masks_and_void_as_the_scorer(tmp_path, video_and_mask):
    """A mode-L mask of ids (0/1) is an object, not empty; DAVIS void (255) is background, not object 255."""
    from PIL import Image

    from vidcolor.cli.track import run

    video, _ = video_and_mask
    mask = patch_mask(0)
    mask[:, :3] = 255  # a void band
    Image.fromarray(mask, mode="L").save(tmp_path / "gray_ids.png")
    out = tmp_path / "out"
    run(
        compose_track(
            [
                f"video={video}",
                f"mask={tmp_path / 'gray_ids.png'}",
                "ckpt=random",
                *TINY_NET,
                "device=cpu",
                "max_frames=3",
                f"out={out}",
            ]
        )
    )
    masks = check_track_outputs(out, 3)
    assert set(np.unique(masks)) <= {0, 1} and (masks[0] == patch_mask(0)).all()


def test_track_with_no_ckpt_uses_the_shipped_model(tmp_path, video_and_mask):
    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.cli.track import run

    cfg = compose_track(["video=v", "mask=m"])
    shipped = Path(cfg.ckpt)
    assert shipped.parts[-3:] == ("models", "cpu_track", "model.ckpt") and shipped.is_file()
    loaded = load_checkpoint(shipped)  # weights_only: plain data
    assert loaded.net.config["coords"] is False and loaded.net.config["temporal"] is False
    card = json.loads((shipped.parent / "card.json").read_text())
    assert loaded.centroids.shape == (16, 2) and loaded.config["card"] == card  # the card beside it is the one inside
    assert loaded.config["global_step"] == card["steps"]
    assert cfg.propagator.temperature == 0.05  # its davis-tune setting is track's default
    video, mask = video_and_mask
    out = tmp_path / "out"
    run(compose_track([f"video={video}", f"mask={mask}", "device=cpu", "max_frames=4", "adapt=none", f"out={out}"]))
    masks = check_track_outputs(out, 4)
    assert (masks[0] == patch_mask(0)).all() and masks[1:].any()  # the patch is still there after frame 0


def _bad_inputs(tmp_path, video, mask):
    """(overrides, the file the error must name) for each kind of bad input."""
    wrong_size = tmp_path / "wrong_size.png"
    write_label_png(wrong_size, np.ones((32, 48), np.uint8))
    empty = tmp_path / "empty.png"
    write_label_png(empty, np.zeros((64, 64), np.uint8))
    corrupt = make_corrupt_video(tmp_path / "random.mp4")
    garbage = tmp_path / "garbage.ckpt"
    garbage.write_bytes(b"this is not a checkpoint\n" * 20)
    crafted = tmp_path / "crafted.ckpt"
    torch.save({"state_dict": _Touch(tmp_path / "code_ran")}, crafted)  # unpickling it would create a file
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    ident = ["method=identity"]
    return {
        "missing_video": ([f"video={tmp_path / 'nothere.mp4'}", f"mask={mask}", *ident], tmp_path / "nothere.mp4"),
        "out_not_writable": ([f"video={video}", f"mask={mask}", f"out={a_file / 'out'}", *ident], a_file / "out"),
        "bad_propagator": (
            [f"video={video}", f"mask={mask}", "ckpt=random", *TINY_NET, "device=cpu", "propagator.temperature=-1"],
            "temperature",
        ),
        "crafted_ckpt": ([f"video={video}", f"mask={mask}", f"ckpt={crafted}", "device=cpu"], crafted),
        "mask_size": ([f"video={video}", f"mask={wrong_size}", *ident], wrong_size),
        "empty_mask": ([f"video={video}", f"mask={empty}", *ident], empty),
        "corrupt_video": ([f"video={corrupt}", f"mask={mask}", *ident], corrupt),
        "garbage_ckpt": ([f"video={video}", f"mask={mask}", f"ckpt={garbage}", "device=cpu"], garbage),
    }


class _Touch:
    """Pickles as a call that creates `path`: what a crafted checkpoint would run when loaded."""

    def __init__(self, path):
        self.path = Path(path)

    def __reduce__(self):
        return (Path.touch, (self.path,))


BAD_TRACK = [
    "missing_video",
    "out_not_writable",
    "bad_propagator",
    "crafted_ckpt",
    "mask_size",
    "empty_mask",
    "corrupt_video",
    "garbage_ckpt",
]


@pytest.mark.parametrize("case", BAD_TRACK)
def test_track_bad_input_is_one_line_exit_2(tmp_path, video_and_mask, case):
    video, mask = video_and_mask
    overrides, named = _bad_inputs(tmp_path, video, mask)[case]
    if not any(o.startswith("out=") for o in overrides):
        overrides = [*overrides, f"out={tmp_path / 'out'}"]
    res = vidcolor("track", *overrides, f"hydra.run.dir={tmp_path / 'run'}")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("vidcolor track: error: ") and str(named) in lines[0]
    assert "Traceback" not in res.stdout + res.stderr
    assert not (tmp_path / "code_ran").exists()  # the crafted checkpoint ran nothing
    assert not (tmp_path / "out" / "masks").exists()  # nothing half-written under the final name
    if case == "missing_video":
        assert "does not exist" in lines[0]


def test_track_write_failure_leaves_no_partial_masks(tmp_path, video_and_mask, monkeypatch):
    """The disk fills up after 2 of 6 masks: one InputError naming the folder; no masks/ folder at all."""
    import errno

    import vidcolor.io.davis as davis_io
    from vidcolor.cli.track import run
    from vidcolor.errors import InputError

    real, calls = davis_io.write_label_png, []

    def full_disk(path, labels, *args, **kwargs):
        calls.append(path)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, labels, *args, **kwargs)

    monkeypatch.setattr(davis_io, "write_label_png", full_disk)
    video, mask = video_and_mask
    out = tmp_path / "out"
    with pytest.raises(InputError, match="No space left on device"):
        run(compose_track([f"video={video}", f"mask={mask}", "method=identity", f"out={out}"]))
    assert len(calls) == 3 and not (out / "masks").exists() and not list(out.glob(".masks*"))
    monkeypatch.setattr(davis_io, "write_label_png", real)
    run(compose_track([f"video={video}", f"mask={mask}", "method=identity", f"out={out}"]))  # a rerun: whole
    check_track_outputs(out, 6)


# ---------------------------------------------------------------------------------------------------------------
# eval on a tiny DAVIS-layout root
# ---------------------------------------------------------------------------------------------------------------


@pytest.fixture
def davis_root(tmp_path):
    """Two sequences of 5 moving-texture frames (64x64 JPEGs) with palette ground truth; one has 2 objects."""
    root = tmp_path / "davis"
    for seq, seed, two in (("alpha", 0, False), ("beta", 1, True)):
        frames, _ = moving_texture_frames(5, SHIFT, (64, 64), PATCH, START, seed=seed)
        for t, frame in enumerate(frames):
            write_rgb(root / "JPEGImages" / "480p" / seq / f"{t:05d}.jpg", frame)
            gt = patch_mask(t)
            if two:
                gt[48:60, 44:60] = 2  # a static second object
            write_label_png(root / "Annotations" / "480p" / seq / f"{t:05d}.png", gt)
    (root / "ImageSets" / "2017").mkdir(parents=True)
    (root / "ImageSets" / "2017" / "val.txt").write_text("alpha\nbeta\n")
    return root


def test_eval_identity_scores_match_score_results(tmp_path, davis_root):
    from vidcolor.evaluation.davis import score_results

    run_dir = tmp_path / "run"
    res = vidcolor(
        "eval",
        "method=identity",
        f"davis.root={davis_root}",
        "progress=false",
        "davis.overlays=false",
        f"hydra.run.dir={run_dir}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    metrics = json.loads((run_dir / "davis" / "metrics.json").read_text())
    expected = score_results(davis_root, run_dir / "davis" / "results")
    assert metrics["sequences"] == ["alpha", "beta"] and len(metrics["per_object"]) == 3
    assert summary["tasks"]["davis"]["J-Mean"] == pytest.approx(expected["J-Mean"], abs=1e-9)
    assert metrics["J-Mean"] == pytest.approx(expected["J-Mean"], abs=1e-9)
    assert 0.0 < expected["J-Mean"] < 1.0  # the patch moves: identity is partly wrong


def test_eval_multirun_writes_sweep_table(tmp_path, davis_root):
    sweep = tmp_path / "sweep"
    res = vidcolor(
        "eval",
        "-m",
        "ckpt=random",
        *TINY_NET,
        "propagator.temperature=0.5,1.0",
        "device=cpu",
        f"davis.root={davis_root}",
        "davis.sequences=[alpha]",
        "progress=false",
        "davis.overlays=false",
        f"hydra.sweep.dir={sweep}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    for job in ("0", "1"):
        assert (sweep / job / "summary.json").is_file()
    lines = (sweep / "sweep_table.md").read_text().strip().splitlines()
    assert len(lines) == 2 + 2  # header, separator, one row per temperature
    assert "propagator.temperature=0.5" in lines[2] and "propagator.temperature=1.0" in lines[3]
    assert "davis/J-Mean" in lines[0]
    csv_lines = (sweep / "sweep_table.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 3
    assert (sweep / "sweep_plot.png").stat().st_size > 0  # the headline figures as bars


def test_eval_davis_split_selects_sequences(davis_root):
    from vidcolor.cli.evaluate import davis_sequences
    from vidcolor.config import compose

    (davis_root / "ImageSets" / "2017" / "train.txt").write_text("beta\n")
    val = compose("eval", overrides=[f"davis.root={davis_root}"])
    train = compose("eval", overrides=[f"davis.root={davis_root}", "davis.split=train"])
    listed = compose("eval", overrides=[f"davis.root={davis_root}", "davis.split=train", "davis.sequences=[alpha]"])
    assert davis_sequences(val) == ["alpha", "beta"]
    assert davis_sequences(train) == ["beta"]  # davis.split was ignored before
    assert davis_sequences(listed) == ["alpha"]  # an explicit list wins


def test_sweep_table_orders_jobs_and_mixed_names(tmp_path):
    from vidcolor.cli.sweep_table import write_table

    for job, j in (("10", 0.3), ("2", 0.2), ("custom", 0.9)):
        (tmp_path / job / ".hydra").mkdir(parents=True)
        (tmp_path / job / "summary.json").write_text(json.dumps({"tasks": {"davis": {"J-Mean": j}}}))
        (tmp_path / job / ".hydra" / "overrides.yaml").write_text(f"- name=run{job}\n")
    lines = write_table(tmp_path).read_text().strip().splitlines()
    assert lines[0] == "| job | setting | davis/J-Mean |"
    assert [row.split(" | ")[0] for row in lines[2:]] == ["| 2", "| 10", "| custom"]
    assert lines[2] == "| 2 | name=run2 | 0.2000 |"


# ---------------------------------------------------------------------------------------------------------------
# fit-colors and the dispatcher
# ---------------------------------------------------------------------------------------------------------------


def test_fit_colors_writes_k_centroids_and_palette(tmp_path):
    from vidcolor.data.color import lab_to_rgb

    root = tmp_path / "kin"
    make_kinetics_root(root, num_videos=2, num_frames=20, size=64)
    out = tmp_path / "bins" / "centroids.npy"
    res = vidcolor(
        "fit-colors",
        f"root={root}",
        "k=4",
        "clips=4",
        "pixels_per_clip=64",
        "size=64",
        f"out={out}",
        f"hydra.run.dir={tmp_path / 'run'}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    centroids = np.load(out)
    assert centroids.shape == (4, 2) and centroids.dtype == np.float32
    assert len(np.unique(centroids, axis=0)) == 4
    palette = read_rgb(out.with_suffix(".png"))  # 32 (4*32) 3
    assert palette.shape == (32, 4 * 32, 3)
    lab = np.concatenate([np.full((4, 1), 60.0, np.float32), centroids], 1)
    assert (palette[16, 16::32] == lab_to_rgb(lab)).all()  # swatch k = centroid k at L=60


def test_fit_colors_missing_root_is_one_line(tmp_path):
    res = vidcolor("fit-colors", f"root={tmp_path / 'nowhere'}", f"hydra.run.dir={tmp_path / 'run'}")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / "nowhere") in lines[0]


def test_no_command_prints_usage_exit_2():
    from vidcolor.cli.main import COMMANDS

    res = vidcolor()
    assert res.returncode == 2
    assert "usage: vidcolor <command>" in res.stdout + res.stderr
    assert all(name in res.stdout + res.stderr for name in COMMANDS)
    unknown = vidcolor("frobnicate")
    assert unknown.returncode == 2 and "frobnicate" in unknown.stderr


def test_help_exits_0():
    res = vidcolor("--help")
    assert res.returncode == 0 and "usage: vidcolor <command>" in res.stdout


def test_help_into_a_closed_pipe_is_quiet():
    """`vidcolor --help | head -1`: the reader is gone before the usage is written: exit 0, no traceback."""
    read, write = os.pipe()
    os.close(read)  # no reader: the write gets EPIPE
    proc = subprocess.run(
        [sys.executable, "-m", "vidcolor.cli.main", "--help"],
        stdout=write,
        stderr=subprocess.PIPE,
        text=True,
        timeout=60,
    )
    os.close(write)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.parametrize("case", ["garbage", "truncated", "crafted", "slim"])
def test_train_resume_from_a_bad_checkpoint_is_one_line(tmp_path, case):
    """ckpt_path= a random, truncated, crafted (would run code) or inference-only file: exit 2 naming it."""
    path = tmp_path / f"{case}.ckpt"
    if case == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(2000))
    elif case == "truncated":
        torch.save({"state_dict": {"w": torch.zeros(100)}, "loops": {}}, path)
        path.write_bytes(path.read_bytes()[:300])
    elif case == "crafted":
        torch.save({"state_dict": _Touch(tmp_path / "code_ran")}, path)
    else:
        torch.save({"state_dict": {"net.w": torch.zeros(2)}, "centroids": torch.zeros(16, 2)}, path)
    res = vidcolor("train", "experiment=cpu_smoke", f"ckpt_path={path}", f"hydra.run.dir={tmp_path / 'run'}")
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr[-2000:]
    assert lines[0].startswith("vidcolor train: error: ") and str(path) in lines[0]
    assert not (tmp_path / "code_ran").exists()


def test_export_then_eval_and_track_on_the_exported_programs(tmp_path, davis_root, video_and_mask):
    """`vidcolor export` (shipped model) -> a folder of torch.export programs; eval / track with ckpt=<folder> give
    the checkpoint's J&F and masks (the propagator's embedding rules run on the exported backbone and head)."""
    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.export import load_exported, parity

    video, mask = video_and_mask
    exp = tmp_path / "exported"
    res = vidcolor("export", f"out={exp}", f"parity_video={video}", f"hydra.run.dir={tmp_path / 'x'}")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "max |exported - eager| = " in res.stdout
    net = load_checkpoint(Path(__file__).resolve().parents[1] / "assets" / "models" / "cpu_track" / "model.ckpt").net
    gray = torch.rand(1, 3, 1, 40, 72) * 2 - 1  # another T and size than the example used to export
    assert parity(net, load_exported(exp), gray) <= 1e-4
    scores = {}
    from vidcolor.export import exported_preset

    assert exported_preset(exp)["name"] == "cpu_track" and "adapt" not in exported_preset(exp)  # cannot be trained
    for name, ckpt in (("ckpt", ["adapt=none"]), ("exported", [f"ckpt={exp}"])):
        run_dir = tmp_path / name
        res = vidcolor(
            "eval",
            *ckpt,
            f"davis.root={davis_root}",
            "progress=false",
            "davis.overlays=false",
            "propagator=cpu_track",
            "device=cpu",
            f"hydra.run.dir={run_dir}",
        )
        assert res.returncode == 0, res.stderr[-2000:]
        scores[name] = json.loads((run_dir / "summary.json").read_text())["tasks"]["davis"]["J&F-Mean"]
    assert scores["exported"] == pytest.approx(scores["ckpt"], abs=1e-4) and scores["ckpt"] > 0.05
    from vidcolor.cli.track import run

    run(compose_track([f"video={video}", f"mask={mask}", f"ckpt={exp}", "device=cpu", f"out={tmp_path / 'tr'}"]))
    run(compose_track([f"video={video}", f"mask={mask}", "device=cpu", "adapt=none", f"out={tmp_path / 'tr0'}"]))
    assert np.array_equal(check_track_outputs(tmp_path / "tr", 6), check_track_outputs(tmp_path / "tr0", 6))
    (exp / "head.pt2").write_bytes(b"broken")
    res = vidcolor(
        "track",
        f"video={video}",
        f"mask={mask}",
        f"ckpt={exp}",
        f"out={tmp_path / 'bad'}",
        f"hydra.run.dir={tmp_path / 'y'}",
    )
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and str(exp) in res.stderr
