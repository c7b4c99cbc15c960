"""Seconds of the shipped model's stored test-time adaptation (first_mask, 200 steps) on DAVIS sequences' first
frames, with 1 and with 2 torch threads (docs/adapt_study.md, "Cost"):

    python scripts/time_adaptation.py [--root ../shared/data/davis-mini] [dog ...]
"""

from __future__ import annotations

import argparse

import torch

import vidcolor
from vidcolor.io.images import read_label_png
from vidcolor.io.video import read_video_limited


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sequences", nargs="*", default=["dog"])
    ap.add_argument("--root", default="../shared/data/davis-mini")
    args = ap.parse_args()
    for seq in args.sequences:
        frames, _ = read_video_limited(f"{args.root}/JPEGImages/480p/{seq}", 24.0, 2)  # 2 H W 3
        first = read_label_png(f"{args.root}/Annotations/480p/{seq}/00000.png")
        for threads in (1, 2):
            torch.set_num_threads(threads)
            tracker = vidcolor.load(device="cpu").segment_tracker()
            tracker(frames, first)
            done = tracker.last_adapted
            print(
                f"{seq} threads={threads}: {done.steps} steps in {done.seconds:.1f} s "
                f"({done.seconds / max(done.steps, 1):.3f} s/step){' (reused)' if done.reused else ''}",
                flush=True,
            )


if __name__ == "__main__":
    main()
