"""Distributed runs for real: 2 gloo processes on CPU.

- the DAVIS J&F state merges across ranks, also when a rank scored no sequence (it must still join the gather);
- `vidcolor train trainer=ddp` starts through the console script (Lightning re-runs the command for rank 1), writes
  one checkpoint, and its tracking callback's J&F equals the single-process figure on the same weights.
"""

from __future__ import annotations

import csv
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from synthetic import run_process_group

from vidcolor.metrics.davis import DavisJF

# trainer=ddp inherits trainer=gpu's bf16-mixed and channels_last: on CPU, the float32 of the one-process run
CPU_FLOAT32 = ["trainer.precision=32-true", "trainer.speed.channels_last=false"]

VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))


def _sequences():
    rng = np.random.default_rng(0)
    gts = [(rng.random((3, 24, 24)) < 0.4).astype(np.uint8) for _ in range(3)]
    preds = [np.where(rng.random(g.shape) < 0.8, g, 1 - g) for g in gts]
    return list(zip(gts, preds))


def _rank(rank: int, world: int, port: int, share: list[int], out) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=world)
    try:
        metric = DavisJF()
        seqs = _sequences()
        for i in share[rank]:
            metric.update(*seqs[i])
        out[rank] = float(metric.compute()["J&F-Mean"])
    finally:
        dist.destroy_process_group()


@pytest.mark.parametrize("shares", [[[0, 2], [1]], [[0, 1, 2], []]])  # uneven; rank 1 scores nothing
def test_davis_metric_merges_across_gloo_ranks(shares):
    single = DavisJF()
    for seq in _sequences():
        single.update(*seq)
    expected = float(single.compute()["J&F-Mean"])
    port = 29500 + os.getpid() % 1000 + len(shares[1])
    with mp.Manager() as manager:
        out = manager.dict()
        mp.spawn(_rank, args=(2, port, shares, out), nprocs=2, join=True)
        assert out[0] == pytest.approx(expected, abs=1e-12) and out[1] == pytest.approx(expected, abs=1e-12)
    assert 0.1 < expected < 0.9


def _logged(run: Path, key: str) -> list[float]:
    with open(run / "csv" / "metrics.csv") as f:
        return [float(r[key]) for r in csv.DictReader(f) if r.get(key)]


@pytest.mark.shared_data
def test_ddp_training_starts_from_the_console_script(tmp_path, davis_root, kinetics_root):
    """2 gloo ranks through `vidcolor train`; the random-init J&F (on_start: same seed, same weights) of the DAVIS
    callback over 3 sequences (shards 2 + 1) equals the single-process one (only on_start: after a step the
    weights differ, a DDP batch is both ranks' clips). radius 1: a pointer that tracks
    something even at random init, so the figure is not 0 = 0."""
    common = [
        "experiment=cpu_smoke",
        "trainer.max_steps=1",
        "data.num_workers=0",
        "data.size=64",
        "callbacks=tracking",
        "callbacks.davis_val.sequences=[blackswan,cows,dog]",
        "callbacks.davis_val.max_frames=4",
        "callbacks.davis_val.every_n_epochs=1000",
        "~callbacks.jhmdb_val",
        "propagator.radius=1",
        f"paths.data_dir={davis_root.parent}",
        f"data.root={kinetics_root}",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    runs = {}
    ddp = ["trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2", *CPU_FLOAT32]
    for name, extra in (("ddp", ddp), ("one", [])):
        run = tmp_path / name
        proc = run_process_group([VIDCOLOR, "train", *common, *extra, f"hydra.run.dir={run}"], env, timeout=300)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs[name] = run
    assert (runs["ddp"] / "train_ddp_process_1.log").is_file()  # rank 1 really ran, as its own process
    assert [p.name for p in (runs["ddp"] / "checkpoints").iterdir()] == ["last.ckpt"]
    assert torch.load(runs["ddp"] / "checkpoints" / "last.ckpt", weights_only=True)["global_step"] == 1
    ddp, one = _logged(runs["ddp"], "val/davis/JF"), _logged(runs["one"], "val/davis/JF")
    assert ddp[0] == pytest.approx(one[0], abs=1e-6) and ddp[0] > 0.05


def test_a_hung_multi_process_command_fails_with_every_process_stack():
    """The harness of the DDP tests: a command whose child hangs too (as a rank would) fails within its timeout,
    with both processes listed and their Python stacks one after the other (not interleaved), and leaves no process
    behind."""
    script = (
        "import os, time\n"
        "def parent_waits(): time.sleep(600)\n"
        "def child_waits(): time.sleep(600)\n"
        "pid = os.fork()\n"
        "child_waits() if pid == 0 else parent_waits()\n"
    )
    with pytest.raises(AssertionError, match="timed out after 3 s") as err:
        run_process_group([sys.executable, "-c", script], dict(os.environ), timeout=3)
    message = str(err.value)
    parent, child = message.split("--- stacks 0 ---")[1].split("--- stacks 1 ---")  # by pid: the parent first
    assert "parent_waits" in parent and "child_waits" not in parent
    assert "child_waits" in child and "parent_waits" not in child
    assert message.count(" -c import os") == 2  # both processes listed with their command line
    pids = [p for p in os.listdir("/proc") if p.isdigit()]
    leftovers = [p for p in pids if "child_waits" in _cmdline(p)]
    assert not leftovers


def _cmdline(pid: str) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""
