"""LightningModule: train the embedding net by colorization (Eq. 3), lightning-hydra-template style.

A batch is the datamodule's dict (docs/INTERFACES.md): ``gray B T 1 H W`` in [-1, 1], ``ab B T 2 h w`` (and
``lab B T 3 H W`` for a net with ``input="lab"``).
Checkpoints carry what inference needs (see `on_save_checkpoint`), so `vidcolor.checkpoint.load_checkpoint`
rebuilds the net with no training config.
"""

from __future__ import annotations

import functools
import subprocess
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torch import nn

import vidcolor
from vidcolor.data.clips import tensors_from_rgb
from vidcolor.data.color import load_centroids
from vidcolor.errors import InputError
from vidcolor.model.embed import INPUT_NORMALISATION, EmbeddingNet
from vidcolor.model.loss import ColorizationLoss, LossOutput, assign_bins, match_loss
from vidcolor.pointer import perplexity, pointer


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree this package runs from, if it is a git checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None


# Lightning warns whenever a LightningModule overrides on_after_batch_transfer and a datamodule is passed; here that
# is the design (the module makes gray and ab of color_on_device batches on the device), not a conflict.
warnings.filterwarnings("ignore", message="You have overridden `on_after_batch_transfer` in `LightningModule`")

OBJECTIVES = ("pointer", "single_image", "ab_regression")
SHIFT_PROBE_CELLS = ((2, 0), (0, -3), (-1, 2), (3, 3))  # (dy, dx) in feature cells, cycled over a batch
PROBE_MARGIN_CELLS = max(max(abs(dy), abs(dx)) for dy, dx in SHIFT_PROBE_CELLS)  # the largest probe shift


