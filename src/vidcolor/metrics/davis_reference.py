"""A literal per-frame transcription of the official davis2017-evaluation metrics (davis2017/metrics.py).

Slow on purpose: it is the reference that the fast scorer in `metrics/davis.py` is tested (tests/) and benchmarked
(scripts/bench_metrics.py) against, kept in one place.
"""

from __future__ import annotations

import cv2
import numpy as np

BOUND_TH = 0.008


def official_seg2bmap(seg):
    seg = seg.astype(bool)
    e, s, se = np.zeros_like(seg), np.zeros_like(seg), np.zeros_like(seg)
    e[:, :-1] = seg[:, 1:]
    s[:-1, :] = seg[1:, :]
    se[:-1, :-1] = seg[1:, 1:]
    b = seg ^ e | seg ^ s | seg ^ se
    b[-1, :] = seg[-1, :] ^ e[-1, :]
    b[:, -1] = seg[:, -1] ^ s[:, -1]
    b[-1, -1] = 0
    return b


def official_disk(radius):
    """skimage.morphology.disk(radius): x^2 + y^2 <= r^2 on the integer grid."""
    grid = np.arange(-radius, radius + 1)
    x, y = np.meshgrid(grid, grid)
    return (x**2 + y**2 <= radius**2).astype(np.uint8)


def official_f_measure(foreground_mask, gt_mask, void_pixels=None, bound_th=BOUND_TH):
    if void_pixels is not None:
        foreground_mask = foreground_mask & ~void_pixels
        gt_mask = gt_mask & ~void_pixels
    bound_pix = bound_th if bound_th >= 1 else np.ceil(bound_th * np.linalg.norm(foreground_mask.shape))
    fg_boundary = official_seg2bmap(foreground_mask)
    gt_boundary = official_seg2bmap(gt_mask)
    fg_dil = cv2.dilate(fg_boundary.astype(np.uint8), official_disk(bound_pix).astype(np.uint8))
    gt_dil = cv2.dilate(gt_boundary.astype(np.uint8), official_disk(bound_pix).astype(np.uint8))
    gt_match = gt_boundary * fg_dil
    fg_match = fg_boundary * gt_dil
    n_fg, n_gt = np.sum(fg_boundary), np.sum(gt_boundary)
    if n_fg == 0 and n_gt > 0:
        precision, recall = 1, 0
    elif n_fg > 0 and n_gt == 0:
        precision, recall = 0, 1
    elif n_fg == 0 and n_gt == 0:
        precision, recall = 1, 1
    else:
        precision, recall = np.sum(fg_match) / float(n_fg), np.sum(gt_match) / float(n_gt)
    return 0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)


def official_iou(annotation, segmentation, void_pixels=None):
    if void_pixels is not None:
        annotation = annotation & ~void_pixels
        segmentation = segmentation & ~void_pixels
    inters = np.sum(segmentation & annotation)
    union = np.sum(segmentation | annotation)
    return 1 if np.isclose(union, 0) else inters / union


def reference_jf(gt_raw: np.ndarray, pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Official semi-supervised J, F of one sequence: `float N T-2` each, objects 1..max id of frame 0, frames
    1..T-2. gt_raw: `uint8 T H W` ids with void 255 kept; pred: `uint8 T H W` ids."""
    void = gt_raw == 255  # T H W
    gt = np.where(void, 0, gt_raw)
    num_objects = int(gt[0].max())
    frames = range(1, len(gt) - 1)
    j = np.array(
        [[official_iou(gt[t] == k, pred[t] == k, void[t]) for t in frames] for k in range(1, num_objects + 1)],
        np.float64,
    )
    f = np.array(
        [[official_f_measure(pred[t] == k, gt[t] == k, void[t]) for t in frames] for k in range(1, num_objects + 1)],
        np.float64,
    )
    return j, f
