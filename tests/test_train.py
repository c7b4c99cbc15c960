"""Training wiring: Hydra configs compose, resume continues exactly, checkpoints load without the training config."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from torch.utils.data import DataLoader, Dataset

from vidcolor.checkpoint import centroids_of, load_checkpoint, random_embedder
from vidcolor.cli.train import train
from vidcolor.config import compose
from vidcolor.errors import CheckpointError
from vidcolor.model.embed import EmbeddingNet

ROOT = Path(__file__).resolve().parents[1]


class _Clips(Dataset):
    """Deterministic stand-in clips: item i -> gray 4 1 32 32 in [-1, 1], ab 4 2 4 4."""

    def __len__(self):
        return 8

    def __getitem__(self, i):
        g = torch.Generator().manual_seed(i)
        return {
            "gray": torch.rand(4, 1, 32, 32, generator=g) * 2 - 1,
            "ab": torch.randn(4, 2, 4, 4, generator=g) * 40,
            "video_idx": torch.tensor(i),
        }


class SyntheticClips(L.LightningDataModule):
    def __init__(self, root=None, batch_size=2, **_):
        super().__init__()
        self.batch_size = batch_size

    def train_dataloader(self):
        return DataLoader(_Clips(), batch_size=self.batch_size, shuffle=False)

    def val_dataloader(self):
        return DataLoader(_Clips(), batch_size=4)


def compose_train(overrides: list[str], hydra_cfg: bool = False):
    # paths.root_dir defaults to Hydra's runtime cwd, which only exists inside a Hydra run
    return compose("train", overrides=[f"paths.root_dir={ROOT}", *overrides], return_hydra_config=hydra_cfg)


def tiny_overrides(out: Path, centroids: Path, steps: int, extra=()) -> list[str]:
    return [
        f"paths.output_dir={out}",
        f"colors.path={centroids}",
        f"data._target_={__name__}.SyntheticClips",
        "model.net.dim=8",
        "model.net.backbone_channels=8",
        "model.net.head_channels=8",
        "model.optimizer.lr=0.01",
        "model.scheduler.milestones=[3]",
        f"trainer.max_steps={steps}",
        "trainer.log_every_n_steps=1",
        "+trainer.enable_progress_bar=false",
        "+trainer.enable_model_summary=false",
        "trainer.deterministic=true",
        "trainer.check_val_every_n_epoch=100",
        "~callbacks.progress_bar",
        "~callbacks.snapshots",
        "callbacks.model_checkpoint.every_n_train_steps=2",
        "seed=3",
        *extra,
    ]


@pytest.fixture()
def centroids_file(tmp_path):
    from vidcolor.data.color import save_centroids

    rng = np.random.default_rng(0)
    return save_centroids(tmp_path / "centroids.npy", rng.normal(0, 40, (16, 2)).astype(np.float32))


def test_experiments_compose():
    paper = compose_train(["experiment=paper"])
    assert paper.trainer.max_steps == 400000 and paper.data.batch_size == 32 and paper.data.size == 256
    assert paper.model.optimizer.lr == 1e-3 and list(paper.model.scheduler.milestones) == [60000]
    assert paper.model.scheduler.gamma == 0.1 and paper.trainer.accelerator == "gpu"
    assert paper.model.num_colors == 16 and paper.model.reference_frames == 3
    # every recipe option of the tracking study is off in the paper's setting
    assert paper.data.target_shift == 0 and paper.data.target_scale == 0 and paper.data.photo_prob == 0
    assert paper.data.gray_jitter == 0 and paper.data.rescale is None and paper.model.match_weight == 0
    assert not paper.data.augment and paper.model.net.coords and paper.model.radius is None
    assert paper.model.objective == "pointer" and paper.model.temperature == 1.0
    assert paper.model.net.stride == 8 and paper.model.net.input == "gray" and paper.data.channel_dropout == 0
    assert paper.data.flow_teacher is None  # no flow-taught matches: the paper's pure colorization
    assert paper.data.layered_prob == 0  # no layered synthetic clips
    track = compose_train(["experiment=cpu_track"])  # the shipped model's recipe: cpu_emerge + the study's changes
    assert track.data.target_shift > 0 and track.data.photo_prob > 0 and not track.model.net.coords
    assert track.model.match_weight > 0 and not track.model.net.temporal
    assert track.data.size == 256 and track.model.net.backbone_channels == 64
    smoke = compose_train(["experiment=cpu_smoke"])
    assert smoke.trainer.accelerator == "cpu" and smoke.data.size == 128 and smoke.data.batch_size == 2
    assert smoke.data.root.endswith("kinetics-mini")
    ddp = compose_train(["trainer=ddp", "trainer.num_nodes=2", "trainer.precision=bf16-mixed"])
    assert ddp.trainer.strategy == "ddp" and ddp.trainer.num_nodes == 2 and ddp.trainer.sync_batchnorm
    slurm = compose_train(["trainer=ddp", "trainer.num_nodes=2", "launcher=submitit_slurm"], hydra_cfg=True)
    assert slurm.hydra.launcher._target_.endswith("SlurmLauncher")
    launcher = OmegaConf.to_container(slurm, resolve=False)["hydra"]["launcher"]
    assert launcher["nodes"] == "${trainer.num_nodes}" and launcher["tasks_per_node"] == "${trainer.devices}"


def test_model_config_instantiates_paper_net(centroids_file):
    import hydra

    cfg = compose_train([f"colors.path={centroids_file}", "paths.output_dir=."])
    module = hydra.utils.instantiate(cfg.model)
    assert module.net.config == EmbeddingNet().config
    opt = module.optimizer_factory(params=module.parameters())
    sched = module.scheduler_factory(optimizer=opt)
    assert isinstance(opt, torch.optim.Adam) and opt.param_groups[0]["lr"] == 1e-3
    assert isinstance(sched, torch.optim.lr_scheduler.MultiStepLR) and module.scheduler_interval == "step"
    assert torch.equal(module.centroids, torch.from_numpy(np.load(centroids_file)))


def _ckpt(path):
    return torch.load(path, map_location="cpu", weights_only=False)


def assert_same(a, b, where=""):
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_resume_continues_exactly(tmp_path, centroids_file):
    """6 steps straight == 3 steps, stop mid-epoch, resume from last.ckpt in a new run dir, 3 more (weights, Adam,
    lr)."""
    straight = tmp_path / "straight"
    train(compose_train(tiny_overrides(straight, centroids_file, 6, ["~logger"])))  # also: no logger at all
    first = tmp_path / "first"
    train(compose_train(tiny_overrides(first, centroids_file, 3, ["~logger"])))  # stops mid-epoch (4 batches)
    assert _ckpt(first / "checkpoints" / "last.ckpt")["global_step"] == 3
    resumed = tmp_path / "resumed"  # no centroids file here: taken from the checkpoint
    metrics = train(
        compose_train(
            tiny_overrides(resumed, resumed / "centroids.npy", 6, [f"ckpt_path={first / 'checkpoints' / 'last.ckpt'}"])
        )
    )
    assert np.isfinite(metrics["train/loss"])
    a, b = _ckpt(straight / "checkpoints" / "last.ckpt"), _ckpt(resumed / "checkpoints" / "last.ckpt")
    assert a["global_step"] == b["global_step"] == 6
    assert_same(a["state_dict"], b["state_dict"], "state_dict")
    assert_same(a["optimizer_states"], b["optimizer_states"], "optimizer")
    assert_same(a["lr_schedulers"], b["lr_schedulers"], "scheduler")
    assert a["lr_schedulers"][0]["last_epoch"] == 6  # stepped per iteration, milestone 3 passed
    assert b["optimizer_states"][0]["param_groups"][0]["lr"] == pytest.approx(1e-3)
    assert np.array_equal(np.load(resumed / "centroids.npy"), np.load(centroids_file))
    assert not list((resumed / "checkpoints").glob(".*tmp*"))  # atomic writes leave no temporaries

    # the checkpoint alone rebuilds the net (no training config), in eval mode, with the same weights
    loaded = load_checkpoint(resumed / "checkpoints" / "last.ckpt")
    assert not loaded.net.training and loaded.net.config["backbone_channels"] == 8
    assert torch.equal(loaded.centroids, torch.from_numpy(np.load(centroids_file)))
    meta = loaded.config
    assert meta["input_normalisation"] == "L/50-1" and meta["stride"] == 8 and meta["num_colors"] == 16
    assert meta["model"] == loaded.net.config and "version" in meta and "git_commit" in meta
    weights = {k[4:]: v for k, v in b["state_dict"].items() if k.startswith("net.")}
    assert_same(loaded.net.state_dict(), weights, "net")


def test_checkpoint_errors(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "missing.ckpt")
    garbage = tmp_path / "garbage.ckpt"
    garbage.write_bytes(b"this is not a checkpoint at all\n" * 10)
    with pytest.raises(CheckpointError, match="garbage.ckpt.*not a readable torch checkpoint"):
        load_checkpoint(garbage)
    partial = tmp_path / "partial.ckpt"
    torch.save({"state_dict": {}}, partial)
    with pytest.raises(CheckpointError, match="lacks centroids, model config"):
        load_checkpoint(partial)
    wrong = tmp_path / "wrong.ckpt"
    torch.save(
        {
            "state_dict": {"net.x": torch.zeros(1)},
            "centroids": torch.zeros(16, 2),
            "vidcolor": {"model": {"dim": 8, "backbone_channels": 8, "head_channels": 8}},
        },
        wrong,
    )
    with pytest.raises(CheckpointError, match="weights do not match"):
        load_checkpoint(wrong)
    for bad in (garbage, partial, wrong):  # one line each
        with pytest.raises(CheckpointError) as err:
            load_checkpoint(bad)
        assert "\n" not in str(err.value)


def test_random_embedder_is_seeded():
    cfg = dict(dim=8, backbone_channels=8, head_channels=8)
    a, b, c = random_embedder(0, **cfg), random_embedder(0, **cfg), random_embedder(1, **cfg)
    assert not a.training
    assert_same(a.state_dict(), b.state_dict())
    assert not torch.equal(a.head.embed.weight, c.head.embed.weight)


def test_fits_centroids_when_missing(tmp_path, monkeypatch):
    """No centroids file: fit_colors_from_videos(data.root, k) is called and its result saved in the run dir."""
    calls = []

    def fake_fit(root, k, **kw):
        calls.append((root, k, kw))
        return np.random.default_rng(1).normal(0, 40, (k, 2)).astype(np.float32)

    monkeypatch.setitem(sys.modules, "vidcolor.data.bins", types.SimpleNamespace(fit_colors_from_videos=fake_fit))
    out = tmp_path / "run"
    cfg = compose_train(tiny_overrides(out, out / "centroids.npy", 1, ["data.root=/videos", "+colors.fit.seed=5"]))
    train(cfg)
    assert calls == [("/videos", 16, {"seed": 5})]
    saved = np.load(out / "centroids.npy")
    assert saved.shape == (16, 2)
    assert np.array_equal(centroids_of(_ckpt(out / "checkpoints" / "last.ckpt")).numpy(), saved)


def test_atomic_checkpoint_io_keeps_old_file_on_failure(tmp_path, monkeypatch):
    """A save that dies half-way leaves the previous last.ckpt whole and no temporary behind."""
    from vidcolor.lit.checkpointing import AtomicCheckpointIO

    io = AtomicCheckpointIO()
    target = tmp_path / "last.ckpt"
    io.save_checkpoint({"global_step": 1}, target)
    real_save = torch.save

    def dying_save(obj, f, *a, **kw):
        Path(f).write_bytes(b"PK\x03\x04 half a checkpoint")
        raise KeyboardInterrupt  # the process is killed while writing

    monkeypatch.setattr(torch, "save", dying_save)
    with pytest.raises(KeyboardInterrupt):
        io.save_checkpoint({"global_step": 2}, target)
    monkeypatch.setattr(torch, "save", real_save)
    assert _ckpt(target)["global_step"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["last.ckpt"]


def test_module_rejects_wrong_number_of_centroids():
    from functools import partial

    from vidcolor.errors import InputError
    from vidcolor.lit.module import ColorizationModule

    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8)
    with pytest.raises(InputError, match="expected 16 x 2 centroids"):
        ColorizationModule(net, partial(torch.optim.Adam), centroids=torch.zeros(8, 2), num_colors=16)


class _PatchNet(torch.nn.Module):
    """A stand-in embedder whose embedding of a cell is its 8x8 pixels, unit-normalised and scaled: the pointer's
    arg-max then finds the same content exactly (cosine 1), wherever it moved."""

    stride = 8

    def forward(self, gray):  # B T 1 H W -> B T 64 h w
        b, t = gray.shape[:2]
        f = torch.nn.functional.pixel_unshuffle(gray.flatten(0, 1), 8)
        return (50 * torch.nn.functional.normalize(f, dim=1)).unflatten(0, (b, t))


class _PlaceNet(_PatchNet):
    """The "copy from the same place" shortcut: a cell's embedding is its position, whatever the content."""

    def forward(self, gray):
        b, t, _, H, W = gray.shape
        h, w = H // 8, W // 8
        f = 50 * torch.eye(h * w).reshape(h * w, h, w)
        return f.expand(b, t, -1, -1, -1)


