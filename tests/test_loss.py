"""Eq. 3: the colorization cross-entropy through the pointer, against a hand computation, and learning on real video."""

import math

import cv2
import numpy as np
import pytest
import torch

from vidcolor.data.color import ab_at_resolution, fit_centroids, gray_input, rgb_to_lab
from vidcolor.model.embed import EmbeddingNet
from vidcolor.model.loss import AB_SCALE, ColorizationLoss, colorization_loss, regression_loss


def loop_loss(emb, bins, reference_frames, radius=None):
    """Eq. 1-3 with explicit loops: softmax over every position of every reference frame, target = last frame
    (with a radius: only reference positions with |dy|, |dx| <= radius of the target position)."""
    b, t, d, h, w = emb.shape
    total, correct, n = 0.0, 0, 0
    for bi in range(b):
        for ty in range(h):
            for tx in range(w):
                refs = [
                    (r, y, x)
                    for r in range(reference_frames)
                    for y in range(h)
                    for x in range(w)
                    if radius is None or (abs(y - ty) <= radius and abs(x - tx) <= radius)
                ]
                f_j = emb[bi, -1, :, ty, tx]
                logits = [float(emb[bi, r, :, y, x] @ f_j) for r, y, x in refs]
                z = max(logits)
                weights = [math.exp(v - z) for v in logits]
                s = sum(weights)
                y_j = [0.0] * 16
                for (r, y, x), wt in zip(refs, weights):
                    y_j[int(bins[bi, r, y, x])] += wt / s
                target = int(bins[bi, -1, ty, tx])
                total += -math.log(max(y_j[target], 1e-8))
                correct += int(np.argmax(y_j) == target)
                n += 1
    return total / n, correct / n


def test_two_position_case_by_hand():
    # one reference frame, 1x2 grid, D = 1: target position 0 has f=1, refs have f = 2 (bin 0) and 0 (bin 1)
    emb = torch.tensor([2.0, 0.0, 1.0, -1.0]).reshape(1, 2, 1, 1, 2)  # B T D h w
    bins = torch.tensor([[[[0, 1]], [[0, 0]]]])  # B T h w: refs (0, 1); both targets want bin 0
    out = colorization_loss(emb, bins, num_colors=2, reference_frames=1)
    p0 = math.exp(2) / (math.exp(2) + 1)  # target 0: logits 2*1, 0*1
    p1 = math.exp(-2) / (math.exp(-2) + 1)  # target 1: logits 2*-1, 0*-1
    assert out.loss.item() == pytest.approx((-math.log(p0) - math.log(p1)) / 2, rel=1e-6)
    assert out.acc.item() == pytest.approx(0.5)  # target 0 right (bin 0), target 1 wrong


def test_matches_loops_three_references():
    torch.manual_seed(0)
    emb = torch.randn(2, 4, 3, 2, 3)  # B T D h w
    bins = torch.randint(0, 16, (2, 4, 2, 3))
    out = colorization_loss(emb, bins, num_colors=16, reference_frames=3)
    loss, acc = loop_loss(emb, bins, 3)
    assert out.loss.item() == pytest.approx(loss, rel=1e-5)
    assert out.acc.item() == pytest.approx(acc)


@pytest.mark.parametrize("radius", [0, 1, 2])
def test_training_radius_matches_loops(radius):
    torch.manual_seed(1)
    emb = torch.randn(2, 4, 3, 4, 5)  # B T D h w
    bins = torch.randint(0, 16, (2, 4, 4, 5))
    out = colorization_loss(emb, bins, num_colors=16, reference_frames=3, radius=radius)
    loss, acc = loop_loss(emb, bins, 3, radius=radius)
    assert out.loss.item() == pytest.approx(loss, rel=1e-5)
    assert out.acc.item() == pytest.approx(acc)
    if radius == 2:  # a radius that does not reach every position changes the loss
        assert out.loss.item() != pytest.approx(colorization_loss(emb, bins, 16, 3).loss.item(), rel=1e-4)


