"""The whole embedding network of Appendix B: ResNet-18 (stride 8, shared over frames) + location + 3D head."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from vidcolor.model.head3d import Head3D
from vidcolor.model.resnet import ResNet18Stride8, gaussian_init_


class EmbeddingNet(nn.Module):
    """Gray clip ``B T 1 H W`` (L/50 - 1, in [-1, 1]) -> embeddings ``B T D h w`` with h, w = H/8, W/8.

    Paper sizes: dim=64, backbone_channels=256, head_channels=256. Smaller widths (e.g. 64/64/32) keep the
    architecture for CPU-scale runs. coords=False drops the (x, y) location channels of the head (a recipe option;
    the paper concatenates them); temporal=False embeds every frame alone (no mixing over the clip). `config` holds the constructor arguments (stored in checkpoints).
    """

    stride = 8

    def __init__(self, dim: int = 64, backbone_channels: int = 256, head_channels: int = 256,
                 dilations: Sequence[int] = (1, 2, 4, 8, 16), coords: bool = True, temporal: bool = True):
        super().__init__()
        self.dim = dim
        self.config = {"dim": int(dim), "backbone_channels": int(backbone_channels),
                       "head_channels": int(head_channels), "dilations": [int(d) for d in dilations]}
        for key, on in (("coords", coords), ("temporal", temporal)):
            if not on:  # stored only when off, so checkpoints of the paper's net keep their config
                self.config[key] = False
        self.backbone = ResNet18Stride8(1, backbone_channels)  # N 1 H W -> N C h w
        self.head = Head3D(backbone_channels, head_channels, dim, dilations, coords, temporal)  # B T C h w -> B T D h w
        gaussian_init_(self.head)

    def forward(self, gray: torch.Tensor) -> torch.Tensor:
        if gray.ndim != 5 or gray.shape[2] != 1:
            raise ValueError(f"expected gray B T 1 H W, got {tuple(gray.shape)}")
        b, t = gray.shape[:2]
        feats = self.backbone(gray.flatten(0, 1))  # B*T C h w
        return self.head(feats.unflatten(0, (b, t)))  # B T D h w
