"""DAVIS-2017 semi-supervised evaluation: score a results folder, run a SegmentTracker over a root, or both.

Reads with io.davis, scores with metrics.davis (the official protocol), draws with viz. A SegmentTracker is any
callable `(frames uint8 T H W 3, first_mask int H W) -> uint8 T H W` of object ids; it gets the full first-frame id
mask (all objects at once).
"""

# Function-local imports: matplotlib and the drawing code only when pictures are written.

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.atomic import write_strict_json
from vidcolor.io.davis import DavisRoot, read_attributes, read_results, write_results
from vidcolor.io.paths import input_path
from vidcolor.metrics.davis import sequence_jf, summarize
from vidcolor.tasks.videos import progress_bar

SegmentTracker = Callable[[np.ndarray, np.ndarray], np.ndarray]


def as_davis_root(root) -> DavisRoot:
    return root if isinstance(root, DavisRoot) else DavisRoot(root)


def score_results(root, results_dir, sequences: Sequence[str] | None = None, progress: bool = False) -> dict:
    """Score `<results_dir>/<seq>/<frame>.png` against the root's ground truth, official semi-supervised protocol.

    Returns the golden JSON's keys ("J&F-Mean", "J-Mean", "J-Recall", "J-Decay", "F-*", "per_object",
    "seconds") plus "sequences" (scored names) and "per_frame": {"<seq>_<k>": {"J": [...], "F": [...]}} over frames
    1..T-2 (the frames the protocol scores) for plots.
    """
    start = time.perf_counter()
    root = as_davis_root(root)
    if not input_path(results_dir).is_dir():
        raise InputError(f"{results_dir}: results folder not found")
    sequences = list(sequences) if sequences else root.sequences()
    per_object: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for seq in progress_bar(sequences, progress, "score"):
        gt, void = root.read_annotations(seq)  # T H W ids, T H W void
        if len(gt) < 3:
            raise InputError(f"{root.masks_dir(seq)}: {len(gt)} frames; the protocol needs at least 3")
        if not gt[0].any():
            raise InputError(f"{root.masks_dir(seq)}: first-frame mask has no object")
        names = root.frame_names(seq)
        pred = np.zeros_like(gt)
        pred[1:-1] = read_results(results_dir, seq, names[1:-1], gt.shape[1:])  # the scored frames only
        j, f = sequence_jf(gt, pred, void=void)
        for k in range(len(j)):
            per_object[f"{seq}_{k + 1}"] = (j[k], f[k])
    out = summarize(per_object)
    out["per_frame"] = {name: {"J": j.tolist(), "F": f.tolist()} for name, (j, f) in per_object.items()}
    out["sequences"] = sequences
    out["seconds"] = time.perf_counter() - start
    return out


def run_tracker(
    tracker: SegmentTracker, root, sequences: Sequence[str] | None, results_dir, progress: bool = False
) -> dict[str, dict[str, float]]:
    """Track every sequence from its first-frame mask and write palette PNGs to `<results_dir>/<seq>/`.

    Returns {seq: {"seconds": wall seconds of the tracker, "adapt_seconds": of its adaptation step (a tracker that
    adapts: `last_adapted`), "adapt_steps"}}."""
    root = as_davis_root(root)
    sequences = list(sequences) if sequences else root.sequences()
    timing = {}
    for seq in progress_bar(sequences, progress, "track"):
        frames = root.read_frames(seq)  # T H W 3
        first = root.read_first_mask(seq)  # H W
        t0 = time.perf_counter()
        masks = np.asarray(tracker(frames, first))
        timing[seq] = {"seconds": time.perf_counter() - t0}
        adapted = getattr(tracker, "last_adapted", None)
        if adapted is not None:
            timing[seq].update(adapt_seconds=adapted.seconds, adapt_steps=adapted.steps)
        if masks.shape != frames.shape[:3]:
            raise ValueError(f"tracker returned {masks.shape} for {seq}, expected {frames.shape[:3]}")
        write_results(results_dir, seq, root.frame_names(seq), masks.astype(np.uint8))
    return timing


def evaluate_tracker(
    tracker: SegmentTracker,
    root,
    sequences: Sequence[str] | None,
    out_dir,
    method: str = "tracker",
    db_info: str | os.PathLike | None = None,
    overlays: bool = True,
    progress: bool = False,
) -> dict:
    """Run `tracker`, score it, and write into `out_dir`: results/ (PNGs), metrics.json, j_over_time.png,
    j_per_attribute.png (when a db_info_davis2016.yml is found: `db_info`, or `<root>/db_info_davis2016.yml`),
    overlays/<seq>.png strips (first, middle, last frames). Returns the score dict (with "timing", `run_tracker`'s
    seconds per sequence; "seconds_per_video" their mean, and "adapt_seconds_per_video" of the adaptation)."""
    from vidcolor.viz.overlay import write_strip
    from vidcolor.viz.plots import plot_over_time, plot_per_attribute

    root = as_davis_root(root)
    out_dir = Path(out_dir)
    sequences = list(sequences) if sequences else root.sequences()
    results_dir = out_dir / "results"
    timing = run_tracker(tracker, root, sequences, results_dir, progress)
    scores = score_results(root, results_dir, sequences, progress)
    scores["method"] = method
    scores["timing"] = timing
    scores["seconds_per_video"] = float(np.mean([t["seconds"] for t in timing.values()])) if timing else 0.0
    if any("adapt_seconds" in t for t in timing.values()):
        scores["adapt_seconds_per_video"] = float(np.mean([t.get("adapt_seconds", 0.0) for t in timing.values()]))
    write_strict_json(out_dir / "metrics.json", scores)
    plot_over_time({method: scores}, out_dir / "j_over_time.png")
    db_info = Path(db_info) if db_info else root.root / "db_info_davis2016.yml"
    if db_info.is_file():
        plot_per_attribute({method: scores}, read_attributes(db_info), out_dir / "j_per_attribute.png")
    if overlays:
        for seq in sequences:
            frames = root.read_frames(seq)
            pred = read_results(results_dir, seq, root.frame_names(seq), frames.shape[1:3])
            write_strip(out_dir / "overlays" / f"{seq}.png", frames, pred)
    return scores
