"""Keypoint tracking: grid encode/decode conventions, and tracking a textured patch with known motion.

The tracking tests use a stand-in embedder whose features ARE the texture (each stride-8 cell's 8x8 block of the
gray input, zero-mean, unit length), so the pointer matches cells exactly; the patch moves by whole cells.
They run through the real `vidcolor.propagate.Propagator` (window 3, temperature 0.05).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from synthetic import moving_texture_frames

from vidcolor.baselines.identity import IdentityKeypointTracker
from vidcolor.errors import InputError
from vidcolor.inference import feature_grid
from vidcolor.propagate import Propagator, grid_to_image
from vidcolor.tasks.keypoints import (
    PointerKeypointTracker,
    decode_keypoints,
    encode_keypoints,
    grid_to_image_xy,
    image_to_grid,
)


class TextureEmbedder(torch.nn.Module):
    """A 2D embedder (the propagator's `embed_frames` interface): gray N 1 H W -> N 64 h w, the 8x8 block of each
    cell, zero-mean and L2-normalised."""

    stride = 8
    dim = 64

    def embed_frames(self, gray: torch.Tensor) -> torch.Tensor:
        f = F.pixel_unshuffle(gray, 8)  # N 64 h w
        return F.normalize(f - f.mean(1, keepdim=True), dim=1)


@pytest.fixture
def propagator():
    return Propagator(window=3, temperature=0.05)


def _video(T=5):
    # 128x128, a 64x64 patch (8x8 cells) at (16, 16) moving by one cell (8, 8) px per frame
    frames, top_left = moving_texture_frames(T, shift_xy=(8, 8), size_hw=(128, 128), patch=64, start_xy=(16, 16))
    return frames, top_left - top_left[0]  # T 2 displacement (x, y)


# ---- coordinate conventions -------------------------------------------------------------------------------------


def test_cell_centres_at_stride8_offset():
    uv = torch.tensor([[0.0, 0.0], [3.0, 1.0]], dtype=torch.float64)
    xy = grid_to_image_xy(uv, (240, 320), (30, 40))
    assert xy.tolist() == [[3.5, 3.5], [27.5, 11.5]]  # 8 j + 3.5
    back = image_to_grid(torch.tensor([[123.25, 77.0]], dtype=torch.float64), (240, 320), (30, 40))
    torch.testing.assert_close(
        grid_to_image_xy(back, (240, 320), (30, 40)), torch.tensor([[123.25, 77.0]], dtype=torch.float64)
    )


def test_binary_encoding_cell_and_background():
    kp = torch.tensor([[0.0, 0.0], [7.4, 8.0], [100.0, 50.0], [5.0, 5.0]])  # cell j covers x in [8j-0.5, 8j+7.5)
    vis = torch.tensor([True, True, True, False])
    labels = encode_keypoints(kp, vis, (64, 128), (8, 16), "binary")  # J+1 h w
    assert labels.shape == (5, 8, 16)
    assert labels[0, 0, 0] == 1 and labels[1, 1, 0] == 1 and labels[2, 6, 12] == 1  # (x, y) -> [row, col]
    assert labels[:4].sum().item() == 3 and labels[3].sum() == 0  # invisible: zero channel
    torch.testing.assert_close(labels.sum(0), torch.ones(8, 16))  # background completes each cell


def test_decode_round_trips():
    kp = torch.tensor([[37.3, 41.8], [90.6, 20.1]])
    vis = torch.ones(2, dtype=torch.bool)
    binary = encode_keypoints(kp, vis, (64, 128), (8, 16), "binary")[:2]
    xy, score = decode_keypoints(binary, (64, 128), "argmax")
    assert xy.tolist() == [[35.5, 43.5], [91.5, 19.5]] and score.tolist() == [1.0, 1.0]
    gauss = encode_keypoints(kp, vis, (64, 128), (8, 16), "gaussian", sigma=1.0)[:2]
    xy, _ = decode_keypoints(gauss, (64, 128), "soft_topk", topk=25, radius=2)
    assert (xy - kp).abs().max() < 0.25  # sub-cell position (window-truncation bias)


def test_soft_topk_does_not_average_distant_modes():
    labels = torch.zeros(1, 8, 16)
    labels[0, 1, 1], labels[0, 6, 14] = 1.0, 0.9  # two modes far apart
    labels[0, 1, 2] = 0.5  # a neighbour of the stronger one
    xy, _ = decode_keypoints(labels, (64, 128), "soft_topk", topk=5, radius=2)
    u_expected = (1 * 1.0 + 2 * 0.5) / 1.5  # only the near mode counts
    assert xy[0].tolist() == pytest.approx([(u_expected + 0.5) * 8 - 0.5, 11.5])


@pytest.mark.parametrize("image_hw", [(64, 128), (60, 100)])  # 60x100: grid 8x13, padded as the network rounds up
def test_matches_grid_to_image_upsampling(image_hw):
    grid_hw = feature_grid(image_hw)
    for xy0 in ([37.3, 41.8], [97.0, 57.2]):
        labels = encode_keypoints(torch.tensor([xy0]), torch.tensor([True]), image_hw, grid_hw)[:1]
        up = grid_to_image(labels, image_hw)  # 1 H W (bilinear)
        iy, ix = divmod(int(up[0].flatten().argmax()), image_hw[1])
        xy, _ = decode_keypoints(labels, image_hw, "argmax")
        assert abs(ix - xy[0, 0]) <= 0.5 and abs(iy - xy[0, 1]) <= 0.5  # same cell-centre convention
        assert abs(xy[0, 0] - xy0[0]) <= 4 and abs(xy[0, 1] - xy0[1]) <= 4


# ---- tracking ---------------------------------------------------------------------------------------------------


def test_argmax_tracks_patch_exactly_at_cell_centres(propagator):
    frames, disp = _video()
    kp0 = np.array(
        [
            [19.5, 27.5],
            [43.5, 51.5],
            [75.5, 19.5],  # on the patch (cell centres)
            [115.5, 11.5],  # static background, never covered
            [50.0, 50.0],
        ]
    )  # not visible in frame 0
    vis0 = np.array([True, True, True, True, False])
    tracker = PointerKeypointTracker(TextureEmbedder(), propagator, encode="binary", decode="argmax")
    track = tracker.track(frames, kp0, vis0)
    assert track.xy.shape == (5, 5, 2)
    expected = kp0[None, :3] + disp[:, None]  # T 3 2
    np.testing.assert_allclose(track.xy[:, :3], expected, atol=1e-4)  # to the pixel (exact cell centres)
    np.testing.assert_allclose(track.xy[:, 3], np.broadcast_to(kp0[3], (5, 2)), atol=1e-4)
    assert np.isnan(track.xy[:, 4]).all() and not track.visible[:, 4].any() and track.visible[:, :4].all()
    assert (track.score[1:, :4] > 0.5).all()


def test_sub_cell_positions_binary_vs_gaussian(propagator):
    frames, disp = _video()
    kp0 = np.array([[37.3, 41.8], [50.6, 34.1], [44.2, 57.7]])  # patch interior, off the cell centres
    expected = kp0[None] + disp[:, None]
    binary = PointerKeypointTracker(TextureEmbedder(), propagator, "binary", decode="argmax")(frames, kp0)
    err_b = np.abs(binary[1:] - expected[1:])
    assert err_b.max() <= 4.0 + 1e-4 and err_b.max() > 1.0  # within the stride-8 cell, not exact
    gauss = PointerKeypointTracker(
        TextureEmbedder(), propagator, "gaussian", sigma=1.0, decode="soft_topk", topk=25, radius=2
    )(frames, kp0)
    assert np.abs(gauss - expected).max() < 0.5  # sub-cell: within half a pixel


def test_identity_baseline_and_input_errors():
    frames = np.zeros((4, 16, 16, 3), np.uint8)
    kp0 = np.array([[1.0, 2.0], [3.0, 4.0]])
    out = IdentityKeypointTracker()(frames, kp0, np.array([True, False]))
    assert out.shape == (4, 2, 2) and (out[:, 0] == [1.0, 2.0]).all() and np.isnan(out[:, 1]).all()
    with pytest.raises(InputError, match="uint8 T H W 3"):
        IdentityKeypointTracker()(frames[0], kp0)
    with pytest.raises(InputError, match="visible0"):
        IdentityKeypointTracker()(frames, kp0, np.array([True]))
    with pytest.raises(InputError, match="encode"):
        PointerKeypointTracker(TextureEmbedder(), None, encode="disk")


def test_skeleton_pictures(tmp_path):
    import cv2

    from vidcolor.viz.skeleton import GT_COLOR, PRED_COLOR, draw_frames, save_strip, save_video

    frames = np.zeros((3, 40, 60, 3), np.uint8)
    pred = np.array([[[10.0, 10.0], [30.0, 20.0], [np.nan, np.nan]]] * 3)  # T J 2 (x, y)
    gt = pred + [[[0.0, 0.0], [20.0, 10.0], [0.0, 0.0]]]
    gt[:, 2] = (5.0, 5.0)  # finite but invisible
    visible = np.array([[True, True, False]] * 3)
    drawn = draw_frames(frames, pred, gt, edges=[(0, 1)], visible=visible)
    assert tuple(drawn[0, 10, 10]) == PRED_COLOR and tuple(drawn[0, 30, 50]) == GT_COLOR  # [row=y, col=x]
    assert tuple(drawn[0, 15, 20]) != (0, 0, 0)  # the edge between the two
    assert not drawn[0, 3:8, 3:8].any()  # invisible GT joint: not drawn
    strip = save_strip(tmp_path / "s.png", frames, pred, gt, visible=visible, max_frames=2)
    img = cv2.imread(str(strip))
    assert img.shape == (40, 120, 3) and tuple(img[10, 10][::-1]) == PRED_COLOR  # RGB written as BGR
    video = save_video(tmp_path / "s.mp4", frames, pred, gt, visible=visible, fps=5)
    assert video.stat().st_size > 0 and not list(tmp_path.glob(".*tmp*"))