def shift_probe(
    net: EmbeddingNet, x: torch.Tensor, shifts=SHIFT_PROBE_CELLS, clip: bool = True
) -> tuple[torch.Tensor, torch.Tensor]:
    """Does the pointer find a known displacement? From each frame ``x B C_in H W`` a clip of 3 copies of a crop
    and a 4th crop moved by (dy, dx) feature cells (sample b uses shifts[b % len]); the pointer from the last
    reference to the target at T = 1, arg-max per target position, against where that content really is.

    returns (mean arg-max error in cells, fraction of exactly right arg-max), over target positions whose true
    match lies inside the reference crop. clip=False embeds the two crops each alone (single-image nets).
    """
    s = net.stride
    m = max(max(abs(dy), abs(dx)) for dy, dx in shifts) * s  # margin, px
    _, _, H, W = x.shape
    errs, hits = [], []
    for b in range(x.shape[0]):
        dy, dx = shifts[b % len(shifts)]
        ref = x[b, :, m : H - m, m : W - m]  # C H' W'
        tgt = x[b, :, m + dy * s : H - m + dy * s, m + dx * s : W - m + dx * s]  # C H' W'
        if clip:
            emb = net(torch.stack([ref, ref, ref, tgt])[None])[0, 2:]  # 2 D h w (last reference, target)
        else:
            emb = net(torch.stack([ref, tgt])[:, None])[:, 0]  # 2 D h w, each a 1-frame clip
        _, d, h, w = emb.shape
        A = pointer(emb[0].reshape(1, d, h * w), emb[1].reshape(1, d, h * w))[0]  # Q M
        best = A.argmax(dim=-1)  # Q
        yy, xx = torch.meshgrid(torch.arange(h, device=best.device), torch.arange(w, device=best.device), indexing="ij")
        ty, tx = yy.reshape(-1) + dy, xx.reshape(-1) + dx  # Q: where target content sits in the reference
        inside = (ty >= 0) & (ty < h) & (tx >= 0) & (tx < w)
        err = ((best // w - ty).float() ** 2 + (best % w - tx).float() ** 2).sqrt()[inside]
        errs.append(err)
        hits.append((err == 0).float())
    return torch.cat(errs).mean(), torch.cat(hits).mean()


class ColorizationModule(L.LightningModule):
    def __init__(
        self,
        net: EmbeddingNet,
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        centroids_path: str | None = None,
        centroids: torch.Tensor | None = None,
        num_colors: int = 16,
        reference_frames: int = 3,
        temperature: float = 1.0,
        scheduler_interval: str = "step",
        radius: int | None = None,
        probe_temperature: float = 0.5,
        objective: str = "pointer",
        match_weight: float = 0.0,
    ):
        """optimizer / scheduler: partials (Hydra ``_partial_: true``) completed in `configure_optimizers`.
        centroids (``K 2``) or centroids_path (.npy); when neither is given they must come from a checkpoint.
        radius: restricted attention in training (None: the paper's full softmax). probe_temperature: the
        temperature of the validation pointer diagnostics (the paper's inference T = 0.5).
        objective: "pointer" (Eq. 3, the paper), "ab_regression" (the pointer copies continuous ab, Huber loss:
        `loss.regression_loss`, a recipe option) or "single_image" (Table 1's single-image colorization baseline:
        each frame alone predicts its own color bins through a 1x1 classifier on its embeddings, no pointer; its
        embeddings are then tracked with ``propagator.embed_mode=frame``).
        match_weight > 0 (off in the paper): + match_weight x `match_loss` on batches that carry the known
        correspondence of moved-photo clips (``batch["match"]``, data.photo_prob > 0)."""
        super().__init__()
        if objective not in OBJECTIVES:
            raise InputError(f"model.objective={objective!r}: choose one of {', '.join(OBJECTIVES)}")
        if radius is not None and int(radius) < 0:
            raise InputError(f"model.radius={radius}: must be null or a number of feature cells >= 0")
        self.save_hyperparameters(
            {
                "net": net.config,
                "num_colors": num_colors,
                "reference_frames": reference_frames,
                "temperature": temperature,
                "radius": radius,
                "objective": objective,
                "match_weight": match_weight,
                "centroids_path": None if centroids_path is None else str(centroids_path),
            }
        )
        self.probe_temperature = float(probe_temperature)
        self.net = net
        self.optimizer_factory, self.scheduler_factory = optimizer, scheduler
        self.scheduler_interval = scheduler_interval
        if centroids is None and centroids_path is not None:
            centroids = load_centroids(centroids_path)  # InputError names a missing/bad file
        if centroids is None:  # filled by load_state_dict when resuming
            centroids = torch.zeros(num_colors, 2)
        centroids = torch.as_tensor(centroids, dtype=torch.float32)
        if centroids.shape != (num_colors, 2):
            raise InputError(
                f"{centroids_path or 'centroids'}: expected {num_colors} x 2 centroids "
                f"(num_colors), got {tuple(centroids.shape)}; refit or set num_colors"
            )
        self.criterion = ColorizationLoss(
            centroids, reference_frames, temperature, radius, regression=objective == "ab_regression"
        )
        self.objective, self.match_weight = objective, float(match_weight)
        if objective == "single_image":  # a module of its own, not net.*: checkpoints load the net alone as usual
            self.classifier = nn.Conv2d(net.dim, num_colors, kernel_size=1)

    @property
    def centroids(self) -> torch.Tensor:  # K 2, a registered buffer (in the state dict)
        return self.criterion.centroids

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # B T C_in H W -> B T D h w
        return self.net(x)

    def on_after_batch_transfer(self, batch: Any, dataloader_idx: int) -> Any:
        """A batch of uint8 RGB (``rgb B T 3 H W``, data.color_on_device) becomes the usual one on the device:
        ``gray B T 1 H W`` and ``ab B T 2 h w`` made by `clips.tensors_from_rgb`, in float32."""
        if not isinstance(batch, dict) or "rgb" not in batch:
            return batch
        with torch.autocast(device_type=batch["rgb"].device.type, enabled=False):
            made = tensors_from_rgb(batch["rgb"], self.net.stride)  # gray B T 1 H W, ab B T 2 h w
        return {**{k: v for k, v in batch.items() if k != "rgb"}, **made}

    def _single_image(self, x: torch.Tensor, ab: torch.Tensor) -> tuple[LossOutput, torch.Tensor]:
        """Each frame alone: ``x B T C_in H W`` -> cross-entropy of its own color bins, embeddings ``B T D h w``."""
        b, t = x.shape[:2]
        emb = self.net(x.flatten(0, 1)[:, None])[:, 0]  # B*T D h w (every frame a 1-frame clip)
        logits = self.classifier(emb)  # B*T K h w
        bins = assign_bins(ab, self.centroids).flatten(0, 1)  # B*T h w
        out = LossOutput(F.cross_entropy(logits, bins), (logits.argmax(dim=1) == bins).float().mean())
        return out, emb.unflatten(0, (b, t))

    def _input(self, batch: dict) -> torch.Tensor:
        """What the net is fed: ``batch["gray"]`` (B T 1 H W) or, for model.net.input=lab, ``batch["lab"]``."""
        kind = self.net.input_kind
        if kind not in batch:
            raise InputError(
                f"the net takes {kind} input but the batch has none: build the datamodule with "
                f"input={kind} (`vidcolor train` passes model.net.input to it)"
            )
        return batch[kind]

    def _step(self, batch: dict, stage: str):
        if self.objective == "single_image":
            out, emb = self._single_image(self._input(batch), batch["ab"])
        else:
            emb = self.net(self._input(batch))  # B T D h w
            out = self.criterion(emb, batch["ab"])
        bs = batch["gray"].shape[0]
        loss = out.loss
        if self.match_weight > 0 and "match" in batch:
            known = match_loss(emb, batch["match"], self.criterion.reference_frames, self.criterion.temperature)
            self.log(f"{stage}/match_loss", known, batch_size=bs, sync_dist=stage != "train")
            loss = loss + self.match_weight * known
        self.log(f"{stage}/loss", out.loss, prog_bar=True, batch_size=bs, sync_dist=stage != "train")
        self.log(f"{stage}/acc", out.acc, prog_bar=True, batch_size=bs, sync_dist=stage != "train")
        return loss, emb

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")[0]

    def validation_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        """Loss and colorization accuracy, plus two pointer diagnostics (is it getting sharp, and correct?):
        val/perplexity: exp(entropy) of the pointer from a clip's first frame to its last (0.5 s apart) at
        `probe_temperature`, mean over target positions (of h*w); val/shift_err_cells, val/shift_acc: the
        arg-max error of `shift_probe` on the clips' first frames moved by known displacements."""
        loss, emb = self._step(batch, "val")
        b, _, d, h, w = emb.shape
        A = pointer(emb[:, 0].reshape(b, d, h * w), emb[:, -1].reshape(b, d, h * w), self.probe_temperature)
        log = dict(batch_size=b, sync_dist=True)
        self.log("val/perplexity", perplexity(A).mean(), **log)
        if min(h, w) >= 2 * PROBE_MARGIN_CELLS + 4:  # frames big enough for the moved crops
            err, acc = shift_probe(self.net, self._input(batch)[:, 0], clip=self.objective != "single_image")
            self.log("val/shift_err_cells", err, **log)
            self.log("val/shift_acc", acc, prog_bar=True, **log)
        return loss

    def configure_optimizers(self):
        optimizer = self.optimizer_factory(params=self.parameters())
        if self.scheduler_factory is None:
            return optimizer
        scheduler = self.scheduler_factory(optimizer=optimizer)
        # interval "step": the paper's schedule is in iterations (lr 1e-3 -> 1e-4 after 60k)
        return {
            "optimizer": optimizer,
            "lr_scheduler": {"scheduler": scheduler, "interval": self.scheduler_interval, "frequency": 1},
        }

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        # the bins are in the state dict (criterion.centroids), the model config in hyper_parameters: once each
        checkpoint["vidcolor"] = {
            "input_normalisation": INPUT_NORMALISATION[self.net.input_kind],
            "stride": self.net.stride,
            "num_colors": int(self.centroids.shape[0]),
            "reference_frames": self.criterion.reference_frames,
            "git_commit": git_commit(),
            "version": vidcolor.__version__,
        }