def test_shift_probe_scores_a_matcher_right_and_the_position_shortcut_wrong():
    from vidcolor.lit.module import SHIFT_PROBE_CELLS, shift_probe

    gray = torch.rand(4, 1, 96, 96) * 2 - 1  # 4 frames: each gets one of the probe's shifts
    err, acc = shift_probe(_PatchNet(), gray)
    assert err.item() == 0.0 and acc.item() == 1.0
    err, acc = shift_probe(_PlaceNet(), gray)
    assert acc.item() == 0.0  # the argmax stays put: wrong by the shift at every position
    dists = [float(np.hypot(dy, dx)) for dy, dx in SHIFT_PROBE_CELLS]
    assert min(dists) - 1e-6 <= err.item() <= max(dists) + 1e-6


def test_module_logs_pointer_diagnostics(centroids_file):
    from functools import partial

    from vidcolor.lit.module import ColorizationModule

    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8)
    module = ColorizationModule(net, partial(torch.optim.Adam), centroids_path=str(centroids_file), radius=2)
    logged = {}
    module.log = lambda name, value, **kw: logged.__setitem__(name, float(value))
    g = torch.Generator().manual_seed(0)
    batch = {"gray": torch.rand(2, 4, 1, 96, 96, generator=g) * 2 - 1, "ab": torch.randn(2, 4, 2, 12, 12) * 40}
    module.validation_step(batch, 0)
    assert {"val/loss", "val/acc", "val/perplexity", "val/shift_err_cells", "val/shift_acc"} <= set(logged)
    assert 1.0 <= logged["val/perplexity"] <= 144  # of the 12 x 12 grid's positions
    assert module.criterion.radius == 2
    with pytest.raises(Exception, match="radius"):
        ColorizationModule(net, partial(torch.optim.Adam), centroids_path=str(centroids_file), radius=-1)


