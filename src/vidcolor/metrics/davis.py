"""DAVIS region (J) and boundary (F) measures, exactly as the official davis2017-evaluation scorer, vectorized.

Official method (davis2017/metrics.py, utils.py, evaluation.py, semi-supervised task):
- J = |gt & pred| / |gt | pred| per object per frame, 1 when both are empty.
- F: boundary maps by `seg2bmap`; each map dilated with a disk of radius ceil(0.008 * ||(H, W)||) (cv2.dilate);
  precision = |pred_b & dil(gt_b)| / |pred_b|, recall = |gt_b & dil(pred_b)| / |gt_b| with the official
  empty-boundary cases; F = 2PR / (P + R), 0 when P + R = 0.
- The first and last frames are excluded; objects are ids 1..N with N = max id of the first GT frame; ids a
  prediction lacks are empty predictions, ids beyond N (in prediction or GT) are ignored.
- Per object: mean, recall (fraction of frames > 0.5), decay (official 4 overlapping quantile bins, first minus last).
- Global: J-Mean = mean over objects of per-object means (same for Recall/Decay, F); J&F-Mean = (J-Mean + F-Mean)/2.
No disk access here: arrays in, numbers out.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from torchmetrics import Metric

BOUND_TH = 0.008


def disk(radius: float) -> np.ndarray:
    """`uint8 (2r+1) (2r+1)` disk, as `skimage.morphology.disk(radius)`: x^2 + y^2 <= r^2 on an integer grid."""
    grid = np.arange(-radius, radius + 1)
    x, y = np.meshgrid(grid, grid)
    return (x**2 + y**2 <= radius**2).astype(np.uint8)


def bound_pixels(height: int, width: int, bound_th: float = BOUND_TH) -> float:
    """Dilation radius in pixels: `bound_th` itself if >= 1, else ceil(bound_th * image diagonal)."""
    return bound_th if bound_th >= 1 else float(np.ceil(bound_th * np.linalg.norm((height, width))))


def seg2bmap(seg: np.ndarray) -> np.ndarray:
    """Boundary map of binary masks `bool ... H W` -> `bool ... H W` (official `_seg2bmap`, batched over leading dims).

    A pixel is boundary when it differs from its east, south or south-east neighbour (outside counts as 0 only for
    the last row/column rules the official code applies).
    """
    seg = np.asarray(seg).astype(bool)
    e = np.zeros_like(seg)
    s = np.zeros_like(seg)
    se = np.zeros_like(seg)
    e[..., :, :-1] = seg[..., :, 1:]
    s[..., :-1, :] = seg[..., 1:, :]
    se[..., :-1, :-1] = seg[..., 1:, 1:]
    b = (seg ^ e) | (seg ^ s) | (seg ^ se)
    b[..., -1, :] = seg[..., -1, :] ^ e[..., -1, :]
    b[..., :, -1] = seg[..., :, -1] ^ s[..., :, -1]
    b[..., -1, -1] = False
    return b


def _dilate(maps: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """cv2.dilate of `bool N H W` maps, frame by frame -> `bool N H W`."""
    return np.stack([cv2.dilate(m.view(np.uint8), kernel) for m in maps]).astype(bool)


def region_jaccard(gt: np.ndarray, pred: np.ndarray, num_objects: int) -> np.ndarray:
    """J for ids 1..N: `int T H W` gt and pred ids -> `float64 N T`. Joint histogram per frame via bincount.

    Full-image batched form, kept as the reference the bounding-box path (`sequence_jf`) is tested against.
    """
    n = num_objects + 1
    out = np.empty((num_objects, len(gt)))
    for t in range(len(gt)):
        g = gt[t].ravel().astype(np.int64)
        p = pred[t].ravel().astype(np.int64)
        g[g >= n] = 0  # ids beyond N are not objects of this sequence
        p[p >= n] = 0
        hist = np.bincount(g * n + p, minlength=n * n).reshape(n, n)  # gt id x pred id
        inter = np.diag(hist)[1:]
        union = hist.sum(1)[1:] + hist.sum(0)[1:] - inter
        with np.errstate(invalid="ignore", divide="ignore"):
            j = inter / union
        j[union == 0] = 1.0
        out[:, t] = j
    return out


def boundary_f(gt: np.ndarray, pred: np.ndarray, bound_th: float = BOUND_TH) -> np.ndarray:
    """Boundary F of binary masks `bool T H W` (gt, pred) -> `float64 T` (official `f_measure` per frame).

    Full-image batched form (reference for `sequence_jf`, which crops to the objects and is ~4x faster).
    """
    gt_b = seg2bmap(gt)
    fg_b = seg2bmap(pred)
    kernel = disk(bound_pixels(*gt.shape[-2:], bound_th))
    gt_dil = _dilate(gt_b, kernel)
    fg_dil = _dilate(fg_b, kernel)
    n_fg = fg_b.sum(axis=(-2, -1)).astype(np.float64)
    n_gt = gt_b.sum(axis=(-2, -1)).astype(np.float64)
    fg_match = (fg_b & gt_dil).sum(axis=(-2, -1))
    gt_match = (gt_b & fg_dil).sum(axis=(-2, -1))
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = np.where(n_fg > 0, fg_match / n_fg, 1.0)  # no predicted boundary: precision 1
        recall = np.where(n_gt > 0, gt_match / n_gt, 1.0)  # no GT boundary: recall 1
    precision = np.where((n_fg > 0) & (n_gt == 0), 0.0, precision)
    recall = np.where((n_fg == 0) & (n_gt > 0), 0.0, recall)
    denom = precision + recall
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(denom == 0, 0.0, 2 * precision * recall / denom)
    return f


def _crop_bmap(seg: np.ndarray) -> np.ndarray:
    """`seg2bmap` of one `uint8 h w` 0/1 crop (2-D fast path, same rules as `seg2bmap`)."""
    b = np.zeros_like(seg)
    c = seg[:-1, :-1]
    b[:-1, :-1] = (c ^ seg[:-1, 1:]) | (c ^ seg[1:, :-1]) | (c ^ seg[1:, 1:])
    b[-1, :-1] = seg[-1, :-1] ^ seg[-1, 1:]
    b[:-1, -1] = seg[:-1, -1] ^ seg[1:, -1]
    return b


def _frame_jf(gt_k: np.ndarray, pred_k: np.ndarray, kernel: np.ndarray) -> tuple[float, float]:
    """J and boundary F of one object in one frame, `uint8 H W` 0/1 masks, computed on the objects' bounding box.

    Why a crop is exact: every boundary pixel of either mask lies in the union's bounding box grown by one pixel
    (clipped to the image, so the official last-row/column rules still apply at the real image edge), dilation
    never creates pixels from outside (cv2's default border is neutral for dilate), and only counts are needed.
    """
    union_mask = gt_k | pred_k
    x, y, w, h = cv2.boundingRect(union_mask)
    if w == 0:  # both empty: J = 1, and no boundaries -> precision = recall = 1
        return 1.0, 1.0
    height, width = gt_k.shape
    y0, y1, x0, x1 = max(y - 1, 0), min(y + h + 1, height), max(x - 1, 0), min(x + w + 1, width)
    g = gt_k[y0:y1, x0:x1]
    p = pred_k[y0:y1, x0:x1]
    inter = cv2.countNonZero(g & p)
    j = inter / cv2.countNonZero(union_mask[y0:y1, x0:x1])
    g_b, p_b = _crop_bmap(g), _crop_bmap(p)
    n_gt, n_fg = cv2.countNonZero(g_b), cv2.countNonZero(p_b)
    if n_fg == 0 and n_gt > 0:
        precision, recall = 1.0, 0.0
    elif n_fg > 0 and n_gt == 0:
        precision, recall = 0.0, 1.0
    elif n_fg == 0 and n_gt == 0:
        precision, recall = 1.0, 1.0
    else:
        precision = cv2.countNonZero(p_b & cv2.dilate(g_b, kernel)) / n_fg
        recall = cv2.countNonZero(g_b & cv2.dilate(p_b, kernel)) / n_gt
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return j, f


def sequence_jf(
    gt: np.ndarray, pred: np.ndarray, bound_th: float = BOUND_TH, void: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Per-object per-frame J and F of one sequence, semi-supervised protocol.

    gt, pred: `int T H W` object ids over ALL frames (T >= 3); pred frames 0 and T-1 are not looked at.
    void: `bool T H W` pixels left out of both J and the boundaries (official: masks x not void), or None.
    Returns (J, F), each `float64 N T-2` for objects 1..N (N = max id of gt[0]) on frames 1..T-2.
    """
    gt = np.asarray(gt)
    pred = np.asarray(pred)
    assert gt.shape == pred.shape and gt.ndim == 3, (gt.shape, pred.shape)
    if void is not None and np.asarray(void).any():
        void = np.asarray(void, bool)
        assert void.shape == gt.shape, (void.shape, gt.shape)
        gt, pred = np.where(void, 0, gt), np.where(void, 0, pred)
    num_objects = int(gt[0].max())
    kernel = disk(bound_pixels(*gt.shape[-2:], bound_th))
    j = np.empty((num_objects, len(gt) - 2))
    f = np.empty((num_objects, len(gt) - 2))
    for t in range(1, len(gt) - 1):
        for k in range(1, num_objects + 1):
            # ids beyond N are ignored: they match no k
            j[k - 1, t - 1], f[k - 1, t - 1] = _frame_jf(
                (gt[t] == k).view(np.uint8), (pred[t] == k).view(np.uint8), kernel
            )
    return j, f


def db_statistics(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, recall, decay) of per-frame values `float T`, as official `db_statistics`.

    Decay: 4 bins at round(linspace(1, T, 5)) - 1, bin i = values[ids[i] : ids[i+1] + 1] (neighbouring bins share
    an edge frame); decay = mean(bin 0) - mean(bin 3). The official code casts ids to uint8, which wraps past 255
    frames; we keep int64 (identical on every DAVIS sequence, all shorter).
    """
    values = np.asarray(values, dtype=np.float64)
    mean = float(np.nanmean(values))
    recall = float(np.nanmean(values > 0.5))
    ids = (np.round(np.linspace(1, len(values), 5) + 1e-10) - 1).astype(np.int64)
    bins = [values[ids[i] : ids[i + 1] + 1] for i in range(4)]
    decay = float(np.nanmean(bins[0]) - np.nanmean(bins[3]))
    return mean, recall, decay


def summarize(per_object: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict:
    """Official global figures from {"<seq>_<k>": (J `T`, F `T`)} -> dict with the golden JSON's keys.

    Keys: "J&F-Mean", "J-Mean", "J-Recall", "J-Decay", "F-Mean", "F-Recall", "F-Decay",
    "per_object": {name: {"J": mean, "F": mean}}.
    """
    stats = {name: (db_statistics(j), db_statistics(f)) for name, (j, f) in per_object.items()}
    if not stats:
        raise ValueError("no objects to summarize")
    js = np.array([s[0] for s in stats.values()])  # O 3
    fs = np.array([s[1] for s in stats.values()])
    out = {
        "J&F-Mean": float((js[:, 0].mean() + fs[:, 0].mean()) / 2),
        "J-Mean": float(js[:, 0].mean()),
        "J-Recall": float(js[:, 1].mean()),
        "J-Decay": float(js[:, 2].mean()),
        "F-Mean": float(fs[:, 0].mean()),
        "F-Recall": float(fs[:, 1].mean()),
        "F-Decay": float(fs[:, 2].mean()),
    }
    out["per_object"] = {name: {"J": s[0][0], "F": s[1][0]} for name, s in stats.items()}
    return out


class DavisJF(Metric):
    """torchmetrics J&F over whole sequences: `update(gt T H W, pred T H W, void T H W | None)` per sequence,
    `compute() -> dict`.

    State: one row per object, (J mean, J recall, J decay, F mean, F recall, F decay), in a list state reduced by
    concatenation, so DDP ranks that scored different sequences merge to the same figures as one process. A rank
    that scored nothing contributes ``0 6`` rows (`sync`): torchmetrics' own stand-in for an empty list is 1-D, so its
    shape exchange would not match the others' (gloo: "collective mismatch").
    """

    full_state_update = False
    higher_is_better = True

    def __init__(self, bound_th: float = BOUND_TH, **kwargs):
        super().__init__(**kwargs)
        self.bound_th = bound_th
        self.add_state("object_stats", default=[], dist_reduce_fx="cat")  # list of O 6 float64

    def _rows(self, rows) -> torch.Tensor:
        # on the metric's device so DDP (NCCL) can gather it; float64 as the official numpy code, except on MPS
        dtype = torch.float32 if self.device.type == "mps" else torch.float64
        return torch.tensor(rows, dtype=dtype, device=self.device).reshape(-1, 6)

    def update(self, gt, pred, void=None) -> None:
        gt = gt.cpu().numpy() if isinstance(gt, torch.Tensor) else np.asarray(gt)
        pred = pred.cpu().numpy() if isinstance(pred, torch.Tensor) else np.asarray(pred)
        j, f = sequence_jf(gt, pred, self.bound_th, void)
        self.object_stats.append(self._rows([db_statistics(jk) + db_statistics(fk) for jk, fk in zip(j, f)]))

    def sync(self, *args, **kwargs) -> None:
        if isinstance(self.object_stats, list) and not self.object_stats:
            self.object_stats.append(self._rows([]))  # 0 6: this rank scored no sequence
        super().sync(*args, **kwargs)

    def compute(self) -> dict[str, torch.Tensor]:
        stats = self.object_stats
        if isinstance(stats, list):
            stats = torch.cat(stats) if stats else stats
        if not len(stats):
            stats = torch.full((1, 6), float("nan"), dtype=torch.float64)
        mean = stats.mean(0)  # 6
        return {
            "J&F-Mean": (mean[0] + mean[3]) / 2,
            "J-Mean": mean[0],
            "J-Recall": mean[1],
            "J-Decay": mean[2],
            "F-Mean": mean[3],
            "F-Recall": mean[4],
            "F-Decay": mean[5],
        }
