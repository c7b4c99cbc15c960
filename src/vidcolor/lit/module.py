"""LightningModule: train the embedding net by colorization (Eq. 3), lightning-hydra-template style.

A batch is the datamodule's dict (docs/INTERFACES.md): ``gray B T 1 H W`` in [-1, 1], ``ab B T 2 h w``.
Checkpoints carry what inference needs (see `on_save_checkpoint`), so `vidcolor.checkpoint.load_checkpoint`
rebuilds the net with no training config.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Callable

import lightning as L
import torch

import vidcolor
from vidcolor.data.color import load_centroids
from vidcolor.errors import InputError
from vidcolor.loss import ColorizationLoss
from vidcolor.model.embed import EmbeddingNet

INPUT_NORMALISATION = "L/50-1"  # gray input = Lab L in [0, 100] mapped to [-1, 1] (data.color.gray_input)


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree this package runs from, if it is a git checkout."""
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None


class ColorizationModule(L.LightningModule):
    def __init__(self, net: EmbeddingNet, optimizer: Callable[..., torch.optim.Optimizer],
                 scheduler: Callable[..., Any] | None = None, centroids_path: str | None = None,
                 centroids: torch.Tensor | None = None, num_colors: int = 16, reference_frames: int = 3,
                 temperature: float = 1.0, scheduler_interval: str = "step"):
        """optimizer / scheduler: partials (Hydra ``_partial_: true``) completed in `configure_optimizers`.
        centroids (``K 2``) or centroids_path (.npy); when neither is given they must come from a checkpoint."""
        super().__init__()
        self.save_hyperparameters({"net": net.config, "num_colors": num_colors,
                                   "reference_frames": reference_frames, "temperature": temperature,
                                   "centroids_path": None if centroids_path is None else str(centroids_path)})
        self.net = net
        self.optimizer_factory, self.scheduler_factory = optimizer, scheduler
        self.scheduler_interval = scheduler_interval
        if centroids is None and centroids_path is not None:
            centroids = load_centroids(centroids_path)  # InputError names a missing/bad file
        if centroids is None:  # filled by load_state_dict when resuming
            centroids = torch.zeros(num_colors, 2)
        centroids = torch.as_tensor(centroids, dtype=torch.float32)
        if centroids.shape != (num_colors, 2):
            raise InputError(f"{centroids_path or 'centroids'}: expected {num_colors} x 2 centroids "
                             f"(num_colors), got {tuple(centroids.shape)}; refit or set num_colors")
        self.criterion = ColorizationLoss(centroids, reference_frames, temperature)

    @property
    def centroids(self) -> torch.Tensor:  # K 2, a registered buffer (in the state dict)
        return self.criterion.centroids

    def forward(self, gray: torch.Tensor) -> torch.Tensor:  # B T 1 H W -> B T D h w
        return self.net(gray)

    def _step(self, batch: dict, stage: str):
        out = self.criterion(self.net(batch["gray"]), batch["ab"])
        bs = batch["gray"].shape[0]
        self.log(f"{stage}/loss", out.loss, prog_bar=True, batch_size=bs, sync_dist=stage != "train")
        self.log(f"{stage}/acc", out.acc, prog_bar=True, batch_size=bs, sync_dist=stage != "train")
        return out.loss

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self):
        optimizer = self.optimizer_factory(params=self.parameters())
        if self.scheduler_factory is None:
            return optimizer
        scheduler = self.scheduler_factory(optimizer=optimizer)
        # interval "step": the paper's schedule is in iterations (lr 1e-3 -> 1e-4 after 60k)
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": scheduler, "interval": self.scheduler_interval, "frequency": 1}}

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["centroids"] = self.centroids.detach().cpu().clone()  # K 2 (a, b)
        checkpoint["vidcolor"] = {
            "model": dict(self.net.config),
            "input_normalisation": INPUT_NORMALISATION,
            "stride": self.net.stride,
            "num_colors": int(self.centroids.shape[0]),
            "reference_frames": self.criterion.reference_frames,
            "git_commit": git_commit(),
            "version": vidcolor.__version__,
        }