def test_lab_net_is_fed_the_lab_input_of_the_batch(centroids_file):
    from functools import partial

    from vidcolor.errors import InputError
    from vidcolor.lit.module import ColorizationModule

    torch.manual_seed(0)
    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8, input="lab")
    module = ColorizationModule(net, partial(torch.optim.Adam), centroids_path=str(centroids_file))
    module.log = lambda *a, **k: None
    g = torch.Generator().manual_seed(0)
    batch = {"gray": torch.rand(2, 4, 1, 32, 32, generator=g) * 2 - 1, "ab": torch.randn(2, 4, 2, 4, 4) * 40}
    with pytest.raises(InputError, match="lab input"):
        module.training_step(batch, 0)  # a gray-only batch for a Lab net: one clear line
    batch["lab"] = torch.rand(2, 4, 3, 32, 32, generator=g) * 2 - 1
    loss = module.training_step(batch, 0)
    want = module.criterion(net(batch["lab"]), batch["ab"]).loss  # the net saw the lab tensor
    assert loss.item() == pytest.approx(want.item(), rel=1e-6)


def test_single_image_objective_is_per_frame_cross_entropy(centroids_file):
    from functools import partial

    from vidcolor.lit.module import ColorizationModule
    from vidcolor.model.loss import assign_bins

    torch.manual_seed(0)
    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8).eval()
    module = ColorizationModule(
        net, partial(torch.optim.Adam), centroids_path=str(centroids_file), objective="single_image"
    ).eval()
    batch = next(iter(DataLoader(_Clips(), batch_size=2)))
    out, emb = module._single_image(batch["gray"], batch["ab"])
    # by hand: frame (1, 2) alone through the net, the classifier, the cross-entropy of its own bins
    alone = net(batch["gray"][1:2, 2:3])[0, 0]  # D h w
    assert torch.allclose(emb[1, 2], alone, atol=1e-5)
    logits = module.classifier(emb.flatten(0, 1))  # B*T K h w
    bins = assign_bins(batch["ab"], module.centroids).flatten(0, 1)
    want = -torch.log_softmax(logits, 1).gather(1, bins[:, None]).mean()
    assert out.loss.item() == pytest.approx(want.item(), rel=1e-5)
    with pytest.raises(Exception, match="objective"):
        ColorizationModule(net, partial(torch.optim.Adam), centroids_path=str(centroids_file), objective="x")


