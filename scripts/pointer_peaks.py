"""How peaked the paper preset's pointer is for a model's features: why random weights score 0 J&F under `paper`.

    python scripts/pointer_peaks.py ../shared/data/davis-mini/JPEGImages/480p/blackswan [--models random shipped]

For each model, the first 4 frames embedded at short side 160 (the any-features table's scope), frame 3 pointing
into frames 0-2 as the paper's Eq. 2 does (raw inner products, T = 0.5, softmax over every context position):
the pointer's mean perplexity (exp of its entropy: 1 = one position, M = uniform over the M context positions), the
mean largest weight, and the norm percentile of each target's arg-max position among the context's positions.
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("frames", help="a folder of frames (a DAVIS sequence)")
    ap.add_argument("--models", nargs="+", default=["random", "shipped"], help="random, shipped or a checkpoint")
    ap.add_argument("--short-side", type=int, default=160)
    ap.add_argument("--temperature", type=float, default=0.5)
    args = ap.parse_args()

    import cv2
    import torch

    import vidcolor
    from vidcolor.io.video import list_frames
    from vidcolor.pointer import perplexity, pointer

    torch.set_num_threads(1)
    paths = list_frames(args.frames)[:4]
    frames = [cv2.imread(str(p))[:, :, ::-1] for p in paths]
    h, w = frames[0].shape[:2]
    size = (round(w * args.short_side / min(h, w)), round(h * args.short_side / min(h, w)))
    video = np.stack([cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in frames])  # 4 H W 3
    print(f"{args.frames}: frames 0-2 -> 3 at {size[0]}x{size[1]}, T = {args.temperature}")
    for name in args.models:
        model = vidcolor.load(None if name == "shipped" else name, adapt="none")
        f = model.embed(video)  # 4 D h w
        D = f.shape[1]
        ref = f[:3].permute(1, 0, 2, 3).reshape(1, D, -1)  # 1 D M
        A = pointer(ref, f[3].reshape(1, D, -1), args.temperature)[0]  # q M
        norms = ref[0].norm(dim=0)  # M
        rank = (norms[A.argmax(-1)][:, None] > norms[None]).float().mean(1)  # q: the arg-max's norm percentile
        print(
            f"  {name}: {A.shape[1]} context positions; perplexity {perplexity(A).mean():.0f}, largest weight "
            f"{A.max(-1).values.mean():.4f}; arg-max at norm percentile {100 * rank.mean():.1f} (median "
            f"{100 * rank.median():.1f}); norms {norms.min():.2f}-{norms.max():.2f}"
        )


if __name__ == "__main__":
    main()
