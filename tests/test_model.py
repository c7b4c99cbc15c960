"""The embedding network of Appendix B: shapes, stride, location channels, temporal mixing, init."""

import pytest
import torch
from torch import nn

from vidcolor.model.embed import EmbeddingNet
from vidcolor.model.head3d import Head3D, coord_grid
from vidcolor.model.resnet import ResNet18Backbone

SMALL = dict(dim=16, backbone_channels=32, head_channels=16)


def test_full_width_shapes_paper_input():
    torch.manual_seed(0)
    net = EmbeddingNet().eval()  # paper sizes
    assert net.stride == 8
    with torch.no_grad():
        feats = net.backbone(torch.randn(1, 1, 256, 256))
        emb = net(torch.randn(1, 4, 1, 256, 256))
    assert feats.shape == (1, 256, 32, 32)
    assert emb.shape == (1, 4, 64, 32, 32)


def test_backbone_is_resnet18_up_to_layer3():
    net = ResNet18Backbone(1, 256)
    assert net.conv1.in_channels == 1 and net.conv1.kernel_size == (7, 7)
    assert [len(s) for s in (net.layer1, net.layer2, net.layer3)] == [2, 2, 2]  # BasicBlocks per stage
    assert [s[0].conv1.stride[0] for s in (net.layer1, net.layer2, net.layer3)] == [1, 2, 1]
    assert not hasattr(net, "layer4") and not hasattr(net, "fc")
    assert not any(isinstance(m, nn.Linear) for m in net.modules())


def test_small_width_and_odd_sizes():
    net = EmbeddingNet(**SMALL).eval()
    with torch.no_grad():
        emb = net(torch.randn(2, 3, 1, 64, 96))
    assert emb.shape == (2, 3, 16, 8, 12)


def test_head_table_appendix_b():
    head = Head3D(256, 256, 64)
    convs = [m for m in head.modules() if isinstance(m, nn.Conv3d)]
    assert len(convs) == 11
    assert [c.kernel_size for c in convs[:10]] == [(1, 3, 3), (3, 1, 1)] * 5
    assert [c.dilation[1] for c in convs[0:10:2]] == [1, 2, 4, 8, 16]
    assert convs[0].in_channels == 258  # 256 + (x, y)
    assert convs[-1].kernel_size == (1, 1, 1) and convs[-1].out_channels == 64
    bns = [m for m in head.modules() if isinstance(m, nn.BatchNorm3d)]
    assert len(bns) == 10  # every conv but the embedding layer


def test_coord_grid_values_x_then_y():
    g = coord_grid(4, 5)
    assert g.shape == (2, 4, 5)
    assert torch.allclose(g[0, 0], torch.tensor([-1.0, -0.5, 0.0, 0.5, 1.0]))  # x along columns
    assert torch.allclose(g[0, :, 2], torch.zeros(4))  # x constant down a column
    assert torch.allclose(g[1, :, 0], torch.tensor([-1.0, -1 / 3, 1 / 3, 1.0]))  # y along rows
    assert torch.allclose(g[1, 1], torch.full((5,), -1 / 3))


def test_head_concatenates_location_after_features():
    """What the 3D net receives: the backbone features, then x, then y, on every frame."""
    head = Head3D(8, 8, 4)
    seen = {}
    head.layers.register_forward_pre_hook(lambda m, args: seen.setdefault("x", args[0]))
    feats = torch.randn(2, 3, 8, 5, 7)  # B T C h w
    head(feats)
    x = seen["x"]  # B C+2 T h w
    assert x.shape == (2, 10, 3, 5, 7)
    assert torch.equal(x[:, :8], feats.transpose(1, 2))
    grid = coord_grid(5, 7)
    for t in range(3):
        assert torch.equal(x[1, 8, t], grid[0]) and torch.equal(x[1, 9, t], grid[1])
    assert x[0, 8, 0, 0, -1] == 1.0 and x[0, 9, 0, -1, 0] == 1.0  # x = +1 at the right, y = +1 at the bottom


def test_temporal_mixing():
    """Changing frame 0 changes frame 1's embedding (3x1x1 convs), but not a per-frame (2D) path."""
    torch.manual_seed(0)
    net = EmbeddingNet(**SMALL).eval()
    clip = torch.randn(1, 4, 1, 32, 32)
    changed = clip.clone()
    changed[:, 0] = torch.randn(1, 1, 32, 32)
    with torch.no_grad():
        a, b = net(clip), net(changed)
        fa, fb = net.backbone(clip[:, 1]), net.backbone(changed[:, 1])
    assert torch.equal(fa, fb)  # the backbone is 2D: frame 1's features ignore frame 0
    assert (a[:, 1] - b[:, 1]).abs().max() > 1e-4  # the 3D head mixes frames
    assert (a[:, 3] - b[:, 3]).abs().max() > 1e-4  # receptive field covers the whole 4-frame clip


