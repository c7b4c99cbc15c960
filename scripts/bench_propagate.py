"""Benchmark one propagation step at 480p: frames/s and peak memory of the fast paths and their dense references.

    python scripts/bench_propagate.py [--frames 3] [--threads 2] [--out bench_results/propagate.json]

Random embeddings on the 60 x 107 grid of a 854x480 frame (D = 64), K = 3 label channels. Each configuration runs
in its own subprocess, so its peak resident memory (getrusage ru_maxrss; tracemalloc does not see torch) is its own;
`rss_base_mb` is the process after imports and inputs, `rss_peak_mb - rss_base_mb` what the step itself adds.
The dense reference of the CRW preset (21 x 6420 context positions) would hold a 6420 x 134820 matrix several times
(> 10 GB), so its reference here is "dense_rows": every logit of the whole context computed, masked to the radius
and top-k'ed, in chunks of target rows (what a non-local implementation costs); --full-dense adds the true dense
path where it fits in half the available memory.
crw_local is the step as `propagate_video` runs it (embeddings made unit vectors once per frame and stacked
position-major, see vidcolor.inference.Embeddings); crw_local_before the step as it ran before (the local pointer
as of bench_track.POINTER_BEFORE, read from git, normalizing the whole ``N D h w`` context in every step).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import bench_worker

GRID, D, K = (60, 107), 64, 3
CONFIGS = {
    # name: (propagator kwargs, context frames, frames exempt from the radius)
    "paper_chunked": (dict(window=3, temperature=0.5), 3, 0),
    "paper_dense": (dict(window=3, temperature=0.5, dense=True), 3, 0),
    "crw_local": (
        dict(
            window=20,
            keep_first=True,
            radius=12,
            radius_shape="disc",
            radius_first=False,
            topk=10,
            temperature=0.05,
            normalize=True,
        ),
        21,
        1,
    ),
    "crw_local_before": ("before", 21, 1),  # the step before (bench_track.POINTER_BEFORE): N D h w, normalized
    "crw_dense_rows": (None, 21, 1),
    "crw_dense": (
        dict(
            window=20,
            keep_first=True,
            radius=12,
            radius_shape="disc",
            radius_first=False,
            topk=10,
            temperature=0.05,
            normalize=True,
            dense=True,
        ),
        21,
        1,
    ),
}


def _dense_rows_crw(feats, labels, tgt, rows=256):
    """Non-local reference of the CRW preset: all Q x M logits, radius mask, top-10, chunked over target rows."""
    import torch
    import torch.nn.functional as F

    from vidcolor.pointer import copy_from_logits, grid_coords, within_radius

    N, _, h, w = feats.shape
    feats, tgt = F.normalize(feats, dim=1), F.normalize(tgt, dim=0)
    f_ref = feats.permute(1, 0, 2, 3).reshape(D, -1)  # D M
    lab = labels.permute(1, 0, 2, 3).reshape(1, K, -1)  # 1 K M
    f_tgt = tgt.reshape(D, -1)  # D Q
    cy, cx = grid_coords(0, h, 0, w)
    out = torch.empty(K, h * w)
    for q0 in range(0, h * w, rows):
        qy, qx = cy[q0 : q0 + rows], cx[q0 : q0 + rows]
        near = within_radius(qy[:, None] - cy[None], qx[:, None] - cx[None], 12, "disc")  # q P
        mask = torch.cat([torch.ones_like(near)] + [near] * (N - 1), dim=1)  # q M
        logits = (f_tgt[:, q0 : q0 + rows].T @ f_ref / 0.05).masked_fill_(~mask, float("-inf"))
        out[:, q0 : q0 + rows] = copy_from_logits(logits[None], lab, 10)[0]
    return out.reshape(K, h, w)


def _before_crw(feats, labels, tgt):
    """The CRW step through the local pointer as of bench_track.POINTER_BEFORE (read from git), on the same
    inputs; the propagator's normalization as it was (each step, the whole context)."""
    import torch.nn.functional as F
    from bench_track import pointer_before

    before = pointer_before()
    if before is None:
        raise SystemExit("no git history: the old local pointer cannot be shown")
    crw, _, num_global = CONFIGS["crw_local"]  # the same settings as crw_local
    return lambda: before.copy_labels_local(
        F.normalize(feats, dim=1),
        labels,
        F.normalize(tgt, dim=0),
        crw["temperature"],
        crw["radius"],
        crw["topk"],
        crw["radius_shape"],
        num_global,
    )


