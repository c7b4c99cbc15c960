"""Exact resume with the real datamodule: a run killed (SIGKILL) in the middle of an epoch, resumed from its
last.ckpt, ends with the uninterrupted run's weights bit for bit (the clips after the resume are the same)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import torch
from synthetic import make_kinetics_root, run_process_group
from test_train import ROOT, assert_same, centroids_file, compose_train  # noqa: F401 (fixture)

from vidcolor.cli.train import train

# trainer=ddp inherits trainer=gpu's bf16-mixed and channels_last: on CPU, the float32 of the one-process run
CPU_FLOAT32 = ["trainer.precision=32-true", "trainer.speed.channels_last=false"]

TESTS = Path(__file__).resolve().parent
VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))


@pytest.fixture(scope="module")
def video_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("kin")
    make_kinetics_root(root, num_videos=4, num_frames=24, fps=24.0, size=48)
    return root


def _overrides(root, out: Path, centroids: Path, steps: int, extra=()) -> list[str]:
    # the real KineticsClips: 8 clips an epoch = 4 batches of 2, one loader worker (it prefetches ahead)
    return [
        f"paths.root_dir={ROOT}",
        f"paths.output_dir={out}",
        f"colors.path={centroids}",
        f"data.root={root}",
        "data.size=32",
        "data.batch_size=2",
        "data.clips_per_epoch=8",
        "data.num_workers=1",
        "data.val_fraction=0",
        f"+data.cache_dir={out.parent / 'cache'}",
        "data.augment=true",
        "data.target_shift=0.2",
        "model.net.dim=8",
        "model.net.backbone_channels=8",
        "model.net.head_channels=8",
        "model.optimizer.lr=0.01",
        f"trainer.max_steps={steps}",
        "trainer.log_every_n_steps=1",
        "+trainer.enable_progress_bar=false",
        "+trainer.enable_model_summary=false",
        "trainer.deterministic=true",
        "~callbacks.progress_bar",
        "~callbacks.snapshots",
        "callbacks.model_checkpoint.every_n_train_steps=2",
        "~logger",
        "seed=3",
        *extra,
    ]


def _weights(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)


@pytest.mark.parametrize("kill_step, resume_step", [(7, 6), (5, 4)])  # mid-epoch; at an epoch's last batch
def test_killed_run_resumes_with_the_same_clips(tmp_path, video_root, centroids_file, kill_step, resume_step):
    steps = 10
    straight = tmp_path / "straight"
    train(compose_train(_overrides(video_root, straight, centroids_file, steps)))

    killed = tmp_path / "killed"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
        "OMP_NUM_THREADS": str(torch.get_num_threads()),
    }  # float sums depend on the thread count
    run = run_process_group(
        [
            VIDCOLOR,
            "train",
            *_overrides(
                video_root,
                killed,
                centroids_file,
                steps,
                [
                    "+callbacks.kill._target_=synthetic.kill_at_callback",
                    f"+callbacks.kill.step={kill_step}",
                    f"hydra.run.dir={killed}",
                ],
            ),
        ],
        env,
        timeout=300,
    )
    assert run.returncode == -9, run.stderr[-2000:]  # really killed, mid-run
    last = killed / "checkpoints" / "last.ckpt"
    assert _weights(last)["global_step"] == resume_step

    old_style = tmp_path / "old_style.ckpt"  # as written before the loader was resumable: no loader state
    ckpt = torch.load(last, map_location="cpu", weights_only=True)
    del ckpt["loops"]["fit_loop"]["state_dict"]["combined_loader"]
    torch.save(ckpt, old_style)
    a = _weights(straight / "checkpoints" / "last.ckpt")
    assert a["global_step"] == steps
    for name, ckpt_path in (("resumed", last), ("resumed_old_style", old_style)):
        resumed = tmp_path / name
        train(compose_train(_overrides(video_root, resumed, centroids_file, steps, [f"ckpt_path={ckpt_path}"])))
        b = _weights(resumed / "checkpoints" / "last.ckpt")
        assert b["global_step"] == steps
        assert_same(a["state_dict"], b["state_dict"], f"{name}.state_dict")
        assert_same(a["optimizer_states"], b["optimizer_states"], f"{name}.optimizer")


def test_skipped_videos_are_counted_where_a_user_sees_them(tmp_path, centroids_file, caplog):
    """A corrupt and a too-short video in the training folder: the closing log line and metrics.csv say 2."""
    import csv
    import logging

    from synthetic import make_corrupt_video, make_short_video

    root = tmp_path / "kin"
    make_kinetics_root(root, num_videos=2, num_frames=24, fps=24.0, size=48)
    make_corrupt_video(root / "train" / "a" / "corrupt.mp4")
    make_short_video(root / "train" / "b" / "short.mp4")
    out = tmp_path / "run"
    over = [o for o in _overrides(root, out, centroids_file, 4) if o != "~logger"]
    with caplog.at_level(logging.INFO, logger="vidcolor"):
        train(compose_train(over))
    assert any("2 skipped" in r.getMessage() and "done at step 4" in r.getMessage() for r in caplog.records)
    with open(out / "csv" / "metrics.csv") as f:
        rows = [r for r in csv.DictReader(f) if r.get("data/skipped_videos")]
    assert rows and float(rows[-1]["data/skipped_videos"]) == 2 and float(rows[-1]["data/decode_failures"]) == 0


def test_ddp_resume_mid_epoch_continues_exactly(tmp_path, video_root, centroids_file):
    """2 gloo ranks: 6 steps straight == 3 steps (a checkpoint in the middle of an epoch: each rank has 2 batches
    of its own share per epoch) then a resume to 6, through `vidcolor train trainer=ddp`. The sampler's position is
    the global step, the same number on both ranks."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}

    def ddp_run(out: Path, steps: int, extra=()):
        over = _overrides(
            video_root,
            out,
            centroids_file,
            steps,
            ["trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2", *CPU_FLOAT32, *extra],
        )
        proc = run_process_group([VIDCOLOR, "train", *over, f"hydra.run.dir={out}"], env, timeout=300)
        assert proc.returncode == 0, proc.stderr[-3000:]
        return _weights(out / "checkpoints" / "last.ckpt")

    straight = ddp_run(tmp_path / "straight", 6)
    first = ddp_run(tmp_path / "first", 3)
    assert first["global_step"] == 3
    assert first["loops"]["fit_loop"]["state_dict"]["combined_loader"][0]["batches_per_epoch"] == 2  # per rank
    resumed = ddp_run(tmp_path / "resumed", 6, [f"ckpt_path={tmp_path / 'first' / 'checkpoints' / 'last.ckpt'}"])
    assert straight["global_step"] == resumed["global_step"] == 6
    assert_same(straight["state_dict"], resumed["state_dict"], "state_dict")
    assert_same(straight["optimizer_states"], resumed["optimizer_states"], "optimizer")


