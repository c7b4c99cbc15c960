"""Clip loading speed, per core: the project's loader (seek to the keyframe, decode only the clip) vs decoding each
whole video, on one or more roots side by side (e.g. a tree and its `vidcolor prepare-videos` copy).

    python scripts/bench_data.py [ROOT ...] [--clips 40] [--no-recipes] [--workers N] [--out bench_results/data.json]

For each root both methods load the same clips (same keys, seeded) in one process, one thread (torch and OpenCV),
and must give identical frames; each is timed for decoding alone and for the whole item: the paper's worker-side
item (decode + resize + Lab + tensors) and the item of data.color_on_device (decode + resize, uint8 RGB; Lab
and ab are made on the device). Clips/s are given per wall second and per CPU second of the process (the latter is
what one core gives, and holds on a loaded machine). Then, for the first root, the dataset's whole item under the
recipes of the tracking studies (the paper's, cpu_track's crops, target jitter and moved photos, the flow teacher,
layered clips): what the motion signals cost a loader worker. --workers N: also the training loader itself
(`KineticsClips`, batches of 32, N workers, color_on_device) on each root, in clips/s.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from vidcolor.data.clips import ClipDataset, clip_rgb, clip_span_sec, clip_tensors, sample_clip_times
from vidcolor.data.index import build_index
from vidcolor.io.atomic import atomic_path
from vidcolor.io.video import read_frames_at


def nearest_from_whole(path: str, times: list[float]) -> np.ndarray:
    """The naive loader: decode every frame of the video, then take the frame nearest each time."""
    return read_frames_at(path, times, seek=False)


def timed(fn, n: int) -> dict[str, float]:
    """Run fn() and give n / wall seconds and n / CPU seconds of this process."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return {"wall": n / (time.perf_counter() - w), "cpu": n / max(time.process_time() - c, 1e-9)}


def measure_root(root: str, split: str, clips: int, size: int, seed: int) -> tuple[dict, bool, int]:
    """{measure: {"wall", "cpu"} clips/s} for one root, whether both decoders gave identical frames, #videos."""
    index = build_index(Path(root) / split, clip_span_sec(4, 6.0))
    plan = []  # (video path, times): the clips every method loads
    for key in range(clips):
        rng = np.random.default_rng([seed, key])
        info = index.videos[int(rng.integers(len(index.videos)))]
        plan.append((info.path, sample_clip_times(info, 4, 6.0, rng)))
    results, frames_by_method = {}, {}
    for name, load in (("seek (project)", read_frames_at), ("whole video", nearest_from_whole)):
        load(*plan[0])  # warm up (library loading)
        frames_by_method[name] = []

        def decode(name=name, load=load):
            frames_by_method[name].extend(load(p, t) for p, t in plan)

        results[f"decode: {name}"] = timed(decode, clips)
    identical = all(np.array_equal(a, b) for a, b in zip(*frames_by_method.values()))
    results["item: Lab in the worker"] = timed(
        lambda: [clip_tensors(read_frames_at(p, t), size, 8) for p, t in plan], clips
    )
    results["item: color_on_device"] = timed(lambda: [clip_rgb(read_frames_at(p, t), size) for p, t in plan], clips)
    return results, identical, len(index.videos)


def loader_clips_per_s(root: str, workers: int, batches: int, size: int, batch_size: int = 32) -> float:
    """The training loader (`KineticsClips`, color_on_device, `workers` processes) in clips/s, after its first
    batch (worker start-up) and over `batches` batches."""
    from vidcolor.data.datamodule import KineticsClips

    dm = KineticsClips(
        root,
        val_fraction=0,
        size=size,
        batch_size=batch_size,
        num_workers=workers,
        clips_per_epoch=batch_size * (batches + 1),
        color_on_device=True,
        persistent_workers=False,
    )
    loader = iter(dm.train_dataloader())
    next(loader)
    t0 = time.perf_counter()
    for _ in range(batches):
        next(loader)
    return batches * batch_size / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("roots", nargs="*", default=["../shared/data/kinetics-mini"])
    ap.add_argument("--split", default="train")
    ap.add_argument("--clips", type=int, default=40)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-recipes", action="store_true", help="skip the recipe table")
    ap.add_argument("--workers", type=int, default=0, help="also time the training loader with N workers")
    ap.add_argument("--loader-batches", type=int, default=8)
    ap.add_argument("--out", default="bench_results/data.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)  # one core: what a loader worker has

    per_root = {}
    for root in args.roots:
        results, identical, num_videos = measure_root(root, args.split, args.clips, args.size, args.seed)
        per_root[root] = {"results": results, "frames_identical": identical, "num_videos": num_videos}
    recipes_out = {}
    if not args.no_recipes:
        index = build_index(Path(args.roots[0]) / args.split, clip_span_sec(4, 6.0))
        track = dict(augment=True, target_shift=0.25, target_scale=0.15, photo_prob=0.5)  # experiment/cpu_track
        recipes = {
            "ClipDataset (paper)": {},
            "  cpu_track recipe": track,
            "  + flow teacher dis": {**track, "flow_teacher": "dis"},
            "  + flow teacher farneback": {**track, "flow_teacher": "farneback"},
            "  + layered 0.5 (photo 0)": {**track, "photo_prob": 0.0, "layered_prob": 0.5},
        }
        for name, recipe in recipes.items():
            ds = ClipDataset(index.videos, args.clips, size=args.size, seed=args.seed, **recipe)
            ds[0]  # warm up
            recipes_out[name] = timed(lambda ds=ds: [ds[key] for key in range(args.clips)], args.clips)
    loader = {}
    if args.workers:
        loader = {root: loader_clips_per_s(root, args.workers, args.loader_batches, args.size) for root in args.roots}

    print(
        f"{args.clips} clips of 4 frames at 6 fps, {args.size}x{args.size}, one thread; clips/s per wall second "
        "(per CPU second)"
    )
    names = list(next(iter(per_root.values()))["results"])
    width = max(24, *(len(Path(r).name) + 4 for r in args.roots))
    print(f"{'':<32}" + "".join(f"{Path(r).name:>{width}}" for r in args.roots))
    for name in names:
        cells = [per_root[r]["results"][name] for r in args.roots]
        print(f"{name:<32}" + "".join(f"{c['wall']:>{width - 10}.1f} ({c['cpu']:>6.1f})" for c in cells))
    print(
        f"{'videos; frames identical':<32}"
        + "".join(
            f"{str(per_root[r]['num_videos']) + '; ' + str(per_root[r]['frames_identical']):>{width}}"
            for r in args.roots
        )
    )
    for name, r in recipes_out.items():
        print(f"{name:<32}{r['wall']:>{width - 10}.1f} ({r['cpu']:>6.1f})   [{Path(args.roots[0]).name}]")
    for root, clips_s in loader.items():
        print(f"loader, {args.workers} workers, batch 32: {clips_s:.1f} clips/s [{Path(root).name}]")
    out = {
        "clips": args.clips,
        "size": args.size,
        "roots": per_root,
        "recipes": recipes_out,
        "loader_workers": args.workers,
        "loader_clips_per_s": loader,
        "machine": platform.processor() or platform.machine(),
        "threads": 1,
    }
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
