"""Teacher-forced one-step tracking on davis-tune: propagate each frame's TRUE mask `gap` frames ahead with the
pointer, and compare with copying that mask (at full resolution, and through the feature grid). Shows whether the
pointer's per-step error is smaller than the objects' motion (it must be, to beat identity).

    python scripts/teacher_forced.py assets/models/cpu_track/model.ckpt [--temperature 0.05] [--size 256 256] [--gap 1]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from vidcolor.checkpoint import load_checkpoint
from vidcolor.inference import network_input
from vidcolor.io.davis import DavisRoot
from vidcolor.propagate import Propagator, grid_to_image, labels_to_grid
from vidcolor.tasks.segments import mask_to_onehot


def jaccard(a: np.ndarray, b: np.ndarray) -> float:
    union = (a | b).sum()
    return 1.0 if union == 0 else float((a & b).sum() / union)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ckpt")
    ap.add_argument("--root", default="../shared/data/davis-tune")
    ap.add_argument("--temperature", type=float, default=0.05)
    ap.add_argument("--size", type=int, nargs=2, default=[256, 256], help="network input H W (0 0: as read)")
    ap.add_argument("--gap", type=int, default=1)
    args = ap.parse_args()
    net = load_checkpoint(args.ckpt).net
    size = None if args.size == [0, 0] else args.size
    prop = Propagator(window=1, temperature=args.temperature, input_size=size, embed_mode="frame")
    root = DavisRoot(args.root)
    print("sequence  pointer  copy-at-grid  copy (mean J over frames)")
    for seq in root.sequences():
        frames, gts = root.read_frames(seq), root.read_masks(seq) > 0  # T H W 3, T H W
        gray, grid = network_input(frames, size, net.stride)  # T 1 H' W'
        with torch.no_grad():
            emb = torch.cat([net.head(net.backbone(gray[i : i + 1])[None])[0] for i in range(len(gray))])  # T D h w
        rows = []
        for t in range(args.gap, len(frames), args.gap):
            lab = labels_to_grid(mask_to_onehot(gts[t - args.gap].astype(np.int64), 1), grid)  # 2 h w
            pred = grid_to_image(prop.step(emb[t - args.gap][None], lab[None], emb[t]), gts.shape[1:]).argmax(0)
            at_grid = grid_to_image(lab, gts.shape[1:]).argmax(0)
            rows.append(
                (
                    jaccard(pred.numpy() > 0, gts[t]),
                    jaccard(at_grid.numpy() > 0, gts[t]),
                    jaccard(gts[t - args.gap], gts[t]),
                )
            )
        p, g, c = np.mean(rows, axis=0)
        print(f"{seq:9s} {p:7.3f}  {g:12.3f}  {c:5.3f}")


if __name__ == "__main__":
    main()
