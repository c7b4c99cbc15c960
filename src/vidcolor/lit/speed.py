"""What a GPU run should have that changes speed only: the backbone in channels_last memory, the net compiled by
`torch.compile` (``trainer.speed`` in conf/trainer/*.yaml: off on CPU, channels_last on with trainer=gpu; mixed
precision and cuDNN benchmark are Trainer arguments of the same files). The weights, their names in checkpoints
and the results are the same either way (a checkpoint written with them loads as any other)."""

from __future__ import annotations

import logging

import lightning.pytorch as pl
import torch

log = logging.getLogger(__name__)


class DeviceSpeed(pl.Callback):
    """Applied once when fitting starts, after the model is on its device.

    channels_last: the backbone's 2D convolutions in NHWC memory (what Tensor Cores read fastest); the 3D head
    keeps its layout. compile: ``net.compile(mode=compile_mode, backend=compile_backend)`` (in place: the
    state dict keeps its keys); the first steps then take the compilation's time.
    """

    def __init__(
        self,
        channels_last: bool = False,
        compile: bool = False,
        compile_mode: str | None = None,
        compile_backend: str = "inductor",
    ):
        self.channels_last, self.compile = bool(channels_last), bool(compile)
        self.compile_mode, self.compile_backend = compile_mode, str(compile_backend)

    def on_fit_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        apply_speed(pl_module.net, self.channels_last, self.compile, self.compile_mode, self.compile_backend)


def apply_speed(
    net: torch.nn.Module,
    channels_last: bool = False,
    compile: bool = False,
    compile_mode: str | None = None,
    compile_backend: str = "inductor",
) -> torch.nn.Module:
    """`DeviceSpeed`'s work on an `EmbeddingNet` (also for benchmarks outside a Trainer); returns the net."""
    if channels_last:
        net.backbone.to(memory_format=torch.channels_last)
    if compile:
        net.compile(mode=compile_mode, backend=compile_backend)
    log.info(
        "speed: channels_last=%s, compile=%s%s",
        channels_last,
        compile,
        f" (mode {compile_mode}, backend {compile_backend})" if compile else "",
    )
    return net