def test_target_is_last_frame_and_all_references_count():
    # target colour 5 exists only in reference frame 2 (the third): perfect pointing needs all 3 frames
    emb = torch.zeros(1, 4, 2, 1, 1)
    emb[0, :, 0] = torch.tensor([-5.0, -5.0, 5.0, 5.0]).reshape(4, 1, 1)
    bins = torch.tensor([1, 2, 5, 5]).reshape(1, 4, 1, 1)
    out = colorization_loss(emb, bins, num_colors=16, reference_frames=3)
    assert out.acc.item() == 1.0 and out.loss.item() < 1e-6
    out2 = colorization_loss(emb, bins, num_colors=16, reference_frames=2)  # frame 2 no longer a reference
    assert out2.acc.item() == 0.0 and out2.loss.item() > 10


def test_stable_with_no_mass_on_target_bin():
    emb = torch.randn(1, 4, 8, 4, 4) * 100  # very peaked softmax
    bins = torch.zeros(1, 4, 4, 4, dtype=torch.long)
    bins[:, -1] = 3  # target bin absent from the references: y_j[3] = 0
    emb.requires_grad_(True)
    out = colorization_loss(emb, bins, num_colors=16)
    out.loss.backward()
    assert torch.isfinite(out.loss) and out.loss.item() == pytest.approx(-math.log(1e-8), rel=1e-4)
    assert torch.isfinite(emb.grad).all()


def test_float32_under_bf16_autocast():
    """trainer.precision=bf16-mixed: the pointer and log still run in float32 (same value as without autocast)."""
    torch.manual_seed(0)
    emb = torch.randn(1, 4, 64, 4, 4) * 3
    bins = torch.randint(0, 16, (1, 4, 4, 4))
    ref = colorization_loss(emb, bins, 16)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        got = colorization_loss(emb.bfloat16().float(), bins, 16)
        bf16 = colorization_loss(emb.bfloat16(), bins, 16)
    assert got.loss.dtype == torch.float32 and bf16.loss.dtype == torch.float32
    assert got.loss.item() == pytest.approx(colorization_loss(emb.bfloat16().float(), bins, 16).loss.item(), rel=1e-6)
    assert bf16.loss.item() == pytest.approx(got.loss.item(), rel=1e-6)  # bf16 input upcast before the einsum
    assert abs(got.loss.item() - ref.loss.item()) < 0.5  # only input rounding differs


def test_module_quantizes_ab_with_centroids():
    centroids = torch.tensor([[0.0, 0.0], [50.0, 0.0], [0.0, 50.0]])
    ab = torch.zeros(1, 4, 2, 2, 2)
    ab[:, :, 0, 0, 0] = 48.0  # position (0, 0) near centroid 1 in every frame
    emb = torch.randn(1, 4, 4, 2, 2)
    bins = torch.zeros(1, 4, 2, 2, dtype=torch.long)
    bins[:, :, 0, 0] = 1
    expect = colorization_loss(emb, bins, num_colors=3)
    got = ColorizationLoss(centroids)(emb, ab)
    assert got.loss.item() == pytest.approx(expect.loss.item(), rel=1e-6)