def worker(name: str, frames: int, threads: int, save: str | None = None) -> dict:
    import torch

    from vidcolor.propagate import Propagator

    torch.set_num_threads(threads)
    kwargs, n_ctx, num_global = CONFIGS[name]
    g = torch.Generator().manual_seed(0)
    feats = torch.randn(n_ctx, D, *GRID, generator=g)  # N D h w
    labels = torch.rand(n_ctx, K, *GRID, generator=g)  # N K h w
    tgt = torch.randn(D, *GRID, generator=g)  # D h w
    if kwargs is None:
        step = lambda: _dense_rows_crw(feats, labels, tgt)  # noqa: E731
    elif kwargs == "before":
        step = _before_crw(feats, labels, tgt)
    elif kwargs.get("normalize") and not kwargs.get("dense"):
        # as propagate_video runs it: unit vectors made once per frame (Embeddings), the context stacked
        # position-major (h w N D memory), the step's own normalization off
        import torch.nn.functional as F

        unit = F.normalize(feats, dim=1).permute(2, 3, 0, 1).contiguous().permute(2, 3, 0, 1)  # N D h w view
        unit_tgt = F.normalize(tgt, dim=0)
        prop = Propagator(**{**kwargs, "normalize": False})
        step = lambda: prop.step(unit, labels, unit_tgt, num_global)  # noqa: E731
    else:
        prop = Propagator(**kwargs)
        step = lambda: prop.step(feats, labels, tgt, num_global)  # noqa: E731
    base = bench_worker.rss_mb()
    times = []
    for _ in range(frames):
        t0 = time.perf_counter()
        out = step()  # K h w
        times.append(time.perf_counter() - t0)
    if save:
        torch.save(out, save)
    sec = min(times)  # least disturbed by other users
    return dict(
        name=name,
        context_frames=n_ctx,
        grid_hw=list(GRID),
        dim=D,
        labels=K,
        frames=frames,
        threads=threads,
        sec_per_frame=round(sec, 4),
        frames_per_sec=round(1 / sec, 3),
        sec_per_frame_all=[round(t, 4) for t in times],
        rss_base_mb=round(base, 1),
        rss_peak_mb=round(bench_worker.rss_mb(), 1),
        step_mb=round(bench_worker.rss_mb() - base, 1),
    )


def _fits(name: str) -> bool:
    """Whether a true dense run fits in half of MemAvailable (it holds ~4 float32 copies of Q x M)."""
    n_ctx = CONFIGS[name][1]
    need_gb = 4 * 4 * (GRID[0] * GRID[1]) ** 2 * n_ctx / 1e9
    try:
        avail_gb = (
            next(
                int(l.split()[1])
                for l in Path("/proc/meminfo").read_text().splitlines()
                if l.startswith("MemAvailable")
            )
            / 1e6
        )
    except (OSError, StopIteration):
        return False
    return need_gb < avail_gb / 2


def main() -> None:
    ap = bench_worker.parser(
        __doc__, 3, 2, "bench_results/propagate.json", "steps timed per configuration (best is reported)"
    )
    ap.add_argument("--full-dense", action="store_true", help="also the true dense CRW path, where it fits")
    args = ap.parse_args()
    if bench_worker.serve(args, worker):
        return

    import tempfile

    import torch

    tmpdir = tempfile.TemporaryDirectory()
    names = [n for n in CONFIGS if n != "crw_dense" or (args.full_dense and _fits(n))]
    results = []
    heads = ("ctx", "s/frame", "frames/s", "base MB", "peak MB", "step MB")
    print(f"{'config':16s} " + " ".join(f"{x:>8s}" for x in heads))
    for name in names:
        frames = 1 if "dense" in name else args.frames
        r, error = bench_worker.run_worker(__file__, name, frames, args.threads, f"{tmpdir.name}/{name}.pt")
        if r is None:
            print(f"{name:16s} failed: {error}")
            continue
        results.append(r)
        print(
            f"{name:16s} {r['context_frames']:8d} {r['sec_per_frame']:8.3f} {r['frames_per_sec']:8.2f} "
            f"{r['rss_base_mb']:8.0f} {r['rss_peak_mb']:8.0f} {r['step_mb']:8.0f}",
            flush=True,
        )

    # the fast paths must give the reference's labels (float32 tolerance)
    done = {r["name"] for r in results}
    for r in results:
        ref = {"paper_chunked": "paper_dense", "crw_local": "crw_dense_rows", "crw_local_before": "crw_dense_rows"}.get(
            r["name"]
        )
        if ref in done:
            got, want = (torch.load(f"{tmpdir.name}/{n}.pt") for n in (r["name"], ref))
            diff = (got - want).abs().max()
            r["max_abs_diff_vs_" + ref] = float(diff)
            print(f"{r['name']} vs {ref}: max |diff| = {float(diff):.2e}")
    tmpdir.cleanup()

    from vidcolor.io.atomic import atomic_path

    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps(dict(command=" ".join(sys.argv), results=results), indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
