"""Clip loading speed: the project's loader (seek to the keyframe, decode only the clip) vs decoding each whole video.

    python scripts/bench_data.py [ROOT] [--clips 40] [--out bench_results/data.json]

Both methods load the same clips (same videos and times, seeded) in one process, one thread, and must give
identical frames; each is timed for decoding alone and for the whole item (decode + resize + Lab + tensors).
Then the dataset's whole item under the recipes of the tracking studies, side by side: the paper's (no
augmentation), the shipped cpu_track recipe (crops, target jitter, moved-photo clips), and that recipe with the
flow teacher (DIS, Farneback) or layered synthetic clips: what the motion signals cost a loader worker.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch

from vidcolor.data.clips import ClipDataset, build_index, clip_span_sec, clip_tensors, sample_clip_times
from vidcolor.io.atomic import atomic_path
from vidcolor.io.video import read_frames_at


def nearest_from_whole(path: str, times: list[float]) -> np.ndarray:
    """The naive loader: decode every frame of the video, then take the frame nearest each time."""
    return read_frames_at(path, times, seek=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default="../shared/data/kinetics-mini")
    ap.add_argument("--split", default="train")
    ap.add_argument("--clips", type=int, default=40)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench_results/data.json")
    args = ap.parse_args()
    torch.set_num_threads(1)

    index = build_index(Path(args.root) / args.split, clip_span_sec(4, 6.0))
    plan = []  # (video path, times): the clips both methods load
    for key in range(args.clips):
        rng = np.random.default_rng([args.seed, key])
        info = index.videos[int(rng.integers(len(index.videos)))]
        plan.append((info.path, sample_clip_times(info, 4, 6.0, rng)))

    results, frames_by_method = {}, {}
    for name, load in (("seek (project)", read_frames_at), ("whole video", nearest_from_whole)):
        load(*plan[0])  # warm up (library loading)
        t0 = time.perf_counter()
        frames_by_method[name] = [load(path, times) for path, times in plan]
        decode_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        for path, times in plan:
            clip_tensors(load(path, times), args.size, 8)
        item_s = time.perf_counter() - t0
        results[name] = {"decode_clips_per_s": args.clips / decode_s, "item_clips_per_s": args.clips / item_s}
    identical = all(np.array_equal(a, b) for a, b in zip(*frames_by_method.values()))
    track = dict(augment=True, target_shift=0.25, target_scale=0.15, photo_prob=0.5)  # conf/experiment/cpu_track
    recipes = {"ClipDataset (paper)": {}, "  cpu_track recipe": track,
               "  + flow teacher dis": {**track, "flow_teacher": "dis"},
               "  + flow teacher farneback": {**track, "flow_teacher": "farneback"},
               "  + layered 0.5 (photo 0)": {**track, "photo_prob": 0.0, "layered_prob": 0.5}}
    for name, recipe in recipes.items():
        ds = ClipDataset(index.videos, args.clips, size=args.size, seed=args.seed, **recipe)
        ds[0]  # warm up
        t0 = time.perf_counter()
        for key in range(args.clips):
            ds[key]
        results[name] = {"item_clips_per_s": args.clips / (time.perf_counter() - t0)}

    seek, whole = results["seek (project)"], results["whole video"]
    print(f"{args.clips} clips of 4 frames at 6 fps, {args.size}x{args.size}, from {len(index.videos)} videos "
          f"in {args.root} (1 thread)")
    print(f"{'method':<30}{'decode clips/s':>16}{'item clips/s':>14}")
    for name, r in results.items():
        decode = f"{r['decode_clips_per_s']:.1f}" if "decode_clips_per_s" in r else "-"
        print(f"{name:<30}{decode:>16}{r['item_clips_per_s']:>14.1f}")
    print(f"speed-up (decode): {seek['decode_clips_per_s'] / whole['decode_clips_per_s']:.1f}x; "
          f"frames identical: {identical}")
    out = {"root": str(args.root), "clips": args.clips, "size": args.size, "num_videos": len(index.videos),
           "frames_identical": identical, "results": results,
           "speedup_decode": seek["decode_clips_per_s"] / whole["decode_clips_per_s"],
           "speedup_item": seek["item_clips_per_s"] / whole["item_clips_per_s"],
           "machine": platform.processor() or platform.machine(), "threads": 1}
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