def test_single_image_training_checkpoint_loads_as_an_embedder(tmp_path, centroids_file):
    cfg = compose_train(tiny_overrides(tmp_path / "run", centroids_file, 2, ["model.objective=single_image"]))
    train(cfg)
    loaded = load_checkpoint(tmp_path / "run" / "checkpoints" / "last.ckpt")
    assert isinstance(loaded.net, EmbeddingNet)  # the classifier stays behind; the net tracks as any other


def test_slim_checkpoint_keeps_what_inference_needs(tmp_path, centroids_file):
    from vidcolor.checkpoint import slim_checkpoint

    cfg = compose_train(tiny_overrides(tmp_path / "run", centroids_file, 2))
    train(cfg)
    full = tmp_path / "run" / "checkpoints" / "last.ckpt"
    slim = slim_checkpoint(full, tmp_path / "slim" / "model.ckpt", card={"trained_by": "test"})
    a, b = load_checkpoint(full), load_checkpoint(slim)
    assert torch.equal(a.centroids, b.centroids) and a.net.config == b.net.config
    assert all(torch.equal(x, y) for x, y in zip(a.net.state_dict().values(), b.net.state_dict().values()))
    raw = torch.load(slim, weights_only=True)  # plain data: loads with weights_only
    assert "optimizer_states" not in raw and raw["vidcolor"]["card"] == {"trained_by": "test"}
    assert raw["vidcolor"]["global_step"] == 2 and slim.stat().st_size < full.stat().st_size


