"""Are tracking failures also colorization failures? (paper Sec. 4.5, Fig. 8: odds ratio 2.3)

One event per (frame, object): the tracker *fails* when the region similarity J of its mask is below
`j_threshold` (default 0.5); the colorizer *fails* when the mean ab error (Lab units) inside the object's ground-truth
mask is above `color_threshold`. The paper states neither threshold; by default the color threshold is the MEDIAN
of the errors over the whole set (so "failure" means "worse than typical", whatever the model's overall accuracy),
or a fixed value when one is given. The reference frame (frame 0) is left out: it is given, not predicted.

Contingency table (rows: tracking, columns: colorization):

                      color fails   color ok
    track fails           a            b
    track ok              c            d

odds ratio = (a d) / (b c); 1 means independent events. Zero cells: the Haldane-Anscombe correction adds 0.5 to
every cell when any cell is 0 (the estimate and its CI are then finite). 95% CI: exp(log OR +- 1.96 SE) with
SE = sqrt(1/a + 1/b + 1/c + 1/d) (Woolf). Also the color errors of colorization (`ab_error_map`, `color_error`).
Pure arrays in, numbers out; no disk.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from vidcolor.data.color import rgb_to_lab
from vidcolor.errors import InputError

Z95 = 1.959963984540054
# mean |ab| (Lab units) above which a video counts as "in color", so that its frames serve as ground truth
COLOR_VIDEO_MIN_AB = 2.0


@dataclass(frozen=True)
class OddsRatio:
    a: int  # track fails, color fails
    b: int  # track fails, color ok
    c: int  # track ok, color fails
    d: int  # track ok, color ok
    odds_ratio: float
    ci_low: float
    ci_high: float
    corrected: bool  # Haldane-Anscombe +0.5 applied (some cell was 0)
    j_threshold: float
    color_threshold: float
    color_threshold_rule: str  # "median" or "fixed"

    def to_dict(self) -> dict:
        return asdict(self)


def odds_ratio(a: int, b: int, c: int, d: int, correction: float = 0.5) -> tuple[float, float, float, bool]:
    """(odds ratio, 95% CI low, high, corrected?) of a 2x2 table; `correction` is added to all cells if any is 0."""
    cells = np.array([a, b, c, d], dtype=np.float64)
    if (cells < 0).any():
        raise ValueError(f"contingency cells must be counts >= 0, got {cells.tolist()}")
    corrected = bool((cells == 0).any())
    if corrected:
        cells = cells + correction
    a_, b_, c_, d_ = cells
    if corrected and correction == 0:  # no correction asked for: undefined cells give inf / nan honestly
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.float64(a_ * d_) / (b_ * c_)), float("nan"), float("nan"), True
    log_or = math.log(a_ * d_ / (b_ * c_))
    se = math.sqrt((1.0 / cells).sum())
    return math.exp(log_or), math.exp(log_or - Z95 * se), math.exp(log_or + Z95 * se), corrected


def contingency(track_fail: np.ndarray, color_fail: np.ndarray) -> tuple[int, int, int, int]:
    """Counts (a, b, c, d) of two boolean event arrays of the same shape (see the table above)."""
    t, c = np.asarray(track_fail, bool).ravel(), np.asarray(color_fail, bool).ravel()
    if t.shape != c.shape:
        raise ValueError(f"event arrays differ in length: {t.shape} vs {c.shape}")
    return int((t & c).sum()), int((t & ~c).sum()), int((~t & c).sum()), int((~t & ~c).sum())


def failure_odds_ratio(
    j: np.ndarray,
    color_err: np.ndarray,
    j_threshold: float = 0.5,
    color_threshold: float | None = None,
    correction: float = 0.5,
) -> OddsRatio:
    """Odds ratio between tracking failure (J < j_threshold) and colorization failure (error > color_threshold,
    default the median of `color_err`). j, color_err: one value per (frame, object) event, same length; NaN
    events (e.g. an object absent from the ground truth of that frame) are dropped."""
    j, err = np.asarray(j, np.float64).ravel(), np.asarray(color_err, np.float64).ravel()
    if j.shape != err.shape:
        raise ValueError(f"J and color error differ in length: {j.shape} vs {err.shape}")
    keep = ~(np.isnan(j) | np.isnan(err))
    j, err = j[keep], err[keep]
    if len(j) == 0:
        raise ValueError("no (frame, object) events to analyse")
    rule = "median" if color_threshold is None else "fixed"
    thr = float(np.median(err)) if color_threshold is None else float(color_threshold)
    a, b, c, d = contingency(j < j_threshold, err > thr)
    est, lo, hi, corrected = odds_ratio(a, b, c, d, correction)
    return OddsRatio(a, b, c, d, est, lo, hi, corrected, float(j_threshold), thr, rule)


def jaccard(pred: np.ndarray, gt: np.ndarray) -> float:
    """Region similarity J = |pred & gt| / |pred | gt| of two boolean masks; 1 when both are empty (DAVIS rule)."""
    pred, gt = np.asarray(pred, bool), np.asarray(gt, bool)
    union = np.logical_or(pred, gt).sum()
    return 1.0 if union == 0 else float(np.logical_and(pred, gt).sum() / union)


def frame_object_events(
    pred_masks: np.ndarray,
    gt_masks: np.ndarray,
    ab_error: np.ndarray,
    object_ids: list[int] | None = None,
    skip_first: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Per (frame, object) J and mean colorization error inside the GT mask.

    pred_masks, gt_masks: ``int T H W`` object ids (0 = background); ab_error: ``float T H W`` per-pixel ab
    distance of the colorized video to the true colors (`ab_error_map`).
    Returns (j, color_err), each ``float64 E`` with E = frames x objects, frame-major; an object absent from a
    frame's ground truth gives NaN (dropped by `failure_odds_ratio`).
    """
    pred_masks, gt_masks, ab_error = np.asarray(pred_masks), np.asarray(gt_masks), np.asarray(ab_error)
    if not (pred_masks.shape == gt_masks.shape == ab_error.shape):
        raise ValueError(f"shapes differ: pred {pred_masks.shape}, gt {gt_masks.shape}, error {ab_error.shape}")
    ids = object_ids if object_ids is not None else [int(i) for i in np.unique(gt_masks) if i != 0]
    js, errs = [], []
    for t in range(1 if skip_first else 0, len(gt_masks)):
        for k in ids:
            gt = gt_masks[t] == k
            if not gt.any():
                js.append(np.nan)
                errs.append(np.nan)
                continue
            js.append(jaccard(pred_masks[t] == k, gt))
            errs.append(float(ab_error[t][gt].mean()))
    return np.array(js, np.float64), np.array(errs, np.float64)


