"""PCK on small cases computed by hand: both JHMDB protocols, first frame skipped, invisible joints ignored,
distance == threshold counts, NaN predictions are misses, BADJA's sqrt(mask area)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchmetrics.utilities.data import dim_zero_sum

from vidcolor.metrics.pck import PCK, pck, reference_size


def _case():
    """3 frames, 5 joints. GT box of the visible joints: 30 x 40 (diagonal 50) on every frame.

    crw ref = 0.6 * 50 = 30 -> thresholds 3, 6, 9, 12, 15; bbox ref = max(30, 40) = 40 -> 4, 8, 12, 16, 20.
    Joint E is never visible (far away: it would change the box if it counted); D is invisible in frame 2.
    """
    box = np.array([[0, 0], [30, 0], [30, 40], [0, 40], [1000, 1000]], float)  # A B C D E
    gt = np.stack([box] * 3)  # T J 2
    visible = np.ones((3, 5), bool)
    visible[:, 4] = False
    visible[2, 3] = False
    pred = gt.copy()
    pred[0] += 500.0  # frame 0 all wrong: must be skipped
    pred[1, 0] += (9, 12)  # A: d = 15
    pred[1, 1] += (0, 3)  # B: d = 3  (== crw threshold at 0.1)
    pred[1, 2] += (6, 8)  # C: d = 10
    pred[1, 3] = np.nan  # D: no prediction -> miss
    pred[2, 1] += (12, 16)  # B: d = 20 (== bbox threshold at 0.5); A: d = 0
    pred[2, 2] += (0, 3)  # C: d = 3
    pred[:, 4] = -77.0  # E: invisible, ignored
    return pred, gt, visible


def test_reference_sizes():
    pred, gt, visible = _case()
    np.testing.assert_allclose(reference_size(gt, visible, "crw"), [30.0] * 3)
    np.testing.assert_allclose(reference_size(gt, visible, "bbox"), [40.0] * 3)
    np.testing.assert_allclose(reference_size(gt, visible, "badja", mask_area=[4, 9, 16]), [2, 3, 4])


def test_crw_protocol_by_hand():
    out = pck(*_case(), protocol="crw")
    # per joint over frames 1-2: A d=(15, 0), B (3, 20), C (10, 3), D (NaN) -> mean over the 4 joints counted
    assert out["protocol"] == "crw"
    assert out["pck@0.1"] == pytest.approx((1 / 2 + 1 / 2 + 1 / 2 + 0) / 4)
    assert out["pck@0.3"] == pytest.approx((1 / 2 + 1 / 2 + 1 / 2 + 0) / 4)  # C: 10 > 9
    assert out["pck@0.4"] == pytest.approx((1 / 2 + 1 / 2 + 1 + 0) / 4)
    assert out["pck@0.5"] == pytest.approx((1 + 1 / 2 + 1 + 0) / 4)  # A: 15 <= 15 counts


def test_bbox_protocol_by_hand():
    out = pck(*_case(), protocol="bbox")
    assert out["protocol"] == "bbox"
    assert out["pck@0.2"] == pytest.approx((1 / 2 + 1 / 2 + 1 / 2 + 0) / 4)
    assert out["pck@0.3"] == pytest.approx((1 / 2 + 1 / 2 + 1 + 0) / 4)  # C: 10 <= 12
    assert out["pck@0.4"] == pytest.approx((1 + 1 / 2 + 1 + 0) / 4)  # A: 15 <= 16
    assert out["pck@0.5"] == pytest.approx((1 + 1 + 1 + 0) / 4)  # B: 20 <= 20 counts


def test_first_frame_and_pooled_average():
    pred, gt, visible = _case()
    # frame 0 counted: A B C D get one more (wrong) sample each -> (2/3 + 1/3 + 2/3 + 0/2) / 4
    assert pck(pred, gt, visible, "crw", skip_first=False)["pck@0.5"] == pytest.approx((2 / 3 + 1 / 3 + 2 / 3) / 4)
    # "all": 7 counted (A, B, C twice, D once); hits at 0.1: A, B, C once each
    assert pck(pred, gt, visible, "crw", average="all")["pck@0.1"] == pytest.approx(3 / 7)


def test_badja_protocol():
    gt = np.zeros((2, 2, 2))
    visible = np.ones((2, 2), bool)
    pred = gt.copy()
    pred[1, 0] = (2.0, 0.0)  # d = 2   == 0.2 * sqrt(100)
    pred[1, 1] = (0.0, 2.5)  # d = 2.5 >  2
    out = pck(pred, gt, visible, "badja", alphas=(0.2, 0.25), mask_area=np.array([1.0, 100.0]))
    assert out == {"protocol": "badja", "pck@0.2": 0.5, "pck@0.25": 1.0}
    with pytest.raises(ValueError, match="mask_area"):
        pck(pred, gt, visible, "badja")


def test_metric_pools_videos_per_joint():
    pred, gt, visible = _case()
    metric = PCK(num_joints=5, protocol="crw")
    metric.update(pred, gt, visible)
    # a second video where every joint is exact: per-joint pooling over both videos
    metric.update(torch.from_numpy(gt), torch.from_numpy(gt), torch.from_numpy(visible))
    out = metric.compute()
    assert set(out) == {"pck@0.1", "pck@0.2", "pck@0.3", "pck@0.4", "pck@0.5"}
    # @0.1 per joint: A 3/4, B 3/4, C 3/4, D 1/2 (D: NaN, then exact once)
    assert out["pck@0.1"].item() == pytest.approx((3 / 4 * 3 + 1 / 2) / 4)
    # sum states: two metrics' states add up to one metric that saw both videos (what DDP's sum reduction does)
    a, b = PCK(num_joints=5), PCK(num_joints=5)
    a.update(pred, gt, visible)
    b.update(gt, gt, visible)
    assert torch.equal(a.hits + b.hits, metric.hits) and torch.equal(a.counts + b.counts, metric.counts)
    assert metric._reductions["hits"] is dim_zero_sum and metric._reductions["counts"] is dim_zero_sum
