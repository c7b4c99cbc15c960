"""Benchmark the published protocols side by side: the `dino` and `crw` presets of the one propagator against
plain-torch transcriptions of DINO's and CRW's own loops (`vidcolor.propagate_reference`), on the same features.

    python scripts/bench_protocols.py [--frames 30] [--threads 1] [--dtype float32|float64] [--runs ...] [--out F]

Random features of a ViT-S/8 at 480p: T frames of a 60 x 104 grid (DINO's 832x480 input), 384 dims, 3 label channels
(background + two objects). Each run is a whole video, frame by frame, from the features to the masks at the frame
size: `dino` (propagator=dino through `propagate_video` and `probs_to_mask`) vs `dino_loop` (the script's loop and
output, its neighbourhood mask built on the first frame with its four Python loops, as it does once per video);
`crw` (propagator=crw with pad_first and radius_shape=disc_open, CRW's two own rules, at 832x480) vs `crw_loop`
(test.py's padded context, dense affinities in query chunks, cv2 bilinear + arg-max). Each run is its own subprocess,
so its peak resident memory (getrusage ru_maxrss) is its own; `step_mb` = peak - the process after imports and
inputs. Each preset runs before and after its loop and the faster run counts (the machine's load changes over the
minutes a loop takes; both runs must give the same masks). Labels: pixels that differ between the preset and its loop
(0 = equal) and the largest soft-label
difference on the grid. The load average of the machine is recorded before and after.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import bench_worker

GRID, D, K = (60, 104), 384, 3
FRAME_HW = {"dino": (480, 854), "crw": (480, 832)}  # DINO: nearest back to DAVIS's 854; CRW: the grid's 8x
RUNS = ("dino", "dino_loop", "crw", "crw_loop")
DTYPE_ENV = "VIDCOLOR_BENCH_DTYPE"  # --dtype, handed to the worker processes


def first_mask(frame_hw):
    import numpy as np

    H, W = frame_hw
    yy, xx = np.mgrid[:H, :W]
    mask = np.zeros((H, W), np.uint8)
    mask[((yy - 0.45 * H) / (0.25 * H)) ** 2 + ((xx - 0.3 * W) / (0.15 * W)) ** 2 < 1] = 1
    mask[((yy - 0.6 * H) / (0.2 * H)) ** 2 + ((xx - 0.7 * W) / (0.2 * W)) ** 2 < 1] = 2
    return mask


class TableEmbedder:
    """A 2D embedder that returns stored features: frame t's network input is the constant t."""

    def __init__(self, feats):
        self.feats = feats

    def embed_frames(self, x):
        return self.feats[int(x[0, 0, 0, 0])][None]


def preset(name: str, **overrides):
    import yaml

    from vidcolor.propagate import Propagator
    from vidcolor.resources import conf_dir

    values = yaml.safe_load((Path(conf_dir()) / "propagator" / f"{name}.yaml").read_text())
    values = {k: v for k, v in values.items() if k not in ("_target_", "defaults")}
    return Propagator(**{**values, **overrides})


def worker(name: str, frames: int, threads: int, save: str) -> dict:
    import numpy as np
    import torch

    from vidcolor import propagate_reference as ref
    from vidcolor.propagate import first_argmax, grid_to_image, labels_to_grid, propagate_video
    from vidcolor.tasks.segments import mask_to_onehot, probs_to_mask

    torch.set_num_threads(threads)
    protocol = name.split("_")[0]
    frame_hw = FRAME_HW[protocol]
    g = torch.Generator().manual_seed(0)
    dtype = getattr(torch, os.environ.get(DTYPE_ENV, "float32"))
    feats = torch.randn(frames, D, *GRID, generator=g).to(dtype)  # T D h w
    mask = first_mask(frame_hw)
    if protocol == "dino":
        labels0 = (
            ref.dino_first_labels(mask, GRID)
            if name.endswith("loop")
            else labels_to_grid(mask_to_onehot(mask, 2), GRID, "nearest")
        )  # K h w
    else:
        labels0 = labels_to_grid(mask_to_onehot(mask, 2), GRID)
    labels0 = labels0.to(dtype)
    index = torch.arange(frames, dtype=torch.float32).view(frames, 1, 1, 1).expand(frames, 1, 2, 2)
    if name == "dino":
        prop = preset("dino")
        soft = propagate_video(TableEmbedder(feats), index, labels0, prop)
        decode = lambda p: probs_to_mask(p, frame_hw, prop, stride=8).numpy().astype(np.uint8)  # noqa: E731
    elif name == "crw":
        prop = preset("crw", pad_first=True, radius_shape="disc_open")
        soft = propagate_video(TableEmbedder(feats), index, labels0, prop)
        decode = lambda p: first_argmax(grid_to_image(p, frame_hw)).numpy().astype(np.uint8)  # noqa: E731
    elif name == "dino_loop":
        soft = ref.dino_loop(feats, labels0)
        decode = lambda p: ref.dino_mask(p, 8, frame_hw)  # noqa: E731
    else:
        soft = ref.crw_loop(feats, labels0)
        decode = lambda p: ref.crw_mask(p, frame_hw)  # noqa: E731
    if name in ("dino", "crw"):
        next(soft)  # frame 0: the given labels
    base = bench_worker.rss_mb()
    times, masks, maps = [], [mask], []
    t0 = time.perf_counter()
    for _ in range(1, frames):
        p = next(soft)  # K h w
        masks.append(decode(p))
        maps.append(p.clone())
        t1 = time.perf_counter()
        times.append(t1 - t0)
        t0 = t1
    np.save(save + ".npy", np.stack(masks))
    torch.save(torch.stack(maps), save + ".pt")
    steady = times[-min(5, len(times)) :]
    return dict(
        name=name,
        frames=frames,
        grid_hw=list(GRID),
        dim=D,
        labels=K,
        threads=threads,
        frame_hw=list(frame_hw),
        sec_per_frame=round(sum(times) / len(times), 4),
        sec_per_frame_steady=round(sum(steady) / len(steady), 4),
        sec_total=round(sum(times), 2),
        sec_per_frame_all=[round(t, 4) for t in times],
        rss_base_mb=round(base, 1),
        rss_peak_mb=round(bench_worker.rss_mb(), 1),
        step_mb=round(bench_worker.rss_mb() - base, 1),
    )


