"""trainer=gpu: what a GPU run turns on (bf16-mixed, cuDNN benchmark, channels_last, optional torch.compile), each a
config key that reaches the code; CPU defaults unchanged. The parts that run on a CPU are tested here."""

from __future__ import annotations

import logging

import torch
from test_train import centroids_file, compose_train, tiny_overrides  # noqa: F401 (fixture)

from vidcolor.cli.train import train
from vidcolor.lit.speed import apply_speed
from vidcolor.model.embed import EmbeddingNet


def test_gpu_trainer_and_paper_compose_cpu_defaults_unchanged():
    cpu = compose_train([])
    assert cpu.trainer.precision == "32-true" and not cpu.trainer.get("benchmark")
    assert not cpu.trainer.speed.channels_last and not cpu.trainer.speed.compile
    assert not cpu.data.color_on_device and not cpu.data.pin_memory and cpu.data.prefetch_factor is None
    gpu = compose_train(["trainer=gpu"])
    assert gpu.trainer.accelerator == "gpu" and gpu.trainer.precision == "bf16-mixed" and gpu.trainer.benchmark
    assert gpu.trainer.speed.channels_last and not gpu.trainer.speed.compile
    compiled = compose_train(["trainer=gpu", "trainer.speed.compile=true", "trainer.speed.compile_mode=max-autotune"])
    assert compiled.trainer.speed.compile and compiled.trainer.speed.compile_mode == "max-autotune"
    paper = compose_train(["experiment=paper"])
    assert paper.trainer.precision == "bf16-mixed" and paper.data.color_on_device and paper.data.pin_memory
    assert compose_train(["trainer=ddp"]).trainer.speed.channels_last  # ddp inherits gpu's


def test_apply_speed_keeps_the_outputs_and_the_state_dict():
    torch.manual_seed(0)
    net = EmbeddingNet(dim=8, backbone_channels=16, head_channels=8).eval()
    gray = torch.rand(1, 4, 1, 32, 32) * 2 - 1  # B T 1 H W
    with torch.no_grad():
        before, keys = net(gray), list(net.state_dict())
        apply_speed(net, channels_last=True, compile=True, compile_backend="eager")
        after = net(gray)
    assert net.backbone.conv1.weight.is_contiguous(memory_format=torch.channels_last)
    assert list(net.state_dict()) == keys  # compiled in place: checkpoints keep their keys
    torch.testing.assert_close(after, before, atol=1e-5, rtol=1e-4)


def test_speed_keys_reach_a_training_run(tmp_path, centroids_file, caplog):
    """trainer=gpu's keys on a CPU (tiny net, 2 steps, bf16-mixed autocast on the CPU, compile by the eager
    backend): they train, the checkpoint holds channels_last weights under their usual names and loads."""
    from vidcolor.checkpoint import load_checkpoint

    out = tmp_path / "run"
    over = tiny_overrides(
        out,
        centroids_file,
        2,
        [
            "trainer=gpu",
            "trainer.accelerator=cpu",
            "~trainer.benchmark",
            "trainer.speed.compile=true",
            "trainer.speed.compile_backend=eager",
        ],
    )
    with caplog.at_level(logging.INFO, logger="vidcolor.lit.speed"):
        metrics = train(compose_train(over))
    assert torch.isfinite(torch.tensor(metrics["train/loss"]))
    assert "channels_last=True, compile=True (mode None, backend eager)" in caplog.text
    ckpt = torch.load(out / "checkpoints" / "last.ckpt", weights_only=True, map_location="cpu")
    assert ckpt["state_dict"]["net.backbone.conv1.weight"].is_contiguous(memory_format=torch.channels_last)
    assert load_checkpoint(out / "checkpoints" / "last.ckpt").net.stride == 8
