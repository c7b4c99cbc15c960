"""The spatio-temporal head of Appendix B: location channels + a 3D conv net over the frames of a clip.

Table of Appendix B (Time x Width x Height): five pairs of
  1x3x3 conv (spatial dilation 1, 2, 4, 8, 16) and 3x1x1 conv (temporal), 256 outputs, each + BatchNorm + ReLU,
then a 1x1x1 conv to the 64-d embedding with no BatchNorm/ReLU.
The table lists padding 1 for every layer; we pad the dilated 1x3x3 convs by their dilation (and the 1x1x1 by 0)
so that every layer keeps the 32x32 size, which is what the paper's output map requires.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def coord_grid(h: int, w: int, device=None, dtype=None) -> torch.Tensor:
    """Spatial location as 2 channels ``2 h w`` in [-1, 1]: channel 0 is x (column, -1 left .. +1 right),
    channel 1 is y (row, -1 top .. +1 bottom); the first and last columns/rows are exactly -1 and +1."""
    ys = torch.linspace(-1.0, 1.0, h, device=device, dtype=dtype)
    xs = torch.linspace(-1.0, 1.0, w, device=device, dtype=dtype)
    yy, xx = torch.meshgrid(ys, xs, indexing="ij")  # h w each
    return torch.stack([xx, yy])  # 2 h w (x, y)


def conv_bn_relu(cin: int, cout: int, kernel, padding, dilation) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv3d(cin, cout, kernel, padding=padding, dilation=dilation, bias=False),
        nn.BatchNorm3d(cout),
        nn.ReLU(inplace=True),
    )


class Head3D(nn.Module):
    """Features ``B T C h w`` -> embeddings ``B T D h w``; mixes time through its 3x1x1 convs (receptive field
    of 11 frames, zero-padded at the clip ends, so a 4-frame clip is fully mixed)."""

    def __init__(
        self,
        in_channels: int = 256,
        channels: int = 256,
        dim: int = 64,
        dilations: Sequence[int] = (1, 2, 4, 8, 16),
        coords: bool = True,
        temporal: bool = True,
    ):
        """coords: concatenate the (x, y) location channels (the paper); False leaves them out.
        temporal: mix the frames of a clip (the paper); False embeds every frame alone (the 3x1x1 convs then see
        a 1-frame clip, only their centre tap acts), so a target's embedding carries nothing of its references."""
        super().__init__()
        self.coords, self.temporal = bool(coords), bool(temporal)
        layers: list[nn.Module] = []
        cin = in_channels + 2 * self.coords  # + (x, y) location
        for d in dilations:
            layers.append(conv_bn_relu(cin, channels, (1, 3, 3), padding=(0, d, d), dilation=(1, d, d)))
            layers.append(conv_bn_relu(channels, channels, (3, 1, 1), padding=(1, 0, 0), dilation=1))
            cin = channels
        self.layers = nn.Sequential(*layers)
        self.embed = nn.Conv3d(cin, dim, kernel_size=1)  # the embedding: no BatchNorm, no ReLU

    def forward(self, feats: torch.Tensor) -> torch.Tensor:
        b, t, _, h, w = feats.shape
        if self.coords:
            coords = coord_grid(h, w, feats.device, feats.dtype).expand(b, t, 2, h, w)  # B T 2 h w
            feats = torch.cat([feats, coords], dim=2)  # B T C+2 h w
        if not self.temporal:  # every frame a clip of its own
            return self.embed(self.layers(feats.flatten(0, 1)[:, :, None]))[:, :, 0].unflatten(0, (b, t))
        x = feats.transpose(1, 2)  # B C(+2) T h w (Conv3d layout)
        x = self.embed(self.layers(x))  # B D T h w
        return x.transpose(1, 2)  # B T D h w
