"""Tracking validation during training: DAVIS J&F and JHMDB PCK, through the ONE shared propagator.

Each callback takes the module's live embedding net (eval mode, no grad), tracks a configured subset, and logs
``val/davis/{J,F,JF}`` or ``val/jhmdb/pck@0.1``, ``@0.2``. Under DDP every rank tracks its share of the
sequences (``seqs[rank::world]``) and the torchmetrics states merge the shares, so the figure equals a
single-process run.
"""

# Function-local imports: the adaptation (torch's optimizers), the datasets and metrics only when a validation
# callback is set up or runs.

from __future__ import annotations

import logging
from collections.abc import Sequence

import lightning.pytorch as pl
import numpy as np
import torch

from vidcolor.io import jhmdb
from vidcolor.io.jhmdb import NUM_JOINTS
from vidcolor.tasks.trackers import keypoint_tracker, segment_tracker

log = logging.getLogger(__name__)


def rank_share(items: list, trainer: pl.Trainer) -> list:
    return items[trainer.global_rank :: max(1, trainer.world_size)]


def _metric_device(net) -> torch.device:
    """Where the metric states live: the net's device (NCCL gathers from there), CPU for MPS (no float64)."""
    device = next(net.parameters()).device
    return torch.device("cpu") if device.type == "mps" else device


class DataCounts(pl.Callback):
    """Says what the training data really was: videos used / skipped at the start, and at every epoch end logs
    ``data/skipped_videos`` and ``data/decode_failures`` (clips replaced by another video) next to the losses."""

    @staticmethod
    def counts(trainer) -> dict[str, int] | None:
        dm = getattr(trainer, "datamodule", None)
        if dm is None or not hasattr(dm, "num_skipped"):
            return None
        return {
            "train_videos": len(dm.train_videos),
            "val_videos": len(dm.val_videos),
            "skipped_videos": dm.num_skipped,
            "decode_failures": dm.num_decode_failures,
        }

    def on_train_start(self, trainer, pl_module) -> None:
        if (c := self.counts(trainer)) is not None:
            log.info(
                "data: %d training videos, %d validation videos, %d skipped (unreadable or too short)",
                c["train_videos"],
                c["val_videos"],
                c["skipped_videos"],
            )

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        if (c := self.counts(trainer)) is not None:
            pl_module.log("data/skipped_videos", float(c["skipped_videos"]), rank_zero_only=True)
            pl_module.log("data/decode_failures", float(c["decode_failures"]), rank_zero_only=True)


class _TrackingValidation(pl.Callback):
    """adapt (None: off): `vidcolor.adapt.Adaptation` fields (conf/adapt/); each rank adapts a copy of the net to
    each of its own sequences (its `rank_share`) with the run's color bins."""

    def __init__(
        self,
        propagator,
        every_n_epochs: int = 1,
        max_frames: int | None = None,
        on_start: bool = False,
        adapt: dict | None = None,
    ):
        from vidcolor.adapt import as_adaptation

        self.propagator = propagator
        self.adaptation = as_adaptation(dict(adapt) if adapt else None)
        self.every_n_epochs = every_n_epochs
        self.max_frames = max_frames
        self.on_start = on_start
        self._data = None

    def _due(self, trainer: pl.Trainer) -> bool:
        return not trainer.sanity_checking and (trainer.current_epoch + 1) % self.every_n_epochs == 0

    def on_train_start(self, trainer, pl_module) -> None:
        if self.on_start:  # the step-0 (random-init) reference point on the same plot
            self._validate(trainer, pl_module)

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        if self._due(trainer):
            self._validate(trainer, pl_module)

    def _validate(self, trainer, pl_module) -> None:
        net = pl_module.net
        was_training = net.training
        net.eval()
        try:
            with torch.no_grad():
                figures = self.evaluate(net, trainer)
        finally:
            net.train(was_training)
        for key, value in figures.items():
            pl_module.log(key, float(value), rank_zero_only=True)
        log.info("step %d: %s", trainer.global_step, ", ".join(f"{k} {float(v):.4f}" for k, v in figures.items()))

    def evaluate(self, net, trainer) -> dict:
        raise NotImplementedError


class DavisValidation(_TrackingValidation):
    """J&F on a DAVIS root (a subset of sequences, optionally the first `max_frames` frames)."""

    def __init__(self, root: str, propagator, sequences: Sequence[str] | None = None, split: str = "val", **kw):
        super().__init__(propagator, **kw)
        self.root, self.sequences, self.split = root, sequences, split

    def _load(self):
        from vidcolor.io.davis import DavisRoot

        if self._data is None:
            root = DavisRoot(self.root)
            seqs = list(self.sequences) if self.sequences else root.sequences(self.split)
            self._data = []
            for seq in seqs:
                frames, (masks, void) = root.read_frames(seq), root.read_annotations(seq)
                n = self.max_frames
                self._data.append((seq, frames[:n], masks[:n], void[:n]))
        return self._data

    def evaluate(self, net, trainer) -> dict:
        from vidcolor.metrics.davis import DavisJF

        tracker = segment_tracker(
            "pointer",
            self.propagator,
            net,
            adaptation=self.adaptation,
            centroids=getattr(getattr(trainer, "lightning_module", None), "centroids", None),
        )
        metric = DavisJF().to(_metric_device(net))  # a rank with no sequence still joins the DDP gather
        for _, frames, masks, void in rank_share(self._load(), trainer):
            metric.update(masks, np.asarray(tracker(frames, masks[0])), void)
        scores = metric.compute()
        return {"val/davis/J": scores["J-Mean"], "val/davis/F": scores["F-Mean"], "val/davis/JF": scores["J&F-Mean"]}


class JhmdbValidation(_TrackingValidation):
    """PCK@0.1 and @0.2 (protocol named in the config, CRW's by default) on JHMDB videos."""

    def __init__(
        self,
        root: str,
        propagator,
        videos: Sequence[str] | None = None,
        protocol: str = "crw",
        keypoints: dict | None = None,
        **kw,
    ):
        super().__init__(propagator, **kw)
        self.root, self.videos, self.protocol, self.keypoints = root, videos, protocol, dict(keypoints or {})

    def _load(self):
        if self._data is None:
            refs = list(self.videos) if self.videos else jhmdb.list_videos(self.root)
            self._data = [jhmdb.read_sample(self.root, ref) for ref in refs]
        return self._data

    def evaluate(self, net, trainer) -> dict:
        from vidcolor.metrics.pck import PCK

        tracker = keypoint_tracker(
            "pointer",
            self.propagator,
            net,
            self.keypoints,
            adaptation=self.adaptation,
            centroids=getattr(getattr(trainer, "lightning_module", None), "centroids", None),
        )
        # made before the loop so a rank with no video still joins the DDP reduction
        metric = PCK(num_joints=NUM_JOINTS, protocol=self.protocol).to(_metric_device(net))
        for sample in rank_share(self._load(), trainer):
            frames, kps, vis = sample.frames, sample.keypoints, sample.visible
            if self.max_frames:
                frames, kps, vis = frames[: self.max_frames], kps[: self.max_frames], vis[: self.max_frames]
            metric.update(tracker(frames, kps[0], vis[0]), kps, vis)
        scores = metric.compute()
        return {"val/jhmdb/pck@0.1": scores["pck@0.1"], "val/jhmdb/pck@0.2": scores["pck@0.2"]}
