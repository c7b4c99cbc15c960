"""Are tracking failures also colorization failures? (paper Sec. 4.5, Fig. 8: odds ratio 2.3) -- on DAVIS.

Per sequence, with ONE embedder and ONE propagator: the objects are tracked from the first-frame mask
(`PointerSegmentTracker`) and the video is colorized from the true colors of its first frame (`Colorizer`). Each
(frame, object) is one event (`metrics.colorization.frame_object_events`): its region similarity J and the mean ab
error (Lab units) of the colorized frame inside the object's ground-truth mask. Frame 0 is left out (it is given),
and so is an object absent from a frame's ground truth. `failure_odds_ratio` turns the events into the 2x2 table:
tracking fails when J < j_threshold, colorization fails when the error > color_threshold (default: the median error
over all events of all sequences, so "fails" means "worse than typical"; the paper states neither threshold).

Objects are the ids present in the first-frame mask (the only ones a semi-supervised tracker is given). Writes
`<out_dir>/failures.json` (table, odds ratio, 95% CI, thresholds, rule, the events) and `<out_dir>/failures.png`
(J vs color error per event, thresholds drawn).
"""

# Function-local imports: the colorizer, bins and plots only when the failure analysis runs.

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.evaluation.davis import as_davis_root
from vidcolor.io.atomic import write_strict_json
from vidcolor.io.davis import DavisRoot
from vidcolor.io.video import frame_limit
from vidcolor.metrics.colorization import OddsRatio, ab_error_map, failure_odds_ratio, frame_object_events
from vidcolor.tasks.trackers import segment_tracker
from vidcolor.tasks.videos import progress_bar


def _read(root: DavisRoot, seq: str, max_frames: int | None) -> tuple[np.ndarray, np.ndarray]:
    """(frames ``uint8 T H W 3``, ground truth ``uint8 T H W``), the first `max_frames` of them; T >= 2."""
    frames, gt = root.read_frames(seq), root.read_masks(seq)
    if len(frames) != len(gt):
        raise InputError(f"{root.masks_dir(seq)}: {len(gt)} masks for {len(frames)} frames")
    max_frames = frame_limit(max_frames)
    if max_frames:
        frames, gt = frames[:max_frames], gt[:max_frames]
    if len(frames) < 2:
        raise InputError(f"{root.frames_dir(seq)}: {len(frames)} frame(s); the analysis needs at least 2 (max_frames)")
    if not gt[0].any():
        raise InputError(f"{root.masks_dir(seq)}: first-frame mask has no object (all background)")
    return frames, gt


def first_frame_centroids(
    davis_root, sequences: Sequence[str] | None = None, k: int = 16, seed: int = 0, max_samples: int = 200_000
) -> np.ndarray:
    """k-means color bins ``float32 K 2`` (Lab ab) fitted on the first frames of the sequences: the bins for a
    random-weights net, which has none of its own (as `vidcolor colorize ckpt=random` fits them on its references)."""
    from vidcolor.data.bins import fit_colors_from_frames

    root = as_davis_root(davis_root)
    firsts = [root.read_frames(seq)[:1] for seq in (list(sequences) if sequences else root.sequences())]
    return fit_colors_from_frames(firsts, k=k, seed=seed, max_samples=max_samples)  # 1 H W 3 each


def sequence_events(tracker, colorizer, frames: np.ndarray, gt: np.ndarray) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(object ids, J ``E``, color error ``E``) of one sequence, E = (T-1) x objects, frame-major (frames 1..T-1)."""

    ids = [int(i) for i in np.unique(gt[0]) if i != 0]
    pred = np.asarray(tracker(frames, gt[0]))  # T H W ids
    colorized = colorizer(frames, {0: frames[0]})  # T H W 3
    j, err = frame_object_events(pred, gt, ab_error_map(colorized, frames), object_ids=ids)
    return ids, j, err


def evaluate_failures(
    embedder,
    centroids,
    propagator,
    davis_root,
    sequences: Sequence[str] | None = None,
    out_dir: str | os.PathLike | None = None,
    j_threshold: float = 0.5,
    color_threshold: float | None = None,
    max_frames: int | None = None,
    progress: bool = False,
) -> dict:
    """Track and colorize every sequence with the same embedder/propagator and relate the two failures.

    centroids: ``K 2`` Lab ab color bins (the checkpoint's). Returns the `OddsRatio` fields (a, b, c, d,
    odds_ratio, ci_low, ci_high, corrected, j_threshold, color_threshold, color_threshold_rule) plus "table"
    (the 2x2 counts by name), "rule" (in words), "num_events", "sequences", "max_frames" and "events" (one
    {"sequence", "frame", "object", "J", "color_error"} per kept event); written to `out_dir` when given.
    """
    from vidcolor.tasks.colors import Colorizer
    from vidcolor.viz.plots import plot_failures

    root = as_davis_root(davis_root)
    sequences = list(sequences) if sequences else root.sequences()
    tracker = segment_tracker("pointer", propagator, embedder)
    colorizer = Colorizer(embedder, propagator, centroids)
    events, js, errs = [], [], []
    for seq in progress_bar(sequences, progress, "failures"):
        frames, gt = _read(root, seq, max_frames)
        ids, j, err = sequence_events(tracker, colorizer, frames, gt)
        for e, (jv, ev) in enumerate(zip(j, err)):
            if not (np.isnan(jv) or np.isnan(ev)):  # object absent from the GT
                events.append(
                    {
                        "sequence": seq,
                        "frame": 1 + e // len(ids),
                        "object": ids[e % len(ids)],
                        "J": float(jv),
                        "color_error": float(ev),
                    }
                )
        js.append(j)
        errs.append(err)
    result = failure_odds_ratio(np.concatenate(js), np.concatenate(errs), j_threshold, color_threshold)
    report = result.to_dict()
    report.update(
        table=table(result),
        rule=rule(result),
        num_events=len(events),
        sequences=sequences,
        max_frames=max_frames,
        events=events,
    )
    if out_dir is not None:
        out_dir = Path(out_dir)
        write_strict_json(out_dir / "failures.json", report)
        plot_failures(report, out_dir / "failures.png")
    return report


def table(r: OddsRatio) -> dict:
    """The 2x2 counts by name (rows: tracking, columns: colorization)."""
    return {"track_fail": {"color_fail": r.a, "color_ok": r.b}, "track_ok": {"color_fail": r.c, "color_ok": r.d}}


def rule(r: OddsRatio) -> str:
    thr = (
        f"the median error {r.color_threshold:.3f}"
        if r.color_threshold_rule == "median"
        else f"{r.color_threshold:.3f} (fixed)"
    )
    return (
        f"one event per (frame >= 1, object of the first-frame mask present in that frame's ground truth); "
        f"tracking fails: J < {r.j_threshold:g}; colorization fails: mean ab error (Lab) inside the ground-truth "
        f"mask > {thr}; odds ratio (a d)/(b c), Woolf 95% CI"
        + ("; Haldane-Anscombe +0.5 (a cell was 0)" if r.corrected else "")
    )