def test_lab_input_stride_4_net_trains_and_tracks(tmp_path, video_root, centroids_file):
    """The recipe options model.net.input=lab (+ data.channel_dropout) and model.net.stride=4 through the real
    datamodule and `vidcolor train`; the checkpoint rebuilds the net, and inference feeds it Lab frames on the
    finer grid (vidcolor.inference's one input rule)."""
    import numpy as np

    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.data.color import lab_input
    from vidcolor.inference import embedder_input
    from vidcolor.propagate import Propagator, labels_to_grid, propagate_video

    out = tmp_path / "run"
    train(
        compose_train(
            _overrides(
                video_root,
                out,
                centroids_file,
                2,
                ["model.net.input=lab", "data.channel_dropout=0.5", "model.net.stride=4"],
            )
        )
    )
    loaded = load_checkpoint(out / "checkpoints" / "last.ckpt")
    assert loaded.net.input_kind == "lab" and loaded.net.stride == 4
    assert loaded.config["input_normalisation"] == "L/50-1, a/50, b/50" and loaded.config["stride"] == 4
    frames = np.random.default_rng(0).integers(0, 256, (5, 40, 56, 3), dtype=np.uint8)
    x, grid = embedder_input(loaded.net, frames, [32, 32])
    assert torch.equal(x, lab_input(np.stack([cv2_area(f, 32) for f in frames]))) and grid == (8, 8)
    mask = torch.zeros(2, 40, 56)
    mask[0], mask[1, 10:30, 20:40] = 1, 1
    mask[0, 10:30, 20:40] = 0
    with torch.no_grad():
        labels = list(propagate_video(loaded.net.eval(), x, labels_to_grid(mask, grid), Propagator()))
    assert len(labels) == 5 and all(lab.shape == (2, 8, 8) for lab in labels)
    assert all(torch.allclose(lab.sum(0), torch.ones(8, 8), atol=1e-4) for lab in labels)  # label distributions


def cv2_area(frame, size):
    import cv2

    return cv2.resize(frame, (size, size), interpolation=cv2.INTER_AREA)
