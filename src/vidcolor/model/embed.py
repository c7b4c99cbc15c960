"""The whole embedding network of Appendix B: ResNet-18 (stride 8, shared over frames) + location + 3D head."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from vidcolor.model.head3d import Head3D
from vidcolor.model.resnet import ResNet18Backbone, gaussian_init_

INPUT_CHANNELS = {"gray": 1, "lab": 3}  # what the net is fed: data.color.gray_input / data.color.lab_input
INPUT_NORMALISATION = {"gray": "L/50-1", "lab": "L/50-1, a/50, b/50"}  # as checkpoints and export manifests say it


class EmbeddingNet(nn.Module):
    """Gray clip ``B T 1 H W`` (L/50 - 1, in [-1, 1]) -> embeddings ``B T D h w`` with h, w = H/8, W/8.

    Paper sizes: dim=64, backbone_channels=256, head_channels=256. Smaller widths (e.g. 64/64/32) keep the
    architecture for CPU-scale runs. coords=False drops the (x, y) location channels of the head (a recipe option;
    the paper concatenates them); temporal=False embeds every frame alone (no mixing over the clip).
    Recipe options, off in the paper: stride=4 (a grid twice as fine, h, w = H/4, W/4); input="lab" (the net is fed
    all three Lab channels ``B T 3 H W``, `data.color.lab_input`, as later trackers are, with channel dropout in
    training: data.channel_dropout). `input_kind` says which input it takes (vidcolor.inference reads it).
    `config` holds the constructor arguments (stored in checkpoints).
    """

    def __init__(
        self,
        dim: int = 64,
        backbone_channels: int = 256,
        head_channels: int = 256,
        dilations: Sequence[int] = (1, 2, 4, 8, 16),
        coords: bool = True,
        temporal: bool = True,
        stride: int = 8,
        input: str = "gray",
    ):
        super().__init__()
        if input not in INPUT_CHANNELS:
            raise ValueError(f"model.net.input must be one of {sorted(INPUT_CHANNELS)}, got {input!r}")
        self.dim, self.input_kind, self.stride = dim, input, int(stride)
        self.config = {
            "dim": int(dim),
            "backbone_channels": int(backbone_channels),
            "head_channels": int(head_channels),
            "dilations": [int(d) for d in dilations],
        }
        for key, on in (("coords", coords), ("temporal", temporal)):
            if not on:  # stored only when off, so checkpoints of the paper's net keep their config
                self.config[key] = False
        if self.stride != 8:
            self.config["stride"] = self.stride
        if input != "gray":
            self.config["input"] = input
        self.backbone = ResNet18Backbone(INPUT_CHANNELS[input], backbone_channels, self.stride)  # N C_in H W -> N C h w
        self.head = Head3D(backbone_channels, head_channels, dim, dilations, coords, temporal)  # B T C h w -> B T D h w
        gaussian_init_(self.head)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``B T C_in H W`` (C_in 1 for gray, 3 for lab) -> ``B T D h w``."""
        c_in = INPUT_CHANNELS[self.input_kind]
        if x.ndim != 5 or x.shape[2] != c_in:
            raise ValueError(f"expected {self.input_kind} B T {c_in} H W, got {tuple(x.shape)}")
        b, t = x.shape[:2]
        feats = self.backbone(x.flatten(0, 1))  # B*T C h w
        return self.head(feats.unflatten(0, (b, t)))  # B T D h w
