"""PCA pictures of embeddings: shape, informative channels, one PCA for the whole video."""

from __future__ import annotations

import cv2
import numpy as np
import torch

from vidcolor.inference import embed_video
from vidcolor.io.images import write_rgb
from vidcolor.io.video import read_video, write_video
from vidcolor.viz.pca import pca_rgb
from vidcolor.viz.tiles import column_indices, side_by_side, strip


def random_embeddings(T=3, D=16, h=4, w=6, seed=0):
    return torch.randn(T, D, h, w, generator=torch.Generator().manual_seed(seed))


def test_shape_and_channels_vary():
    rgb = pca_rgb(random_embeddings(), image_hw=(32, 48))
    assert rgb.shape == (3, 32, 48, 3) and rgb.dtype == np.uint8
    for c in range(3):
        assert rgb[..., c].std() > 20  # each component spreads over [0, 255]
    # nearest upsampling: every 8x8 block is flat
    blocks = rgb.reshape(3, 4, 8, 6, 8, 3)
    assert (blocks == blocks[:, :, :1, :, :1]).all()


def test_identical_embeddings_identical_colors_across_frames():
    f = random_embeddings(T=1).repeat(4, 1, 1, 1)  # 4 frames, one embedding map
    f[2] = random_embeddings(T=1, seed=5)[0]  # one frame differs
    rgb = pca_rgb(f)
    assert rgb.shape == (4, 4, 6, 3)
    np.testing.assert_array_equal(rgb[0], rgb[1])
    np.testing.assert_array_equal(rgb[0], rgb[3])
    assert not np.array_equal(rgb[0], rgb[2])


def test_joint_fit_follows_moving_pattern():
    # a pattern moving one cell per frame keeps its colors: the PCA is shared by the frames, not refitted per frame
    base = random_embeddings(T=1, D=8, h=4, w=6)[0]
    f = torch.stack([torch.roll(base, t, dims=2) for t in range(3)])
    rgb = pca_rgb(f)
    for t in range(3):
        np.testing.assert_array_equal(np.roll(rgb[0], t, axis=1), rgb[t])


def test_principal_direction_is_first_channel():
    # the embeddings vary along one direction much more than others: channel 0 (red) carries that direction
    g = torch.Generator().manual_seed(1)
    u = torch.randn(2, 1, 4, 4, generator=g)
    f = u * torch.eye(8)[0].view(1, 8, 1, 1) * 10 + 0.1 * torch.randn(2, 8, 4, 4, generator=g)
    rgb = pca_rgb(f).astype(float)
    corr = np.corrcoef(rgb[..., 0].ravel(), u.numpy().ravel())[0, 1]
    assert abs(corr) > 0.95


def test_constant_embeddings_do_not_crash():
    rgb = pca_rgb(torch.ones(2, 4, 3, 3))
    assert rgb.shape == (2, 3, 3, 3)


def test_strip_and_writers(tmp_path):
    frames = np.random.default_rng(0).integers(0, 255, (5, 16, 24, 3), dtype=np.uint8)
    pca = pca_rgb(random_embeddings(T=5, h=2, w=3), image_hw=(16, 24))
    pic = strip([frames, pca], max_columns=3, gap_px=2)
    assert list(column_indices(5, 3)) == [0, 2, 4]
    assert pic.shape == (2 * 16 + 2, 3 * 24 + 2 * 2, 3)
    np.testing.assert_array_equal(pic[18:34, 26:50], pca[2])  # row 2, column 2 = PCA of frame 2
    write_rgb(png := tmp_path / "strip.png", pic)
    back = cv2.cvtColor(cv2.imread(str(png)), cv2.COLOR_BGR2RGB)
    np.testing.assert_array_equal(back, pic)
    both = side_by_side(frames, pca)
    assert both.shape == (5, 16, 50, 3)
    mp4 = write_video(tmp_path / "pca.mp4", both, fps=6)
    cap = cv2.VideoCapture(str(mp4))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 5
    odd = write_video(tmp_path / "odd.mp4", both[:, :15, :49], fps=6)  # the one odd-size rule: yuv444p, no pad
    assert read_video(odd)[0].shape == (5, 15, 49, 3)
    assert not list(tmp_path.glob(".*tmp*"))  # atomic: no temporaries left


def test_embed_video_in_clips():
    calls = []

    def embedder(gray):  # B T 1 H W -> B T D h w
        calls.append(gray.shape[1])
        return gray.mean(dim=(3, 4), keepdim=True).expand(-1, -1, 2, 1, 1) + 0.0

    gray = torch.arange(7.0).view(7, 1, 1, 1).expand(7, 1, 8, 8)
    f = embed_video(embedder, gray, clip_len=3)
    assert calls == [3, 3, 1] and f.shape == (7, 2, 1, 1)
    np.testing.assert_allclose(f[:, 0, 0, 0].numpy(), np.arange(7.0))


def test_embed_pca_cli_random_weights(tmp_path):
    from vidcolor.cli.embed_pca import run
    from vidcolor.config import compose

    rng = np.random.default_rng(0)
    video = tmp_path / "video"
    video.mkdir()
    for t in range(3):
        cv2.imwrite(str(video / f"{t:05d}.png"), rng.integers(0, 256, (24, 40, 3), dtype=np.uint8))
    cfg = compose(
        "embed_pca",
        overrides=[
            f"video={video}",
            "ckpt=random",
            f"out={tmp_path / 'out'}",
            "+net.dim=8",
            "+net.backbone_channels=16",
            "+net.head_channels=8",
            "progress=false",
            "device=cpu",
        ],
    )
    assert cfg.clip_len == 4
    out = run(cfg)
    pic = cv2.imread(str(out / "pca_strip.png"))
    assert pic.shape[:2] == (2 * 24 + 2, 3 * 40 + 2 * 2)  # frames over PCA, 3 columns
    assert (out / "pca.mp4").stat().st_size > 0
    pca_part = pic[26:, :40]
    assert pca_part.reshape(-1, 3).std(0).min() > 0  # the PCA picture is not flat