@pytest.mark.parametrize("radius", [None, 1])
def test_ab_regression_copies_continuous_ab_by_loops(radius):
    torch.manual_seed(2)
    emb = torch.randn(2, 4, 3, 3, 4)  # B T D h w
    ab = torch.randn(2, 4, 2, 3, 4) * 30  # B T 2 h w
    centroids = torch.randn(16, 2) * 30
    out = regression_loss(emb, ab, centroids, reference_frames=3, radius=radius)
    huber, hits, n = 0.0, 0, 0
    for b in range(2):
        for ty in range(3):
            for tx in range(4):
                refs = [
                    (r, y, x)
                    for r in range(3)
                    for y in range(3)
                    for x in range(4)
                    if radius is None or (abs(y - ty) <= radius and abs(x - tx) <= radius)
                ]
                logits = torch.stack([emb[b, r, :, y, x] @ emb[b, -1, :, ty, tx] for r, y, x in refs])
                wts = torch.softmax(logits, 0)
                y_j = sum(wt * ab[b, r, :, y, x] for wt, (r, y, x) in zip(wts, refs))  # 2
                e = ((y_j - ab[b, -1, :, ty, tx]) / AB_SCALE).abs()
                huber += float(torch.where(e < 1, 0.5 * e**2, e - 0.5).sum())
                near = lambda v: int(((centroids - v) ** 2).sum(1).argmin())
                hits += near(y_j) == near(ab[b, -1, :, ty, tx])
                n += 1
    assert out.loss.item() == pytest.approx(huber / (2 * n), rel=1e-5)  # mean over positions and both channels
    assert out.acc.item() == pytest.approx(hits / n)
    via_module = ColorizationLoss(centroids, radius=radius, regression=True)(emb, ab)
    assert via_module.loss.item() == pytest.approx(out.loss.item(), rel=1e-6)


def real_batch(kinetics_root, size=64):
    """Two real 4-frame 6 fps clips, gray ``B 4 1 H W`` and ab ``B 4 2 h w``, plus centroids fitted on them."""
    from vidcolor.io.video import read_frames_at

    videos = sorted((kinetics_root / "train" / "davis2016").glob("*.mp4"))[:2]
    gray, ab = [], []
    for v in videos:
        rgb = read_frames_at(v, [0.5 + i / 6 for i in range(4)])  # T H W 3
        rgb = np.stack([cv2.resize(f, (size, size), interpolation=cv2.INTER_AREA) for f in rgb])
        gray.append(gray_input(rgb))  # T 1 H W
        ab.append(torch.from_numpy(ab_at_resolution(rgb_to_lab(rgb), (size // 8, size // 8))))  # T 2 h w
    ab = torch.stack(ab)
    centroids = torch.from_numpy(fit_centroids(ab.movedim(2, -1).reshape(-1, 2).numpy(), k=16, n_init=1))
    return torch.stack(gray), ab, centroids


@pytest.mark.shared_data
def test_loss_decreases_on_real_clips(kinetics_root):
    gray, ab, centroids = real_batch(kinetics_root)
    torch.manual_seed(0)
    net = EmbeddingNet(dim=16, backbone_channels=32, head_channels=32)
    criterion = ColorizationLoss(centroids)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    losses = []
    for _ in range(20):
        out = criterion(net(gray), ab)
        opt.zero_grad()
        out.loss.backward()
        opt.step()
        losses.append(out.loss.item())
    assert np.isfinite(losses).all()
    assert np.mean(losses[-5:]) < 0.8 * np.mean(losses[:3]), losses


def test_match_loss_is_pointer_cross_entropy_at_the_known_match():
    from vidcolor.model.loss import match_loss

    torch.manual_seed(2)
    emb = torch.randn(2, 4, 3, 2, 3)  # B T D h w
    match = torch.tensor([[0, 5, -1, 2, -1, 4], [-1, -1, -1, -1, -1, 1]])  # B Q: true cell in frame 2, -1 unknown
    got = match_loss(emb, match, reference_frames=3, temperature=0.5)
    terms = []
    for b in range(2):
        for j in range(6):
            if match[b, j] >= 0:
                logits = emb[b, 2].reshape(3, 6).T @ emb[b, 3].reshape(3, 6)[:, j] / 0.5  # M
                terms.append(-torch.log_softmax(logits, 0)[match[b, j]])
    assert got.item() == pytest.approx(torch.stack(terms).mean().item(), rel=1e-5)
    none = match_loss(emb.requires_grad_(), torch.full((2, 6), -1))
    assert none.item() == 0.0 and none.requires_grad  # no known match: zero, still in the graph