def test_checkpoint_callbacks_may_share_a_period(tmp_path, centroids_file):
    """last.ckpt and the kept snapshots every 2 steps both (Lightning refuses two ModelCheckpoints with one
    state key), and a resume restores both callbacks' states."""
    over = [o for o in tiny_overrides(tmp_path / "run", centroids_file, 4, ["~logger"]) if o != "~callbacks.snapshots"]
    train(compose_train([*over, "callbacks.snapshots.every_n_train_steps=2"]))
    ckpts = tmp_path / "run" / "checkpoints"
    assert sorted(p.name for p in ckpts.iterdir()) == ["last.ckpt", "step_0000002.ckpt", "step_0000004.ckpt"]
    keys = [k for k in _ckpt(ckpts / "last.ckpt")["callbacks"] if "RoleCheckpoint" in k]
    assert len(keys) == 2 and any("snapshots" in k for k in keys)
    over6 = [o.replace("trainer.max_steps=4", "trainer.max_steps=6") for o in over]
    train(compose_train([*over6, "callbacks.snapshots.every_n_train_steps=2", f"ckpt_path={ckpts / 'last.ckpt'}"]))
    assert (ckpts / "step_0000006.ckpt").is_file() and _ckpt(ckpts / "last.ckpt")["global_step"] == 6


def test_resume_into_the_run_dir_keeps_writing_last_ckpt(tmp_path, centroids_file):
    """A resume whose checkpoint callback differs (here its period, part of Lightning's state key) still updates
    last.ckpt instead of starting a last-v1.ckpt beside a stale last.ckpt."""
    run = tmp_path / "run"
    train(compose_train(tiny_overrides(run, centroids_file, 2, ["~logger"])))
    ckpts = run / "checkpoints"
    again = [
        o.replace("every_n_train_steps=2", "every_n_train_steps=3")
        for o in tiny_overrides(run, centroids_file, 5, ["~logger", f"ckpt_path={ckpts / 'last.ckpt'}"])
    ]
    train(compose_train(again))
    assert sorted(p.name for p in ckpts.iterdir()) == ["last.ckpt"]
    assert _ckpt(ckpts / "last.ckpt")["global_step"] == 5
