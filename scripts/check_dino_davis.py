"""propagator=dino against the transcription of DINO's loop on real DAVIS videos, on the same features: pixels that
differ per sequence (the goal: 0).

    python scripts/check_dino_davis.py [--root ../shared/data/davis-mini] [--sequences dog ...] [--max-frames N]
        [--short-side 480] [--dtype float32|float64] [--out bench_results/dino_davis.json]
        [EMBEDDER OVERRIDES: embedder=vit embedder.path=DIR]

Ours: `PointerSegmentTracker` with the preset (frames resized by its rule, the first mask by nearest, propagation,
the output rule). DINO's: `vidcolor.propagate_reference.dino_loop` + `dino_mask` fed the features our embedder makes
of the same network input (a 3D net's frame t: its causal clip, as the preset embeds it), the first mask by
`dino_first_labels`. --short-side below 480 shrinks the input (and every dense (h w)^2 matrix of the transcription)
for time; everything else is DINO's rule. The embedder: the shipped model unless overrides say otherwise.
--dtype float64 runs both sides in double precision on the same features (ours: `propagate_video` over them and the
preset's output rule): what is left in float32 and not in float64 is float rounding (near-ties), not a rule.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("VIDCOLOR_DATA", REPO.parent / "shared" / "data"))


class TableEmbedder:
    """A 2D embedder that returns stored features: frame t's network input is the constant t."""

    def __init__(self, feats):
        self.feats = feats

    def embed_frames(self, x):
        return self.feats[int(x[0, 0, 0, 0])][None]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=str(DATA / "davis-mini"))
    ap.add_argument("--sequences", nargs="*")
    ap.add_argument("--max-frames", type=int)
    ap.add_argument("--short-side", type=int, default=480)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument(
        "--dtype",
        choices=("float32", "float64"),
        default="float32",
        help="float64: both sides on the same features in double precision (ours through "
        "propagate_video on them): the rules without float32's rounding",
    )
    ap.add_argument("--out", default="bench_results/dino_davis.json")
    ap.add_argument("overrides", nargs="*", help="embedder overrides (conf/track.yaml), e.g. embedder=vit ...")
    args = ap.parse_args()

    import numpy as np
    import torch

    import vidcolor
    from vidcolor import propagate_reference as ref
    from vidcolor.inference import Embeddings, propagator_input, stride
    from vidcolor.io.atomic import atomic_path
    from vidcolor.io.davis import DavisRoot
    from vidcolor.propagate import labels_to_grid, propagate_video
    from vidcolor.tasks.segments import PointerSegmentTracker, mask_to_onehot, probs_to_mask

    torch.set_num_threads(args.threads)
    import yaml

    embedder = {
        k.split("=", 1)[0].removeprefix("embedder."): yaml.safe_load(k.split("=", 1)[1])
        for k in args.overrides
        if k.startswith("embedder.")
    }
    if any(k.startswith("embedder=") for k in args.overrides):
        embedder["kind"] = next(k.split("=", 1)[1] for k in args.overrides if k.startswith("embedder="))
    model = vidcolor.load(embedder=embedder or None, propagator="dino", device="cpu")
    prop = (
        model.resolve_propagator({"input_short_side": args.short_side}) if args.short_side != 480 else model.propagator
    )
    root = DavisRoot(args.root)
    names = args.sequences or root.select("val")[0]
    rows, t_all = [], time.perf_counter()
    for name in names:
        frames, first = root.read_frames(name), root.read_first_mask(name)
        frames = frames[: args.max_frames] if args.max_frames else frames
        t0 = time.perf_counter()
        if args.dtype == "float32":
            ours = PointerSegmentTracker(model.embedder, prop)(frames, first)
        t_ours = time.perf_counter() - t0
        with torch.no_grad():
            x, grid = propagator_input(model.embedder, frames, prop)
            emb = Embeddings(model.embedder, x, prop.embed_mode)
            feats = torch.stack([emb._single(s) for s in range(len(frames))])  # T D h w, as the preset saw them
        if args.dtype == "float64":
            feats = feats.double()
            labels0 = labels_to_grid(mask_to_onehot(first, int(first.max())), grid, "nearest").double()
            t0 = time.perf_counter()
            soft = propagate_video(
                TableEmbedder(feats), torch.arange(float(len(frames))).view(-1, 1, 1, 1), labels0, prop
            )
            ours = np.stack(
                [first.astype(np.uint8)]
                + [
                    probs_to_mask(p, first.shape, prop, stride(model.embedder)).numpy().astype(np.uint8)
                    for p in list(soft)[1:]
                ]
            )
            t_ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        segs = ref.dino_loop(
            feats,
            ref.dino_first_labels(first, grid).to(feats.dtype),
            prop.window,
            prop.radius,
            prop.topk,
            prop.temperature,
        )
        theirs = np.stack(
            [first.astype(np.uint8)] + [ref.dino_mask(s, stride(model.embedder), first.shape) for s in segs]
        )
        t_theirs = time.perf_counter() - t0
        differ = int((ours != theirs).sum())
        rows.append(
            dict(
                sequence=name,
                frames=len(frames),
                grid_hw=list(grid),
                pixels=int(ours[1:].size),
                pixels_differ=differ,
                sec_ours=round(t_ours, 1),
                sec_loop=round(t_theirs, 1),
            )
        )
        print(
            f"{name:16s} {len(frames):4d} frames grid {grid[0]}x{grid[1]}: {differ} pixels differ "
            f"(ours {t_ours:.1f} s, DINO's loop {t_theirs:.1f} s)",
            flush=True,
        )
    total = sum(r["pixels_differ"] for r in rows)
    print(f"total: {total} pixels differ of {sum(r['pixels'] for r in rows)} ({time.perf_counter() - t_all:.0f} s)")
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(
            json.dumps(
                dict(
                    command=" ".join(sys.argv),
                    dtype=args.dtype,
                    embedder=str(model),
                    propagator=repr(prop),
                    load_average=list(os.getloadavg()),
                    total_pixels_differ=total,
                    sequences=rows,
                ),
                indent=2,
            )
            + "\n"
        )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
