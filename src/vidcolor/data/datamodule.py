"""`KineticsClips`: the training DataModule (random 4-frame 6 fps clips of unlabelled video, paper Sec. 3.4).

A batch is a dict (docs/INTERFACES.md): ``gray B T 1 H W`` float in [-1, 1], ``ab B T 2 h w`` float Lab ab at the
feature resolution (h = H / stride), ``video_idx B`` long (index into `train_videos` / `val_videos`); with
input="lab" (the net's ``model.net.input``, passed by `vidcolor train`) also ``lab B T 3 H W``. With
``color_on_device`` the loader's batch holds ``rgb B T 3 H W`` uint8 instead of gray and ab, which the
LightningModule makes on the device (`clips.tensors_from_rgb`) before the step sees the batch.

An epoch is `clips_per_epoch` random clips. Clip ``i`` of epoch ``e`` is drawn from ``rng([seed, e * clips_per_epoch
+ i])`` (see loader.EpochSampler), so the same seed gives the same clips with any number of workers, and each
epoch gives new ones. The loader's position is saved in checkpoints (loader.ResumableLoader): a resume at any step
continues with the clips of the uninterrupted run. The validation set is a fixed clip per held-out video, for
colorization previews.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from pathlib import Path

import lightning as L
from omegaconf import OmegaConf
from torch.utils.data import DataLoader

from vidcolor.data.clips import ClipDataset, clip_span_sec
from vidcolor.data.index import build_index, default_cache_path
from vidcolor.data.loader import EpochSampler, ResumableLoader, worker_init
from vidcolor.errors import InputError
from vidcolor.io.paths import input_path
from vidcolor.io.video import DEFAULT_FOLDER_FPS, VideoInfo

# How DataLoader workers start (None: the platform's default, fork on Linux). Spawn by default: when the workers of
# an epoch start, the training process already runs threads (gloo's and the TCP store's under DDP, OpenCV's and
# torch's pools); a forked worker inherits their locks in whatever state they were, and one found held is never
# released: the worker waits forever, and under DDP every rank with it (the likely cause of a rare DDP hang in CI,
# one rank waiting for its worker's batch, the other in the next collective).
START_METHODS = ("spawn", "forkserver", "fork", None)


def _stable_rank(name: str, seed: int) -> str:
    # a hash of the video's relative path, so the held-out videos do not change when others are added
    return hashlib.sha1(f"{seed}:{name}".encode()).hexdigest()


def _matches(info: VideoInfo, split_dir: Path, names: set[str]) -> bool:
    path = Path(info.path)
    rel = path.relative_to(split_dir).as_posix()
    return rel in names or path.name in names or path.stem in names


class KineticsClips(L.LightningDataModule):
    """Random clips of ``<root>/<split>/<class>/<video>``.

    Validation videos: ``val_split`` (a folder ``<root>/<val_split>``) if given; else ``val_videos`` (names:
    ``class/video.mp4``, ``video.mp4`` or ``video``) held out of the training split; else a fixed fraction
    ``val_fraction`` of the training videos (chosen by a hash of their path; 0 disables validation).
    ``exclude_videos`` (names as for ``val_videos``) are left out of training and validation alike, before the split:
    e.g. the davis-tune videos, so that settings chosen there are chosen on videos the model never saw.
    Loader workers (``num_workers`` > 0) start by ``multiprocessing_context``: spawn unless asked otherwise (see
    `START_METHODS`); the clips do not depend on it. ``prefetch_factor`` batches per worker are loaded ahead (None:
    PyTorch's 2), ``pin_memory`` pins them for a fast copy to a GPU.
    ``color_on_device``: the workers send uint8 RGB (``rgb B T 3 H W``) and the LightningModule makes ``gray`` and
    ``ab`` after the transfer (`ColorizationModule.on_after_batch_transfer`): the same batch, less work per clip
    on the CPU and a quarter of the bytes to copy.
    """

    def __init__(
        self,
        root: str,
        split: str = "train",
        val_split: str | None = None,
        val_fraction: float = 0.1,
        val_videos: Sequence[str] | None = None,
        num_frames: int = 4,
        fps: float = 6.0,
        size: int = 256,
        stride: int = 8,
        batch_size: int = 8,
        num_workers: int = 0,
        clips_per_epoch: int = 1000,
        val_clips_per_video: int = 1,
        seed: int = 0,
        augment: bool = False,
        persistent_workers: bool = False,
        pin_memory: bool = False,
        multiprocessing_context: str | None = "spawn",
        folder_fps: float = DEFAULT_FOLDER_FPS,
        cache_dir: str | None = None,
        max_retries: int = 10,
        target_shift: float = 0.0,
        target_scale: float = 0.0,
        photo_prob: float = 0.0,
        photo_shift: float = 0.05,
        photo_scale: float = 0.05,
        gray_jitter: float = 0.0,
        rescale: Sequence[float] | None = None,
        input: str = "gray",
        channel_dropout: float = 0.0,
        flow_teacher: str | None = None,
        layered_prob: float = 0.0,
        layered_photos: str | None = None,
        color_on_device: bool = False,
        prefetch_factor: int | None = None,
        exclude_videos: Sequence[str] | None = None,
    ):
        super().__init__()
        if multiprocessing_context not in START_METHODS:
            raise InputError(
                f"data.multiprocessing_context={multiprocessing_context}: must be one of "
                f"{', '.join(str(m) for m in START_METHODS)} (how loader workers start)"
            )
        self.save_hyperparameters()
        # Hydra passes lists as OmegaConf containers; checkpoints store these hyper-parameters and are read with
        # weights_only=True, which refuses them: keep plain data (rescale, val_videos, ...)
        for key, value in self.hparams.items():
            if OmegaConf.is_config(value):
                self.hparams[key] = OmegaConf.to_container(value, resolve=True)
        self.root = input_path(root)
        self.train_videos: list[VideoInfo] = []
        self.val_videos: list[VideoInfo] = []
        self.skipped: list[tuple[str, str]] = []
        self.train_set: ClipDataset | None = None
        self.val_set: ClipDataset | None = None

    # ------------------------------------------------------------------------------------------ index / split

    @property
    def num_skipped(self) -> int:
        """Videos left out of the index (corrupt, empty, too short), for logging."""
        return len(self.skipped)

    @property
    def num_decode_failures(self) -> int:
        """Clip decodes that failed at load time and were replaced by another video (all workers)."""
        return sum(ds.num_failures for ds in (self.train_set, self.val_set) if ds is not None)

    def _index(self, split: str):
        split_dir = self.root / split
        if not split_dir.is_dir():
            raise InputError(f"{split_dir}: no such split folder; expected <root>/<split>/<class>/<video>")
        hp = self.hparams
        cache = default_cache_path(self.root, hp.cache_dir)
        return build_index(split_dir, clip_span_sec(hp.num_frames, hp.fps), hp.folder_fps, cache)

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is not None:
            return  # the index is built once per process
        hp = self.hparams
        index = self._index(hp.split)
        self.skipped = list(index.skipped)
        videos = index.videos
        split_dir = (self.root / hp.split).resolve()
        if hp.exclude_videos:
            names = {str(n) for n in hp.exclude_videos}
            found = {n for n in names if any(_matches(v, split_dir, {n}) for v in videos)}
            if found != names:
                raise InputError(
                    f"{split_dir}: data.exclude_videos names {sorted(names - found)}, which it does not "
                    "hold (names: class/video.mp4, video.mp4 or video)"
                )
            videos = [v for v in videos if not _matches(v, split_dir, names)]
        if hp.val_split is not None:
            val_index = self._index(hp.val_split)
            self.skipped += val_index.skipped
            train, val = videos, val_index.videos
        elif hp.val_videos:
            names = set(hp.val_videos)
            val = [v for v in videos if _matches(v, split_dir, names)]
            if not val:
                raise InputError(f"{split_dir}: none of val_videos {sorted(names)} found; use class/video names")
            train = [v for v in videos if v not in val]
        else:
            n_val = 0 if hp.val_fraction <= 0 or len(videos) < 2 else max(1, math.ceil(hp.val_fraction * len(videos)))
            n_val = min(n_val, len(videos) - 1)
            ranked = sorted(videos, key=lambda v: _stable_rank(Path(v.path).relative_to(split_dir).as_posix(), hp.seed))
            held = {v.path for v in ranked[:n_val]}
            train = [v for v in videos if v.path not in held]
            val = [v for v in videos if v.path in held]
        if not train:
            raise InputError(
                f"{split_dir}: no usable training videos ({len(self.skipped)} skipped); "
                "check the folder layout <root>/<split>/<class>/<video>"
            )
        self.train_videos, self.val_videos = train, val
        common = dict(
            num_frames=hp.num_frames,
            fps=hp.fps,
            size=hp.size,
            stride=hp.stride,
            seed=hp.seed,
            folder_fps=hp.folder_fps,
            max_retries=hp.max_retries,
            input=hp.input,
            color_on_device=hp.color_on_device,
        )
        # recipe options (all off in the paper): the target's own crop, clips made from one frame under known motion
        recipe = dict(
            target_shift=hp.target_shift,
            target_scale=hp.target_scale,
            photo_prob=hp.photo_prob,
            photo_shift=hp.photo_shift,
            photo_scale=hp.photo_scale,
            gray_jitter=hp.gray_jitter,
            rescale=hp.rescale,
            channel_dropout=hp.channel_dropout,
            flow_teacher=hp.flow_teacher,
            layered_prob=hp.layered_prob,
            layered_photos=hp.layered_photos,
        )
        self.train_set = ClipDataset(train, hp.clips_per_epoch, augment=hp.augment, order="random", **common, **recipe)
        if val:
            self.val_set = ClipDataset(val, len(val) * hp.val_clips_per_video, augment=False, order="cycle", **common)

    # ------------------------------------------------------------------------------------------ loaders

    def _loader(self, dataset, loader_cls=DataLoader, **kwargs) -> DataLoader:
        hp = self.hparams
        # the worker options: DataLoader refuses persistent workers and a start method without workers
        workers = (
            dict(
                persistent_workers=hp.persistent_workers,
                worker_init_fn=worker_init,
                multiprocessing_context=hp.multiprocessing_context,
                prefetch_factor=hp.prefetch_factor,
            )
            if hp.num_workers > 0
            else {}
        )
        return loader_cls(
            dataset,
            batch_size=hp.batch_size,
            shuffle=False,
            num_workers=hp.num_workers,
            pin_memory=hp.pin_memory,
            **workers,
            **kwargs,
        )

    def _batches_done(self) -> int | None:
        """Training batches consumed so far (the resume position), from the attached trainer."""
        trainer = self.trainer
        return None if trainer is None else trainer.global_step * trainer.accumulate_grad_batches

    def train_dataloader(self) -> ResumableLoader:
        """Random clips in a resumable order: a checkpoint written at any step resumes with the clips that the
        uninterrupted run would have seen (`loader.ResumableLoader`; under DDP each rank its own share)."""
        self.setup("fit")
        # drop a ragged last batch (BatchNorm on a batch of one fails), unless an epoch is smaller than a batch
        drop_last = self.hparams.clips_per_epoch >= self.hparams.batch_size
        return self._loader(
            self.train_set,
            ResumableLoader,
            sampler=EpochSampler(self.hparams.clips_per_epoch),
            drop_last=drop_last,
            batches_done=self._batches_done,
        )

    def val_dataloader(self):
        self.setup("validate")
        return self._loader(self.val_set) if self.val_set is not None else []
