"""ResNet-18 (He et al. 2016) as the per-frame backbone of Appendix B, written here (no torchvision).

Reading of the appendix ("make the network output a 32x32 spatial map of 256 dimensions ... remove the fully
connected layers, global average pooling, and modify the output stride"): for a 256x256 input the map is 32x32,
i.e. output stride 8, and 256 channels is the width of ResNet-18's third stage. So we keep
conv1 (7x7/2) -> maxpool (3x3/2) -> layer1 (64, /1) -> layer2 (128, /2) -> layer3 (256, stride 1 instead of 2),
and drop layer4 (512), the global pooling and the fc layer. Total stride 2*2*2 = 8.

Weights are "randomly initialized with Gaussian noise" (Sec. 4.4): Kaiming-normal convolutions (fan_out, ReLU),
BatchNorm weight 1 and bias 0.
"""

from __future__ import annotations

import torch
from torch import nn


def conv3x3(cin: int, cout: int, stride: int = 1) -> nn.Conv2d:
    return nn.Conv2d(cin, cout, kernel_size=3, stride=stride, padding=1, bias=False)


class BasicBlock(nn.Module):
    """The two-conv residual block of ResNet-18/34; a 1x1 projection when the shape changes."""

    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.conv1 = conv3x3(cin, cout, stride)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = conv3x3(cout, cout)
        self.bn2 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride=stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # N C H W
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + identity)


def make_stage(cin: int, cout: int, stride: int, blocks: int = 2) -> nn.Sequential:
    layers = [BasicBlock(cin, cout, stride)] + [BasicBlock(cout, cout) for _ in range(blocks - 1)]
    return nn.Sequential(*layers)


def gaussian_init_(module: nn.Module) -> None:
    """Gaussian (Kaiming-normal) convolution weights, zero conv biases, BatchNorm weight 1 / bias 0."""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.Conv3d)):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, (nn.BatchNorm2d, nn.BatchNorm3d)):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)


class ResNet18Backbone(nn.Module):
    """Frames ``N C_in H W`` (gray: C_in 1) -> features ``N C H/s W/s``, s = `stride` (8 in the paper), with
    C = `out_channels` (256 in the paper).

    `out_channels` sets the width: the stages have C/4, C/4, C/2, C channels as in ResNet-18 (64, 64, 128, 256),
    so a smaller C (e.g. 64) gives the same architecture at a CPU-friendly width. stride=4 (a recipe option; the
    paper's is 8) keeps layer2 at stride 1 too: ``N C H/4 W/4``, a grid twice as fine.
    """

    def __init__(self, in_channels: int = 1, out_channels: int = 256, stride: int = 8):
        super().__init__()
        if out_channels % 4:
            raise ValueError(f"out_channels must be a multiple of 4, got {out_channels}")
        if stride not in (4, 8):
            raise ValueError(f"output stride must be 4 or 8, got {stride}")
        self.stride = int(stride)
        c1, c2, c3 = out_channels // 4, out_channels // 2, out_channels
        self.conv1 = nn.Conv2d(in_channels, c1, kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(c1)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        self.layer1 = make_stage(c1, c1, stride=1)
        self.layer2 = make_stage(c1, c2, stride=self.stride // 4)  # stride 2 (1 for output stride 4)
        self.layer3 = make_stage(c2, c3, stride=1)  # stride 2 in ResNet-18; 1 here for output stride 8
        self.out_channels = out_channels
        gaussian_init_(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))  # N C/4 H/4 W/4
        x = self.layer2(self.layer1(x))  # N C/2 H/s W/s (s = stride)
        return self.layer3(x)  # N C H/s W/s