def load_average() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def main() -> None:
    ap = bench_worker.parser(__doc__, 30, 1, "bench_results/protocols.json", "frames of the video (frame 0 = the mask)")
    ap.add_argument("--runs", nargs="+", default=list(RUNS), choices=RUNS)
    ap.add_argument(
        "--dtype",
        default="float32",
        choices=["float32", "float64"],
        help="the features' and labels' precision (float64: are the labels equal without float32 rounding?)",
    )
    args = ap.parse_args()
    if bench_worker.serve(args, worker):  # a worker: its dtype comes from the environment its parent set
        return
    os.environ[DTYPE_ENV] = args.dtype  # for the workers (their own processes)

    import tempfile

    import numpy as np
    import torch

    tmp = tempfile.TemporaryDirectory()
    load_before, results = load_average(), {}
    print(
        f"load average before: {load_before} on {os.cpu_count()} cores; {args.frames} frames, "
        f"{GRID[0]}x{GRID[1]} grid, {D} dims, {args.threads} thread(s), {args.dtype}",
        flush=True,
    )
    # each preset runs before and after its loop (the faster of the two is kept, as a shared machine's load
    # changes over the minutes a loop takes); the loops once (they take minutes)
    order = [n for protocol in ("dino", "crw") for n in (protocol, protocol + "_loop", protocol) if n in args.runs]
    for i, name in enumerate(order):
        save = f"{tmp.name}/{name}" + ("" if name not in order[:i] else ".again")
        r, error = bench_worker.run_worker(__file__, name, args.frames, args.threads, save)
        if r is None:
            print(f"{name:10s} failed: {error}", flush=True)
            continue
        r["load_average"] = load_average()
        print(
            f"  {name:10s} {r['sec_per_frame']:8.3f} s/frame (steady {r['sec_per_frame_steady']:.3f}), "
            f"peak {r['rss_peak_mb']:.0f} MB (+{r['step_mb']:.0f}), load {r['load_average']}",
            flush=True,
        )
        if save.endswith(".again"):
            same = np.array_equal(np.load(save + ".npy"), np.load(f"{tmp.name}/{name}.npy"))
            r["timings"] = results[name].get("timings", [results[name]["sec_per_frame"]]) + [r["sec_per_frame"]]
            if not same:
                raise SystemExit(f"{name}: the two runs of the preset gave different masks")
            if r["sec_per_frame"] >= results[name]["sec_per_frame"]:
                results[name]["timings"] = r["timings"]
                continue
        results[name] = r
    rows = []
    for protocol in ("dino", "crw"):
        ours, loop = results.get(protocol), results.get(protocol + "_loop")
        if not (ours and loop):
            continue
        a, b = (np.load(f"{tmp.name}/{n}.npy") for n in (protocol, protocol + "_loop"))
        sa, sb = (torch.load(f"{tmp.name}/{n}.pt") for n in (protocol, protocol + "_loop"))
        row = dict(
            protocol=protocol,
            preset_sec_per_frame=ours["sec_per_frame"],
            loop_sec_per_frame=loop["sec_per_frame"],
            speedup=round(loop["sec_per_frame"] / ours["sec_per_frame"], 1),
            speedup_steady=round(loop["sec_per_frame_steady"] / ours["sec_per_frame_steady"], 1),
            preset_peak_mb=ours["rss_peak_mb"],
            loop_peak_mb=loop["rss_peak_mb"],
            preset_step_mb=ours["step_mb"],
            loop_step_mb=loop["step_mb"],
            pixels_differ=int((a != b).sum()),
            pixels=int(a[1:].size),
            max_soft_diff=float((sa[:, : sb.shape[1]] - sb).abs().max()),
        )
        rows.append(row)
    load_after = load_average()
    heads = (
        "protocol",
        "preset s/f",
        "loop s/f",
        "speedup",
        "steady x",
        "preset MB",
        "loop MB",
        "px differ",
        "max soft diff",
    )
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for r in rows:
        lines.append(
            f"| {r['protocol']} | {r['preset_sec_per_frame']:.3f} | {r['loop_sec_per_frame']:.2f} | "
            f"{r['speedup']:.1f}x | {r['speedup_steady']:.1f}x | {r['preset_peak_mb']:.0f} "
            f"(+{r['preset_step_mb']:.0f}) | {r['loop_peak_mb']:.0f} (+{r['loop_step_mb']:.0f}) | "
            f"{r['pixels_differ']} / {r['pixels']} | {r['max_soft_diff']:.1e} |"
        )
    print("\n".join(lines))
    print(f"load average after: {load_after}")
    tmp.cleanup()

    from vidcolor.io.atomic import atomic_path

    with atomic_path(Path(args.out)) as out:
        out.write_text(
            json.dumps(
                dict(
                    command=" ".join(sys.argv),
                    cpu_count=os.cpu_count(),
                    load_average_before=load_before,
                    load_average_after=load_after,
                    table=lines,
                    rows=rows,
                    runs=list(results.values()),
                ),
                indent=2,
            )
            + "\n"
        )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
