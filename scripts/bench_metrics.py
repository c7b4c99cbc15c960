"""Benchmark DAVIS J&F scoring: the package's scorer against a literal per-frame transcription of the official code.

    python scripts/bench_metrics.py [DAVIS_ROOT] [--results results/osvos] [--out bench_results/metrics.json]

Scores the OSVOS results shipped with davis-mini (``<root>/results/osvos/<seq>/<frame>.png``) twice on the same
masks, already in memory (PNG reading is timed apart, once):
  fast       `vidcolor.metrics.davis.sequence_jf` (what `vidcolor.evaluation.davis.score_results` calls);
  reference  davis2017-evaluation's `db_eval_iou` + `f_measure` (`_seg2bmap`, dilation by a disk of
             ceil(0.008 * diagonal) px), transcribed below one object-frame at a time with numpy / cv2, void (255)
             pixels removed from both masks as the official `evaluate_semisupervised` does.
Checks that every per-object per-frame J and F agrees to 1e-6 (and the J&F-Mean of `score_results`), prints the
scored frames per second of each, and writes the figures to --out (atomic).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

TOL = 1e-6


from vidcolor.metrics.davis_reference import reference_jf  # noqa: E402  (the official per-frame code)


def load(root, results_dir: Path, sequences):
    """{seq: (gt raw ids uint8 T H W with void, pred uint8 T H W)}."""
    from vidcolor.io.davis import read_results
    from vidcolor.io.images import read_label_png

    data = {}
    for seq in sequences:
        names = root.frame_names(seq)
        gt = np.stack([read_label_png(root.masks_dir(seq) / f"{n}.png") for n in names])
        pred = np.zeros_like(gt)
        pred[1:-1] = read_results(results_dir, seq, names[1:-1], gt.shape[1:])
        data[seq] = (gt, pred)
    return data


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "root", nargs="?", default=str(Path(__file__).resolve().parents[1].parent / "shared" / "data" / "davis-mini")
    )
    ap.add_argument("--results", default="results/osvos", help="results folder, relative to root (or absolute)")
    ap.add_argument("--out", default="bench_results/metrics.json")
    args = ap.parse_args()

    from vidcolor.evaluation.davis import score_results
    from vidcolor.io.atomic import atomic_path
    from vidcolor.io.davis import DavisRoot
    from vidcolor.metrics.davis import sequence_jf

    root = DavisRoot(args.root)
    results_dir = Path(args.root) / args.results
    sequences = sorted(p.name for p in results_dir.iterdir() if p.is_dir())

    t0 = time.perf_counter()
    data = load(root, results_dir, sequences)
    load_sec = time.perf_counter() - t0
    num_frames = sum(len(gt) - 2 for gt, _ in data.values())  # the frames the protocol scores
    num_object_frames = sum((len(gt) - 2) * int(np.where(gt[0] == 255, 0, gt[0]).max()) for gt, _ in data.values())
    void_pixels = int(sum((gt == 255).sum() for gt, _ in data.values()))

    t0 = time.perf_counter()
    fast = {seq: sequence_jf(np.where(gt == 255, 0, gt), pred) for seq, (gt, pred) in data.items()}
    fast_sec = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = {seq: reference_jf(gt, pred) for seq, (gt, pred) in data.items()}
    ref_sec = time.perf_counter() - t0
    t0 = time.perf_counter()
    scores = score_results(root, results_dir, sequences)  # end to end, PNGs read inside
    score_sec = time.perf_counter() - t0

    max_diff = {"J": 0.0, "F": 0.0}
    for seq in sequences:
        for i, name in enumerate("JF"):
            a, b = fast[seq][i], ref[seq][i]
            assert a.shape == b.shape, (seq, name, a.shape, b.shape)
            max_diff[name] = max(max_diff[name], float(np.abs(a - b).max(initial=0.0)))
    ref_j = np.mean([ref[s][0][k].mean() for s in sequences for k in range(len(ref[s][0]))])
    ref_f = np.mean([ref[s][1][k].mean() for s in sequences for k in range(len(ref[s][1]))])
    ref_jf_mean = float((ref_j + ref_f) / 2)
    mean_diff = abs(scores["J&F-Mean"] - ref_jf_mean)
    agree = max(max_diff.values()) <= TOL and mean_diff <= TOL

    result = {
        "command": " ".join(sys.argv),
        "root": str(Path(args.root).resolve()),
        "results": str(results_dir),
        "sequences": sequences,
        "frames": num_frames,
        "object_frames": num_object_frames,
        "void_pixels": void_pixels,
        "frame_hw": list(next(iter(data.values()))[0].shape[1:]),
        "load_sec": load_sec,
        "fast_sequence_jf": {"sec": fast_sec, "frames_per_sec": num_frames / fast_sec},
        "reference_per_frame": {"sec": ref_sec, "frames_per_sec": num_frames / ref_sec},
        "score_results_end_to_end": {"sec": score_sec, "frames_per_sec": num_frames / score_sec},
        "speedup": ref_sec / fast_sec,
        "max_abs_diff": {**max_diff, "J&F-Mean": mean_diff},
        "tolerance": TOL,
        "agree": bool(agree),
        "J&F-Mean": scores["J&F-Mean"],
        "J-Mean": scores["J-Mean"],
        "F-Mean": scores["F-Mean"],
        "python": platform.python_version(),
        "cv2": cv2.__version__,
        "cv2_threads": cv2.getNumThreads(),
    }
    print(
        f"{len(sequences)} sequences, {num_frames} scored frames ({num_object_frames} object-frames) at "
        f"{result['frame_hw'][1]}x{result['frame_hw'][0]}, {void_pixels} void pixels"
    )
    print(f"fast (sequence_jf):              {fast_sec:7.3f} s  {num_frames / fast_sec:8.1f} frames/s")
    print(
        f"reference (official, per frame): {ref_sec:7.3f} s  {num_frames / ref_sec:8.1f} frames/s "
        f"(fast is {ref_sec / fast_sec:.1f}x)"
    )
    print(
        f"score_results end to end:        {score_sec:7.3f} s  {num_frames / score_sec:8.1f} frames/s "
        f"(PNG loading alone {load_sec:.3f} s)"
    )
    print(
        f"max |fast - reference|: J {max_diff['J']:.2e}, F {max_diff['F']:.2e}, J&F-Mean {mean_diff:.2e} "
        f"-> {'agree' if agree else 'DISAGREE'} to {TOL:g}; J&F-Mean {scores['J&F-Mean']:.4f}"
    )
    out = Path(args.out)
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
