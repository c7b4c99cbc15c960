"""Colorization-vs-tracking failure analysis: contingency table and odds ratio on hand-made numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vidcolor.metrics.colorization import (
    contingency,
    failure_odds_ratio,
    frame_object_events,
    jaccard,
    odds_ratio,
)


def test_odds_ratio_hand_table():
    est, lo, hi, corrected = odds_ratio(8, 2, 2, 8)
    assert est == pytest.approx(16.0) and not corrected
    se = math.sqrt(1 / 8 + 1 / 2 + 1 / 2 + 1 / 8)  # = 1.0607
    assert lo == pytest.approx(16 * math.exp(-1.959964 * se), rel=1e-5)
    assert hi == pytest.approx(16 * math.exp(1.959964 * se), rel=1e-5)
    assert lo < 16 < hi and lo > 1  # 8/2/2/8 is significant at 5%


def test_odds_ratio_independent_is_one():
    est, lo, hi, _ = odds_ratio(5, 10, 20, 40)  # rows proportional -> independent
    assert est == pytest.approx(1.0) and lo < 1 < hi


def test_zero_cell_haldane_anscombe():
    est, lo, hi, corrected = odds_ratio(10, 0, 5, 5)
    assert corrected
    assert est == pytest.approx((10.5 * 5.5) / (0.5 * 5.5))  # = 21
    assert math.isfinite(lo) and math.isfinite(hi)
    est0, *_ = odds_ratio(10, 0, 5, 5, correction=0.0)
    assert est0 == math.inf


def test_contingency_counts():
    track = np.array([1, 1, 1, 0, 0, 0, 0], bool)
    color = np.array([1, 1, 0, 1, 0, 0, 0], bool)
    assert contingency(track, color) == (2, 1, 1, 3)


def test_failure_odds_ratio_median_rule():
    # 8 events where the tracker fails (J 0.2) and 8 where it works (J 0.9);
    # colour errors: failing tracks mostly high, working tracks mostly low
    j = np.array([0.2] * 10 + [0.9] * 10)
    err = np.array([9, 9, 9, 9, 9, 9, 9, 9, 1, 1] + [1, 1, 1, 1, 1, 1, 1, 1, 9, 9], float)
    r = failure_odds_ratio(j, err)
    assert r.color_threshold_rule == "median" and r.color_threshold == pytest.approx(5.0)
    assert (r.a, r.b, r.c, r.d) == (8, 2, 2, 8)
    assert r.odds_ratio == pytest.approx(16.0)
    fixed = failure_odds_ratio(j, err, color_threshold=20.0)  # nothing fails colorization
    assert fixed.color_threshold_rule == "fixed" and fixed.corrected and (fixed.a, fixed.c) == (0, 0)
    assert fixed.odds_ratio == pytest.approx(1.0)  # (0.5*10.5) / (10.5*0.5)
    assert set(r.to_dict()) >= {"odds_ratio", "ci_low", "ci_high", "a", "b", "c", "d"}


def test_nan_events_are_dropped():
    j = np.array([0.2, np.nan, 0.9, 0.9])
    err = np.array([5.0, 3.0, np.nan, 1.0])
    r = failure_odds_ratio(j, err, color_threshold=2.0)
    assert r.a + r.b + r.c + r.d == 2


def test_jaccard_and_events():
    gt = np.zeros((3, 4, 4), int)
    gt[:, :2, :2] = 1  # object 1: top-left 2x2
    gt[:, 2:, 2:] = 2  # object 2: bottom-right 2x2
    gt[2, 2:, 2:] = 0  # object 2 absent in frame 2
    pred = gt.copy()
    pred[1, :2, :2] = 0
    pred[1, 0, :2] = 1  # frame 1, object 1: half of it -> J 0.5
    err = np.zeros((3, 4, 4), np.float32)
    err[1, :2, :2] = 4.0  # colour wrong on object 1 in frame 1
    j, e = frame_object_events(pred, gt, err)  # frames 1, 2 x objects 1, 2
    np.testing.assert_allclose(j, [0.5, 1.0, 1.0, np.nan])
    np.testing.assert_allclose(e, [4.0, 0.0, 0.0, np.nan])
    assert jaccard(np.zeros((2, 2)), np.zeros((2, 2))) == 1.0
    j_all, _ = frame_object_events(pred, gt, err, skip_first=False)
    assert len(j_all) == 6
