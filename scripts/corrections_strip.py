"""A picture of `vidcolor track` runs of one DAVIS video side by side (one row per run: overlays of its masks at the
same frames) with each run's J per frame, e.g. before and after corrections (docs/annotations.md).

    python scripts/corrections_strip.py DAVIS_ROOT SEQ OUT.jpg RUN_DIR [RUN_DIR ...] --frames 10 25 40 59

Prints each run's mean J over the scored frames (1 .. T-2) and writes OUT.jpg (the strip, half size) and OUT's
``_j.png`` (J over time, the frames each run was given marked).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from vidcolor.io.atomic import atomic_path
from vidcolor.io.davis import DavisRoot
from vidcolor.io.images import read_label_png, write_rgb
from vidcolor.metrics.davis import sequence_jf
from vidcolor.viz.overlay import overlay
from vidcolor.viz.plots import pyplot
from vidcolor.viz.tiles import strip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root")
    parser.add_argument("seq")
    parser.add_argument("out")
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--frames", type=int, nargs="+", required=True)
    args = parser.parse_args()
    root = DavisRoot(args.root)
    frames = root.read_frames(args.seq)  # T H W 3
    gt, void = root.read_annotations(args.seq)
    rows, curves = [], {}
    for run in map(Path, args.runs):
        masks = np.stack([read_label_png(p) for p in sorted((run / "masks").glob("*.png"))])  # T H W
        rows.append(np.stack([overlay(f, m) for f, m in zip(frames, masks)]))
        j, _ = sequence_jf(gt, masks, void=void)
        given = [
            int(line.split(",")[0])
            for line in (run / "confidence.csv").read_text().splitlines()[1:]
            if line.split(",")[2] == "1"
        ]
        curves[run.name] = (j.mean(0), given)
        print(f"{run.name}: given frames {given}, mean J {j.mean():.3f}")
    picture = strip(rows, indices=args.frames)
    half = cv2.resize(picture, (picture.shape[1] // 2, picture.shape[0] // 2), interpolation=cv2.INTER_AREA)
    write_rgb(args.out, half)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 2.5))
    for i, (name, (j, given)) in enumerate(curves.items()):
        ax.plot(np.arange(1, len(j) + 1), j, color=f"C{i}", label=f"{name} (given {given})")
        for t in given[1:]:
            ax.axvline(t, color=f"C{i}", ls=":", lw=1)
    ax.set_xlabel("frame")
    ax.set_ylabel("J")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7)
    with atomic_path(Path(args.out).with_name(Path(args.out).stem + "_j.png")) as tmp:
        fig.savefig(tmp, format="png", dpi=100, bbox_inches="tight")


if __name__ == "__main__":
    main()
