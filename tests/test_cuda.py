"""On a GPU (`pytest -m cuda`, skipped without CUDA; scripts/device_check.sh runs them): a training step, the
propagation, the DAVIS callback and an export, each on CUDA and compared with the CPU on the same weights."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from synthetic import moving_texture_frames

from vidcolor.checkpoint import random_embedder
from vidcolor.lit.module import ColorizationModule
from vidcolor.model.embed import EmbeddingNet
from vidcolor.propagate import Propagator

pytestmark = [pytest.mark.cuda, pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")]
CUDA = torch.device("cuda")
NET = dict(dim=32, backbone_channels=32, head_channels=32)


def rgb_batch(b: int = 2, size: int = 64) -> dict:
    """A color_on_device batch: ``rgb B T 3 S S`` uint8 of moving textured patches."""
    clips = [moving_texture_frames(4, shift_xy=(2, 1), size_hw=(size, size), seed=i)[0] for i in range(b)]
    rgb = torch.from_numpy(np.stack(clips)).permute(0, 1, 4, 2, 3).contiguous()  # B T 3 S S
    return {"rgb": rgb, "video_idx": torch.arange(b)}


def module_pair() -> tuple[ColorizationModule, ColorizationModule]:
    torch.manual_seed(0)
    centroids = torch.from_numpy(np.random.default_rng(0).normal(0, 30, (16, 2)).astype(np.float32))
    cpu = ColorizationModule(EmbeddingNet(**NET), optimizer=torch.optim.SGD, centroids=centroids)
    return cpu, copy.deepcopy(cpu).to(CUDA)


def test_training_step_on_cuda_equals_the_cpu():
    """Device-side colour work, loss and one SGD step: CUDA (fp32, TF32 convolutions allowed) against the CPU;
    under bf16 autocast the loss stays close (the pointer runs in float32)."""
    from vidcolor.model.loss import assign_bins

    cpu, gpu = module_pair()
    batch = rgb_batch()
    made_cpu = cpu.on_after_batch_transfer(batch, 0)
    made_gpu = gpu.on_after_batch_transfer({k: v.to(CUDA) for k, v in batch.items()}, 0)
    torch.testing.assert_close(made_gpu["gray"].cpu(), made_cpu["gray"], atol=1e-5, rtol=0)
    assert torch.equal(assign_bins(made_gpu["ab"], gpu.centroids).cpu(), assign_bins(made_cpu["ab"], cpu.centroids))
    losses = {}
    for name, module, made in (("cpu", cpu, made_cpu), ("cuda", gpu, made_gpu)):
        module.train()
        opt = torch.optim.SGD(module.parameters(), lr=0.1)
        loss = module.criterion(module(made["gray"]), made["ab"]).loss
        loss.backward()
        opt.step()
        with torch.no_grad():
            losses[name] = (float(loss), float(module.criterion(module(made["gray"]), made["ab"]).loss))
    np.testing.assert_allclose(losses["cuda"], losses["cpu"], rtol=2e-2)
    with torch.no_grad(), torch.autocast("cuda", dtype=torch.bfloat16):
        bf16 = float(gpu.criterion(gpu(made_gpu["gray"]), made_gpu["ab"]).loss)
    assert abs(bf16 - losses["cuda"][1]) <= 0.05 * losses["cuda"][1]


def test_trainer_gpu_config_trains_and_loads_on_the_cpu(tmp_path):
    """`trainer=gpu` (bf16-mixed, channels_last, cuDNN benchmark) through `train`, 3 steps; the checkpoint loads
    on the CPU and embeds as the CUDA net does."""
    from test_train import compose_train, tiny_overrides

    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.cli.train import train
    from vidcolor.data.color import save_centroids

    centroids = save_centroids(tmp_path / "c.npy", np.random.default_rng(0).normal(0, 40, (16, 2)).astype(np.float32))
    out = tmp_path / "run"
    metrics = train(compose_train(tiny_overrides(out, centroids, 3, ["trainer=gpu", "trainer.deterministic=false"])))
    assert np.isfinite(metrics["train/loss"])
    loaded = load_checkpoint(out / "checkpoints" / "last.ckpt")
    gray = torch.rand(1, 4, 1, 64, 64) * 2 - 1
    with torch.no_grad():
        on_cpu = loaded.net(gray)
        on_gpu = copy.deepcopy(loaded.net).to(CUDA)(gray.to(CUDA)).cpu()
    torch.testing.assert_close(on_gpu, on_cpu, atol=2e-3, rtol=1e-2)


def test_propagation_on_cuda_equals_the_cpu():
    from vidcolor.tasks.segments import PointerSegmentTracker

    frames, _ = moving_texture_frames(8, shift_xy=(2, 1), size_hw=(64, 64), seed=3)
    mask = np.zeros((64, 64), np.uint8)
    mask[8:24, 8:24] = 1
    net = random_embedder(0, **NET)
    prop = Propagator(window=3, temperature=0.5)
    on_cpu = PointerSegmentTracker(net, prop)(frames, mask)
    on_gpu = PointerSegmentTracker(copy.deepcopy(net).to(CUDA), prop)(frames, mask)
    assert on_gpu.shape == on_cpu.shape and (on_gpu == on_cpu).mean() >= 0.99


def test_davis_callback_on_cuda_equals_the_cpu(davis_root):
    from types import SimpleNamespace

    from vidcolor.lit.callbacks import DavisValidation

    trainer = SimpleNamespace(global_rank=0, world_size=1, sanity_checking=False, current_epoch=0, global_step=0)
    cb = DavisValidation(str(davis_root), Propagator(input_size=(128, 128)), sequences=["blackswan"], max_frames=6)
    net = random_embedder(0, **NET)
    on_cpu = cb.evaluate(net, trainer)
    on_gpu = cb.evaluate(copy.deepcopy(net).to(CUDA), trainer)
    for key, value in on_cpu.items():
        assert abs(float(on_gpu[key]) - float(value)) <= 0.02, key


def test_export_of_a_cuda_trained_net_matches(tmp_path):
    """A net that took a step on CUDA, exported (TorchScript, on the CPU; torch.export specialises the paper's
    location channels, model/head3d.coord_grid): parity with the eager net on the CPU,
    and with the CUDA net's own embeddings."""
    from vidcolor.export import export_embedder, load_exported, parity

    _, gpu = module_pair()
    made = gpu.on_after_batch_transfer({k: v.to(CUDA) for k, v in rgb_batch().items()}, 0)
    gpu.criterion(gpu(made["gray"]), made["ab"]).loss.backward()
    torch.optim.SGD(gpu.parameters(), lr=0.1).step()
    net = copy.deepcopy(gpu.net).cpu().eval()
    exported = load_exported(export_embedder(net, tmp_path / "export", format="torchscript"))
    gray = torch.rand(1, 4, 1, 64, 64) * 2 - 1
    assert parity(net, exported, gray) <= 1e-4
    with torch.no_grad():
        torch.testing.assert_close(gpu.net.eval()(gray.to(CUDA)).cpu(), exported(gray), atol=2e-3, rtol=1e-2)
