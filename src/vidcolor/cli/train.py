"""`vidcolor train [overrides]`: fit the color bins if needed, then train the embedding net by colorization.

Hydra config: conf/train.yaml (groups data, model, trainer, logger, callbacks, experiment, launcher).
Everything is written under the run dir (paths.output_dir): centroids.npy, checkpoints/, csv/.
"""

# Function-local imports: the training library (the data module, the Lightning module, the callbacks) loads only
# when the command runs; torch and Hydra are imported at the top (Lightning's trainer needs both).

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from vidcolor.cli import hydra_command
from vidcolor.errors import InputError, Interrupted
from vidcolor.io.atomic import writable_dir

log = logging.getLogger(__name__)


def _is_rank_zero() -> bool:
    # before the Trainer exists: torchrun / Lightning's DDP children set RANK, SLURM tasks SLURM_PROCID
    for var in ("RANK", "SLURM_PROCID", "LOCAL_RANK"):
        if var in os.environ:
            return int(os.environ[var]) == 0
    return True


def ensure_centroids(cfg: DictConfig, resumed: dict | None = None) -> Path:
    """The centroids file `colors.path`: used if present; else taken from the resumed checkpoint (`resumed`, its
    dict when the caller has read it, else read from ``cfg.ckpt_path``), else fitted by k-means on the training
    videos (rank 0 only; other ranks wait for it). Saved atomically."""
    from vidcolor.checkpoint import centroids_of, check_resumable
    from vidcolor.data.color import save_centroids

    path = Path(cfg.colors.path)
    if path.is_file():
        return path
    if not _is_rank_zero():
        deadline = time.monotonic() + float(cfg.colors.get("wait_sec", 3600))
        while not path.is_file():
            if time.monotonic() > deadline:
                raise InputError(
                    f"{path}: rank 0 did not write the color centroids in time; fit them first "
                    "with `vidcolor fit-colors` and pass colors.path="
                )
            time.sleep(2)
        return path
    if cfg.get("ckpt_path"):  # resuming: keep the bins the run was trained with
        ckpt = resumed if resumed is not None else check_resumable(cfg.ckpt_path)  # data only
        log.info("centroids from %s -> %s", cfg.ckpt_path, path)
        return save_centroids(path, centroids_of(ckpt))
    from vidcolor.data.bins import fit_colors_from_videos

    log.info("fitting %d color bins on %s -> %s", cfg.colors.k, cfg.data.root, path)
    fit = cfg.colors.get("fit")
    fit_kwargs = OmegaConf.to_container(fit, resolve=True) if fit is not None else {}
    centroids = fit_colors_from_videos(cfg.data.root, cfg.colors.k, **fit_kwargs)
    return save_centroids(path, centroids)


def _instantiate_all(group: DictConfig | None) -> list:
    """Instantiate every entry of a dict of configs (callbacks, loggers), skipping null entries."""
    if not group:
        return []
    return [hydra.utils.instantiate(c) for c in group.values() if c is not None and "_target_" in c]


def train(cfg: DictConfig) -> dict[str, float]:
    """Train as configured; returns the last logged metrics. Library entry point (tests call it directly)."""
    import lightning as L

    from vidcolor.checkpoint import check_resumable, check_same_model
    from vidcolor.lit.callbacks import DataCounts
    from vidcolor.lit.checkpointing import AtomicCheckpointIO
    from vidcolor.lit.speed import DeviceSpeed

    # before any work: one line for a missing, garbage, foreign or crafted file
    resumed = check_resumable(cfg.ckpt_path) if cfg.get("ckpt_path") else None
    writable_dir(cfg.paths.output_dir)
    L.seed_everything(cfg.seed, workers=True)
    centroids_path = ensure_centroids(cfg, resumed)
    model = hydra.utils.instantiate(cfg.model, centroids_path=str(centroids_path))
    if resumed is not None:  # another architecture: the setting that differs, not 40 lines of state-dict sizes
        check_same_model(resumed, cfg.ckpt_path, model.net.config, model.state_dict())
    # ab targets on the net's grid, and the input the net takes (gray, or lab: model.net.input)
    datamodule = hydra.utils.instantiate(cfg.data, stride=model.net.stride, input=model.net.input_kind)
    callbacks = _instantiate_all(cfg.get("callbacks"))
    loggers = _instantiate_all(cfg.get("logger"))
    if not loggers:  # LearningRateMonitor refuses to run without a logger
        callbacks = [c for c in callbacks if not isinstance(c, L.pytorch.callbacks.LearningRateMonitor)]
    trainer_kwargs = {}
    if cfg.trainer.get("sync_batchnorm") and cfg.trainer.get("accelerator") == "cpu":
        log.warning(
            "trainer.sync_batchnorm ignored on CPU (torch's SyncBatchNorm needs GPUs): BatchNorm "
            "statistics stay per process"
        )
        trainer_kwargs["sync_batchnorm"] = False
    # trainer.speed (channels_last, compile) is no Trainer argument: a callback applies it to the net
    speed = cfg.trainer.get("speed")
    if speed:
        callbacks.append(DeviceSpeed(**OmegaConf.to_container(speed, resolve=True)))
    trainer_cfg = {key: value for key, value in cfg.trainer.items() if key != "speed"}
    trainer = hydra.utils.instantiate(
        trainer_cfg, callbacks=callbacks, logger=loggers or False, plugins=[AtomicCheckpointIO()], **trainer_kwargs
    )
    # weights_only: the resumed checkpoint is unpickled as data only (a crafted .ckpt cannot run code)
    try:
        trainer.fit(model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"), weights_only=True)
    except SystemExit:
        if trainer.interrupted:  # Lightning ends its Ctrl-C shutdown with sys.exit(1): say how to go on instead
            raise interrupted(trainer) from None
        raise
    # every_n_train_steps need not divide max_steps: leave the final state as last.ckpt too
    ckpt_cb = trainer.checkpoint_callback
    if ckpt_cb is not None and ckpt_cb.dirpath and not trainer.interrupted and trainer.global_step > 0:
        trainer.save_checkpoint(Path(ckpt_cb.dirpath) / "last.ckpt", weights_only=False)  # all of it: resumable
    if (counts := DataCounts.counts(trainer)) is not None:
        log.info(
            "done at step %d: %d training videos, %d skipped, %d clip decodes failed and were replaced",
            trainer.global_step,
            counts["train_videos"],
            counts["skipped_videos"],
            counts["decode_failures"],
        )
    return {k: float(v) for k, v in trainer.callback_metrics.items() if torch.as_tensor(v).numel() == 1}


def interrupted(trainer) -> Interrupted:
    """Ctrl-C during fit: where the run stopped and the checkpoint to resume from (if one was saved)."""
    cb = trainer.checkpoint_callback
    last = Path(cb.dirpath) / "last.ckpt" if cb is not None and cb.dirpath else None
    if last is not None and last.is_file():
        return Interrupted(f"interrupted at step {trainer.global_step}; resume with ckpt_path={last}")
    return Interrupted(f"interrupted at step {trainer.global_step}, before the first checkpoint; rerun to start again")


def objective(cfg: DictConfig) -> float | None:
    """`train`, returning the final training loss: the value a Hydra sweeper would optimise."""
    return train(cfg).get("train/loss")


main = hydra_command(objective, "train")


if __name__ == "__main__":
    main()
