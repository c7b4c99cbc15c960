"""data/color.py: Lab conversion, the gray input, the quantizer and k-means bins."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vidcolor.data import color
from vidcolor.errors import InputError


def test_lab_known_values_and_ranges():
    rgb = np.array([[255, 255, 255], [0, 0, 0], [255, 0, 0], [0, 0, 255], [128, 128, 128]], np.uint8)
    lab = color.rgb_to_lab(rgb)
    assert lab.dtype == np.float32 and lab.shape == (5, 3)
    np.testing.assert_allclose(lab[0], [100, 0, 0], atol=0.05)
    np.testing.assert_allclose(lab[1], [0, 0, 0], atol=0.05)
    np.testing.assert_allclose(lab[2], [53.24, 80.09, 67.20], atol=0.3)  # sRGB red, D65 (textbook values)
    np.testing.assert_allclose(lab[3], [32.30, 79.19, -107.86], atol=0.3)
    np.testing.assert_allclose(lab[4, 1:], [0, 0], atol=0.05)  # grays have no chroma


def test_lab_round_trip_any_shape():
    rgb = np.random.default_rng(0).integers(0, 256, (2, 5, 7, 3), dtype=np.uint8)
    lab = color.rgb_to_lab(rgb)
    assert lab.shape == rgb.shape
    back = color.lab_to_rgb(lab)
    assert back.dtype == np.uint8 and np.abs(back.astype(int) - rgb).max() <= 1


def test_gray_input():
    rgb = np.zeros((2, 4, 6, 3), np.uint8)
    rgb[0] = 255
    x = color.gray_input(rgb)
    assert x.dtype == torch.float32 and x.shape == (2, 1, 4, 6)
    assert torch.allclose(x[0], torch.ones(1, 4, 6), atol=1e-3) and torch.allclose(x[1], -torch.ones(1, 4, 6))
    mid = color.gray_input(torch.full((1, 2, 2, 3), 128, dtype=torch.uint8))
    assert mid.shape == (1, 1, 2, 2) and abs(mid.mean().item() - (53.59 / 50 - 1)) < 0.01


def test_ab_at_resolution_is_area_mean():
    lab = np.zeros((1, 16, 16, 3), np.float32)
    lab[0, :8, :8, 1] = 40.0  # top-left cell only
    lab[0, :, :, 2] = np.arange(16)[None, :]
    ab = color.ab_at_resolution(lab, (2, 2))
    assert ab.shape == (1, 2, 2, 2)
    np.testing.assert_allclose(ab[0, 0], [[40, 0], [0, 0]], atol=1e-5)
    np.testing.assert_allclose(ab[0, 1], [[3.5, 11.5], [3.5, 11.5]], atol=1e-5)


CENTROIDS = np.array([[-50, -50], [-50, 50], [50, -50], [50, 50], [0, 0]], np.float32)


def test_quantizer_assign_one_hot_decode():
    q = color.ColorQuantizer(CENTROIDS)
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 5, (2, 3, 4))
    ab = CENTROIDS[labels] + rng.uniform(-10, 10, (2, 3, 4, 2)).astype(np.float32)  # near their centroid
    assert torch.equal(q.assign(ab), torch.from_numpy(labels))
    oh = q.one_hot(torch.from_numpy(ab).permute(0, 3, 1, 2))  # B 2 h w -> B K h w
    assert oh.shape == (2, 5, 3, 4) and torch.equal(oh.sum(1), torch.ones(2, 3, 4))
    assert torch.equal(oh.argmax(1), torch.from_numpy(labels))
    assert torch.equal(q.decode(torch.from_numpy(labels)), torch.from_numpy(CENTROIDS[labels]))
    # soft decode: the expectation; argmax decode: the centroid of the top bin
    probs = torch.zeros(1, 5, 1, 1)
    probs[0, 0], probs[0, 3] = 0.25, 0.75
    assert torch.allclose(q.decode(probs)[0, :, 0, 0], torch.tensor([25.0, 25.0]))
    assert torch.allclose(q.decode(probs, argmax=True)[0, :, 0, 0], torch.tensor([50.0, 50.0]))


def test_fit_centroids_recovers_planted_clusters():
    rng = np.random.default_rng(1)
    planted = np.array([[-60, 20], [-10, -70], [30, 40], [70, -20]], np.float32)
    x = np.concatenate([c + rng.normal(0, 3, (500, 2)) for c in planted])
    c = color.fit_centroids(x, k=4, seed=0)
    assert c.shape == (4, 2) and c.dtype == np.float32
    np.testing.assert_allclose(c, planted[np.lexsort((planted[:, 1], planted[:, 0]))], atol=0.6)
    np.testing.assert_array_equal(c, color.fit_centroids(x, k=4, seed=0))  # fixed random_state: same bins
    with pytest.raises(InputError, match="distinct"):
        color.fit_centroids(x[:3], k=4)


def test_save_load_centroids(tmp_path):
    path = color.save_centroids(tmp_path / "c.npy", CENTROIDS)
    np.testing.assert_array_equal(color.load_centroids(path), CENTROIDS)
    (tmp_path / "junk.npy").write_bytes(b"not numpy")
    with pytest.raises(InputError, match="junk.npy"):
        color.load_centroids(tmp_path / "junk.npy")
    np.save(tmp_path / "bad.npy", np.zeros((4, 3)))
    with pytest.raises(InputError, match="bad.npy.*K x 2"):
        color.load_centroids(tmp_path / "bad.npy")
    with pytest.raises(InputError, match="missing.npy"):
        color.load_centroids(tmp_path / "missing.npy")


def test_fit_colors_from_videos_finds_the_tints(tmp_path):
    from synthetic import make_kinetics_root

    from vidcolor.data.bins import fit_and_save_colors, fit_colors_from_videos

    # blocks are black or one of three tints (see synthetic.index_frames); size 32 / stride 8 aligns cells to blocks
    make_kinetics_root(tmp_path / "root", num_videos=3, num_frames=30, fps=30.0, size=64)
    kw = dict(k=4, clips=12, pixels_per_clip=64, size=32, stride=8, cache_dir=tmp_path / "cache")
    c = fit_colors_from_videos(tmp_path / "root", **kw)
    tints = np.array([[255, 160, 160], [160, 255, 160], [160, 160, 255], [0, 0, 0]], np.uint8)
    expected = color.rgb_to_lab(tints)[:, 1:]
    for e in expected:  # every planted color has a centroid near it
        assert np.linalg.norm(c - e, axis=1).min() < 4
    path = fit_and_save_colors(tmp_path / "root", tmp_path / "c.npy", **kw)
    np.testing.assert_array_equal(color.load_centroids(path), c)  # same seed, same bins
    with pytest.raises(InputError, match="split"):
        fit_colors_from_videos(tmp_path / "root", split="nope")


@pytest.mark.shared_data
def test_fit_colors_on_real_videos(kinetics_root, tmp_path):
    from vidcolor.data.bins import fit_colors_from_videos

    c = fit_colors_from_videos(kinetics_root, k=16, clips=6, pixels_per_clip=300, size=64, cache_dir=tmp_path)
    assert c.shape == (16, 2) and np.isfinite(c).all() and np.abs(c).max() < 128
    assert len(np.unique(c.round(3), axis=0)) == 16


def test_fit_colors_says_how_many_videos_it_skipped(tmp_path, caplog):
    import logging

    from synthetic import make_corrupt_video, make_kinetics_root

    from vidcolor.data.bins import fit_colors_from_videos

    make_kinetics_root(tmp_path / "root", num_videos=2, num_frames=30, fps=30.0, size=64)
    make_corrupt_video(tmp_path / "root" / "train" / "x" / "broken.mp4")
    with caplog.at_level(logging.INFO, logger="vidcolor"), pytest.warns(Warning):
        fit_colors_from_videos(tmp_path / "root", k=4, clips=4, pixels_per_clip=16, size=32, cache_dir=tmp_path)
    line = next(r.getMessage() for r in caplog.records if "color bins from" in r.getMessage())
    assert "of 2 videos" in line and "1 videos skipped" in line and "0 clip decodes failed" in line
