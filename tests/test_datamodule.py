"""data/datamodule.py: KineticsClips on synthetic roots and on the real kinetics-mini sample."""

from __future__ import annotations

import warnings

import pytest
import torch
from synthetic import make_corrupt_video, make_kinetics_root, make_short_video

from vidcolor.data.datamodule import KineticsClips
from vidcolor.data.index import SkippedVideoWarning
from vidcolor.errors import InputError


def _first_batch(dm: KineticsClips) -> dict:
    return next(iter(dm.train_dataloader()))


def _check_batch(batch, b, t, size, stride):
    assert set(batch) == {"gray", "ab", "video_idx"}
    assert batch["gray"].shape == (b, t, 1, size, size) and batch["gray"].dtype == torch.float32
    assert batch["ab"].shape == (b, t, 2, size // stride, size // stride) and batch["ab"].dtype == torch.float32
    assert batch["video_idx"].shape == (b,) and batch["video_idx"].dtype == torch.long
    assert batch["gray"].min() >= -1 and batch["gray"].max() <= 1
    assert batch["ab"].abs().max() <= 128


@pytest.fixture(scope="module")
def synth_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("kin")
    make_kinetics_root(root, num_videos=6, num_frames=24, fps=24.0, size=48)
    make_corrupt_video(root / "train" / "a" / "corrupt.mp4")
    make_short_video(root / "train" / "b" / "short.mp4")
    return root


def _dm(root, tmp_path, **kw):
    args = dict(size=32, stride=8, batch_size=2, clips_per_epoch=4, cache_dir=str(tmp_path / "cache"))
    args.update(kw)
    return KineticsClips(str(root), **args)


def test_skipped_counted_and_split(synth_root, tmp_path):
    dm = _dm(synth_root, tmp_path, val_fraction=0.34)
    with pytest.warns(SkippedVideoWarning) as record:
        dm.setup("fit")
    assert dm.num_skipped == 2 and len([w for w in record if w.category is SkippedVideoWarning]) == 2
    assert len(dm.val_videos) == 3 and len(dm.train_videos) == 3
    assert not {v.path for v in dm.val_videos} & {v.path for v in dm.train_videos}
    _check_batch(_first_batch(dm), 2, 4, 32, 8)
    val = next(iter(dm.val_dataloader()))
    _check_batch(val, 2, 4, 32, 8)
    again = next(iter(dm.val_dataloader()))
    assert torch.equal(val["gray"], again["gray"])  # the preview set is fixed


def test_named_val_videos_and_val_split(synth_root, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SkippedVideoWarning)
        dm = _dm(synth_root, tmp_path, val_videos=["a/v00.mp4", "v03"])
        dm.setup()
        assert sorted(v.path.rsplit("/", 1)[-1] for v in dm.val_videos) == ["v00.mp4", "v03.mp4"]
        assert len(dm.train_videos) == 4
        with pytest.raises(InputError, match="val_videos"):
            _dm(synth_root, tmp_path, val_videos=["nope"]).setup()
        dm = _dm(synth_root, tmp_path, val_split="train", val_fraction=0.0)
        dm.setup()
        assert len(dm.val_videos) == len(dm.train_videos) == 6
        with pytest.raises(InputError, match="missing"):
            _dm(synth_root, tmp_path, val_split="missing").setup()
    with pytest.raises(InputError, match="multiprocessing_context=thread"):
        _dm(synth_root, tmp_path, multiprocessing_context="thread")


def test_same_seed_same_clips_new_epoch_new_clips(synth_root, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SkippedVideoWarning)
        a, b, c = (_dm(synth_root, tmp_path, seed=s, val_fraction=0) for s in (1, 1, 2))
        loader = a.train_dataloader()
        epoch0 = [x["gray"] for x in loader]
        epoch1 = [x["gray"] for x in loader]  # the sampler advances its epoch
        same = [x["gray"] for x in b.train_dataloader()]
        other = [x["gray"] for x in c.train_dataloader()]
    assert all(torch.equal(x, y) for x, y in zip(epoch0, same))
    assert not all(torch.equal(x, y) for x, y in zip(epoch0, epoch1))
    assert not all(torch.equal(x, y) for x, y in zip(epoch0, other))
    loader.sampler.seek(0)  # epoch 0 again is the same clips
    assert all(torch.equal(x["gray"], y) for x, y in zip(loader, epoch0))


@pytest.mark.shared_data
def test_real_data_batches_workers_agree(kinetics_root, tmp_path):
    """Real kinetics-mini (H.264 854x480, mpeg4 avi, small clips): shapes, ranges; 0 and 2 workers give the same."""
    kw = dict(size=64, batch_size=3, clips_per_epoch=6, seed=5)
    dm0 = _dm(kinetics_root, tmp_path, num_workers=0, **kw)
    batches0 = list(dm0.train_dataloader())
    assert dm0.num_skipped == 0 and len(dm0.train_videos) + len(dm0.val_videos) == 36
    dm2 = _dm(kinetics_root, tmp_path, num_workers=2, **kw)
    loader2 = dm2.train_dataloader()
    assert loader2.multiprocessing_context.get_start_method() == "spawn"  # the default (START_METHODS)
    batches2 = list(loader2)
    assert len(batches0) == len(batches2) == 2
    for x, y in zip(batches0, batches2):
        _check_batch(x, 3, 4, 64, 8)
        assert all(torch.equal(x[k], y[k]) for k in x)
    ab = torch.cat([x["ab"] for x in batches0])
    assert ab.abs().max() > 10 and ab.std() > 1  # real colors, not gray
    gray = torch.cat([x["gray"] for x in batches0])
    assert gray.std() > 0.1 and dm0.num_decode_failures == 0


@pytest.mark.shared_data
def test_real_data_default_size(kinetics_root, tmp_path):
    dm = _dm(kinetics_root, tmp_path, size=256, batch_size=1, clips_per_epoch=1)
    batch = _first_batch(dm)
    _check_batch(batch, 1, 4, 256, 8)
    assert batch["ab"].shape[-2:] == (32, 32)


def test_lightning_fit_sets_epochs(synth_root, tmp_path):
    """Under a Trainer, each epoch gets new clips (the sampler advances its own epoch)."""
    import lightning as L

    seen = []

    class Probe(L.LightningModule):
        def __init__(self):
            super().__init__()
            self.w = torch.nn.Parameter(torch.zeros(()))

        def training_step(self, batch, _):
            seen.append((self.current_epoch, batch["gray"].sum().item()))
            return (self.w - batch["gray"].mean()) ** 2

        def configure_optimizers(self):
            return torch.optim.SGD(self.parameters(), lr=0.0)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dm = _dm(synth_root, tmp_path, val_fraction=0, clips_per_epoch=2)
        trainer = L.Trainer(
            max_epochs=2,
            accelerator="cpu",
            logger=False,
            enable_checkpointing=False,
            enable_progress_bar=False,
            enable_model_summary=False,
        )
        trainer.fit(Probe(), datamodule=dm)
    assert [e for e, _ in seen] == [0, 1] and seen[0][1] != seen[1][1]


def test_recipe_lists_from_hydra_are_stored_as_plain_data(synth_root, tmp_path):
    """A checkpoint stores the datamodule's hyper-parameters and is read with weights_only=True: an OmegaConf
    ListConfig (how Hydra passes data.rescale=[a,b]) in them would make the checkpoint unreadable."""
    import io

    from omegaconf import OmegaConf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SkippedVideoWarning)
        dm = _dm(
            synth_root,
            tmp_path,
            rescale=OmegaConf.create([32, 40]),
            augment=True,
            val_videos=OmegaConf.create(["a/v00.mp4"]),
        )
        batch = _first_batch(dm)
    assert type(dm.hparams.rescale) is list and dm.train_set.rescale == (32.0, 40.0)
    assert type(dm.hparams.val_videos) is list and len(dm.val_videos) == 1
    assert batch["gray"].shape == (2, 4, 1, 32, 32)
    buf = io.BytesIO()
    torch.save({"datamodule_hyper_parameters": dict(dm.hparams)}, buf)
    buf.seek(0)
    stored = torch.load(buf, weights_only=True)["datamodule_hyper_parameters"]
    assert stored["rescale"] == [32, 40] and stored["val_videos"] == ["a/v00.mp4"]