def test_gaussian_init():
    torch.manual_seed(0)
    net = EmbeddingNet(**SMALL)
    w = net.backbone.layer2[0].conv1.weight
    fan_out = w.shape[0] * w.shape[2] * w.shape[3]
    assert w.std().item() == pytest.approx((2.0 / fan_out) ** 0.5, rel=0.15)  # kaiming normal
    bn = net.head.layers[0][1]
    assert torch.all(bn.weight == 1) and torch.all(bn.bias == 0)
    assert torch.all(net.head.embed.bias == 0)


def test_config_roundtrip():
    net = EmbeddingNet(**SMALL)
    again = EmbeddingNet(**net.config)
    assert again.config == net.config
    assert {k: v.shape for k, v in again.state_dict().items()} == {k: v.shape for k, v in net.state_dict().items()}


def test_coords_off_drops_the_location_channels():
    torch.manual_seed(0)
    net = EmbeddingNet(**SMALL, coords=False)
    assert net.head.layers[0][0].in_channels == SMALL["backbone_channels"]  # no + 2
    assert EmbeddingNet(**SMALL).head.layers[0][0].in_channels == SMALL["backbone_channels"] + 2
    assert net.config["coords"] is False and "coords" not in EmbeddingNet(**SMALL).config
    again = EmbeddingNet(**net.config)
    assert {k: v.shape for k, v in again.state_dict().items()} == {k: v.shape for k, v in net.state_dict().items()}
    assert net(torch.randn(1, 4, 1, 32, 32)).shape == (1, 4, 16, 4, 4)


def test_temporal_off_embeds_every_frame_alone():
    torch.manual_seed(0)
    net = EmbeddingNet(**SMALL, temporal=False).eval()
    clip = torch.randn(2, 4, 1, 32, 32)
    with torch.no_grad():
        emb = net(clip)
        alone = torch.stack([net(clip[:, s : s + 1])[:, 0] for s in range(4)], dim=1)  # each frame by itself
        changed = clip.clone()
        changed[:, :3] = torch.randn(2, 3, 1, 32, 32)  # other references: the target's embedding must not move
        again = net(changed)
    torch.testing.assert_close(emb, alone)
    torch.testing.assert_close(emb[:, 3], again[:, 3])
    assert net.config["temporal"] is False and "temporal" not in EmbeddingNet(**SMALL).config
    assert set(net.state_dict()) == set(EmbeddingNet(**SMALL).state_dict())  # the paper's parameters, unchanged


def test_stride_4_keeps_layer2_at_full_resolution():
    torch.manual_seed(0)
    net = EmbeddingNet(**SMALL, stride=4)
    assert net.stride == 4 and net.backbone.layer2[0].conv1.stride == (1, 1) and net.config["stride"] == 4
    assert net(torch.randn(1, 4, 1, 32, 48)).shape == (1, 4, 16, 8, 12)  # H/4, W/4
    paper = EmbeddingNet(**SMALL)
    assert paper.stride == 8 and paper.backbone.layer2[0].conv1.stride == (2, 2) and "stride" not in paper.config
    assert set(net.state_dict()) == set(paper.state_dict())  # the same parameters, a finer grid
    assert EmbeddingNet(**net.config).stride == 4
    with pytest.raises(ValueError, match="stride"):
        EmbeddingNet(**SMALL, stride=2)


def test_lab_input_takes_three_channels():
    torch.manual_seed(0)
    net = EmbeddingNet(**SMALL, input="lab")
    assert net.input_kind == "lab" and net.backbone.conv1.in_channels == 3 and net.config["input"] == "lab"
    assert net(torch.randn(1, 4, 3, 32, 32)).shape == (1, 4, 16, 4, 4)
    assert EmbeddingNet(**net.config).input_kind == "lab" and "input" not in EmbeddingNet(**SMALL).config
    with pytest.raises(ValueError, match="lab B T 3 H W"):
        net(torch.randn(1, 4, 1, 32, 32))  # a gray clip for a Lab net: one clear error
    with pytest.raises(ValueError, match="model.net.input"):
        EmbeddingNet(**SMALL, input="rgb")