def ab_error_map(pred_rgb: np.ndarray, true_rgb: np.ndarray) -> np.ndarray:
    """Per-pixel L2 distance in Lab ab between two videos ``uint8 T H W 3`` -> ``float32 T H W``."""
    if pred_rgb.shape != true_rgb.shape:
        raise InputError(f"colorized {pred_rgb.shape} and ground truth {true_rgb.shape} differ in shape")
    d = rgb_to_lab(pred_rgb)[..., 1:] - rgb_to_lab(true_rgb)[..., 1:]
    return np.sqrt((d.astype(np.float32) ** 2).sum(-1))


def color_error(pred_rgb: np.ndarray, true_rgb: np.ndarray) -> np.ndarray:
    """Mean ab L2 distance per frame: ``float64 T`` (Lab units; ab spans about [-110, 110])."""
    return ab_error_map(pred_rgb, true_rgb).reshape(len(pred_rgb), -1).mean(1).astype(np.float64)


def is_color_video(rgb: np.ndarray) -> bool:
    """Is a video ``uint8 T H W 3`` in color (mean |ab| above COLOR_VIDEO_MIN_AB), so that it can score itself?"""
    return float(np.abs(rgb_to_lab(rgb)[..., 1:]).mean()) > COLOR_VIDEO_MIN_AB


def score_colorization(colorized: np.ndarray, frames: np.ndarray, reference_frames) -> dict:
    """How far a colorization ``uint8 T H W 3`` is from the true colors of `frames` (the same video, as read):
    {"in_color": False} for a gray video (no ground truth), else also "color_error_per_frame" (`color_error`,
    rounded to 1e-4) and "color_error_mean" over the frames that are not references (None when every frame is
    one: no score, not a zero)."""
    if not is_color_video(frames):
        return {"in_color": False}
    err = color_error(colorized, frames)  # T, Lab ab units
    others = [t for t in range(len(frames)) if t not in set(reference_frames)]
    return {
        "in_color": True,
        "color_error_per_frame": [round(float(e), 4) for e in err],
        "color_error_mean": float(err[others].mean()) if others else None,
    }
