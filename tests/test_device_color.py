"""The colour work on the device (data.color_on_device): workers send uint8 RGB, the LightningModule makes gray and
ab after the transfer. Equal to the worker-side path: Lab bit for bit, ab to float tolerance, the same bins."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from synthetic import make_kinetics_root

from vidcolor.data.clips import ClipDataset, tensors_from_rgb
from vidcolor.data.color import rgb_to_lab, rgb_to_lab_tensor
from vidcolor.data.datamodule import KineticsClips
from vidcolor.data.index import build_index
from vidcolor.errors import InputError
from vidcolor.lit.module import ColorizationModule
from vidcolor.model.embed import EmbeddingNet
from vidcolor.model.loss import assign_bins


def test_lab_tensor_is_opencv_bit_for_bit():
    """Over a grid of the RGB cube, the values where OpenCV's fixed point rounds up (126, 127, 254) and noise."""
    g = np.unique(np.r_[np.arange(0, 256, 5), 126, 127, 254, 255]).astype(np.uint8)
    cube = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(1, -1, 1, 3)  # 1 N 1 3
    noise = np.random.default_rng(0).integers(0, 256, (3, 40, 56, 3), dtype=np.uint8)
    for rgb in (cube, noise):
        ref = rgb_to_lab(rgb)  # ... H W 3
        got = rgb_to_lab_tensor(torch.from_numpy(rgb).permute(0, 3, 1, 2)).permute(0, 2, 3, 1).numpy()
        assert got.dtype == np.float32 and np.array_equal(got, ref)


def assert_same_items(worker: dict, device: dict, centroids: torch.Tensor) -> None:
    assert torch.equal(device["gray"], worker["gray"])  # L, and so the input, bit for bit
    torch.testing.assert_close(device["ab"], worker["ab"], atol=1e-4, rtol=0)
    assert torch.equal(assign_bins(device["ab"], centroids), assign_bins(worker["ab"], centroids))


def centroids_16() -> torch.Tensor:
    return torch.from_numpy(np.random.default_rng(1).normal(0, 30, (16, 2)).astype(np.float32))


@pytest.mark.parametrize("recipe", [{}, {"augment": True, "target_shift": 0.2, "photo_prob": 0.5}])
def test_clips_equal_to_the_worker_path(tmp_path, recipe):
    root = tmp_path / "kin"
    make_kinetics_root(root, num_videos=3, num_frames=24, size=64)
    videos = build_index(root / "train", 0.5).videos
    worker = ClipDataset(videos, 6, size=32, seed=4, **recipe)
    device = ClipDataset(videos, 6, size=32, seed=4, color_on_device=True, **recipe)
    for key in range(6):
        a, b = worker[key], device[key]
        assert set(b) == set(a) - {"gray", "ab"} | {"rgb"} and b["rgb"].dtype == torch.uint8
        assert b["rgb"].shape == (4, 3, 32, 32) and torch.equal(b["video_idx"], a["video_idx"])
        made = {k: v[0] for k, v in tensors_from_rgb(b["rgb"][None], 8).items()}
        assert_same_items(a, made, centroids_16())
        if "match" in a:
            assert torch.equal(a["match"], b["match"])


@pytest.mark.shared_data
def test_real_clips_equal_to_the_worker_path(kinetics_root):
    videos = build_index(kinetics_root / "train", 0.5).videos
    worker, device = ClipDataset(videos, 4, seed=2), ClipDataset(videos, 4, seed=2, color_on_device=True)
    for key in range(4):
        made = {k: v[0] for k, v in tensors_from_rgb(device[key]["rgb"][None], 8).items()}
        assert_same_items(worker[key], made, centroids_16())


def tiny_module() -> ColorizationModule:
    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8)
    return ColorizationModule(net, optimizer=torch.optim.SGD, centroids=centroids_16())


def test_module_makes_the_batch_after_transfer(tmp_path):
    """The batch the step sees, and its loss, are the worker path's."""
    root = tmp_path / "kin"
    make_kinetics_root(root, num_videos=2, num_frames=24, size=64)
    loaders = {}
    for on in (False, True):
        dm = KineticsClips(
            str(root),
            val_fraction=0,
            size=32,
            batch_size=2,
            clips_per_epoch=4,
            color_on_device=on,
            prefetch_factor=3,
            num_workers=0,
        )
        loaders[on] = next(iter(dm.train_dataloader()))
    module = tiny_module().eval()
    made = module.on_after_batch_transfer(loaders[True], 0)
    assert "rgb" not in made and made["gray"].shape == (2, 4, 1, 32, 32) and made["ab"].shape == (2, 4, 2, 4, 4)
    assert_same_items(loaders[False], made, module.centroids)
    assert module.on_after_batch_transfer(loaders[False], 0) is loaders[False]  # a worker-side batch as it is
    with torch.no_grad():
        losses = [module.criterion(module(b["gray"]), b["ab"]).loss for b in (made, loaders[False])]
    torch.testing.assert_close(*losses)


def test_color_on_device_refuses_worker_side_recipes(tmp_path):
    root = tmp_path / "kin"
    make_kinetics_root(root, num_videos=2, num_frames=24, size=64)
    videos = build_index(root / "train", 0.5).videos
    for bad in ({"gray_jitter": 0.2}, {"flow_teacher": "dis"}, {"input": "lab"}):
        with pytest.raises(InputError, match="color_on_device=false") as err:
            ClipDataset(videos, 2, size=32, color_on_device=True, **bad)
        assert "\n" not in str(err.value)


def test_loader_options_reach_the_dataloader(tmp_path):
    root = tmp_path / "kin"
    make_kinetics_root(root, num_videos=2, num_frames=24, size=64)
    dm = KineticsClips(
        str(root),
        val_fraction=0,
        size=32,
        batch_size=2,
        clips_per_epoch=4,
        num_workers=1,
        prefetch_factor=5,
        pin_memory=True,
        persistent_workers=False,
    )
    loader = dm.train_dataloader()
    assert loader.prefetch_factor == 5 and loader.pin_memory and loader.num_workers == 1
