"""Benchmark `vidcolor track` end to end on a real 480p DAVIS sequence: frames/s and each stage's share.

    python scripts/bench_track.py [--root ../shared/data/davis-mini] [--seq dog] [--frames 0] \
        [--presets paper crw] [--threads 2] [--out bench_results/track.json]

The streaming path of `vidcolor track` (tasks/videos.track_video with the shipped model) with the stages
timed: decode (JPEG / video decoding), input (resize + Lab to the network input), embed (backbone + 3D head),
propagate (the pointer step and the context bookkeeping: the rest of the loop), upsample (label maps to the
image + arg-max), write (palette PNGs, overlay drawing + H.264 encoding, strip). Each preset runs twice in the
same process, the fast paths on and off ("new" / "old": `--no-compare` for new only), and the two runs' masks
must be identical (checked, reported as `identical`). `--frames 0` tracks the whole sequence.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STAGES = ("decode", "input", "embed", "propagate", "upsample", "write")


class TimedEmbedder:
    """The embedder with its calls timed into ``times["embed"]`` (everything else passes through)."""

    def __init__(self, embedder, times: dict):
        self._embedder, self._times = embedder, times

    def __getattr__(self, name):
        attr = getattr(self._embedder, name)
        if name not in ("backbone", "head", "embed_frames"):
            return attr

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            out = attr(*args, **kwargs)
            self._times["embed"] = self._times.get("embed", 0.0) + time.perf_counter() - t0
            return out

        return timed


def propagator_config(preset: str):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("track", overrides=["video=v", f"propagator={preset}"]).propagator


def use_fast_paths(fast: bool) -> None:
    """Switch the fast paths of this issue on (new) or back to the code they replaced (old), in this process:
    the arg-max (channel loop vs torch argmax), the overlay (foreground-only vs every pixel blended), the overlay
    video's x264 preset (veryfast vs the default medium), the local pointer's tile masks (cached vs rebuilt), the
    local pointer itself (grouped top-k on a position-major context vs the tiles as of commit POINTER_BEFORE, read
    from git) and the unit-length embeddings (once per frame vs the whole context in every step)."""
    from vidcolor import pointer, propagate
    from vidcolor.inference import Embeddings
    from vidcolor.propagate import first_argmax
    from vidcolor.tasks import segments, videos
    from vidcolor.viz.overlay import OVERLAY_PRESET, overlay, overlay_reference

    if not FAST:
        FAST.update(
            local_tile_bias=pointer.local_tile_bias,
            copy_labels_local=pointer.copy_labels_local,
            before=pointer_before(),
        )
        if FAST["before"] is not None:  # the old pointer with its tile masks rebuilt, as it was
            FAST["before"].local_tile_bias = FAST["before"].local_tile_bias.__wrapped__
    before, EmbeddingsBefore = FAST["before"], FAST.setdefault("embeddings_before", _embeddings_before())
    segments.first_argmax = first_argmax if fast else (lambda scores: scores.argmax(0))
    videos.overlay = overlay if fast else overlay_reference
    videos.OVERLAY_PRESET = OVERLAY_PRESET if fast else None
    old_bias = FAST["local_tile_bias"] if before is not None else FAST["local_tile_bias"].__wrapped__
    pointer.local_tile_bias = FAST["local_tile_bias"] if fast else old_bias
    if fast or before is None:
        propagate.copy_labels_local = FAST["copy_labels_local"]
    else:  # the old pointer took (f_ref, labels_ref, f_tgt, ...)
        propagate.copy_labels_local = lambda f_ref, f_tgt, labels, *rest: before.copy_labels_local(
            f_ref, labels, f_tgt, *rest
        )
    propagate.Embeddings = Embeddings if fast else EmbeddingsBefore
    propagate.replace = replace if fast else (lambda propagator, **changes: propagator)


def _embeddings_before():
    from vidcolor.inference import Embeddings

    class EmbeddingsBefore(Embeddings):
        """Embeddings as before: not normalized when made (each step normalizes its context), ``N D h w`` memory."""

        def __init__(self, embedder, x, mode, normalize=False):
            super().__init__(embedder, x, mode)

        def for_target(self, ctx, t):
            feats_ctx, feat_tgt = super().for_target(ctx, t)
            return feats_ctx.contiguous(), feat_tgt.contiguous()

    return EmbeddingsBefore


POINTER_BEFORE = "e35db5e"  # the last commit with the local pointer this issue replaced (concatenated top-k)


def pointer_before():
    """vidcolor/pointer.py as of POINTER_BEFORE, as a module (None, with a note, where git cannot show it)."""
    import subprocess
    import types

    run = subprocess.run(
        ["git", "-C", str(REPO), "show", f"{POINTER_BEFORE}:src/vidcolor/pointer.py"], capture_output=True, text=True
    )
    if run.returncode != 0:
        print(f"bench_track: no git history ({run.stderr.strip()[:80]}): 'old' keeps the new local pointer")
        return None
    module = types.ModuleType("pointer_before")
    exec(compile(run.stdout, f"pointer.py@{POINTER_BEFORE}", "exec"), module.__dict__)
    return module


FAST: dict = {}


def run_preset(preset: str, fast: bool, video: Path, mask: Path, frames: int | None, out: Path) -> dict:
    from hydra.utils import instantiate

    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.tasks import videos
    from vidcolor.tasks.segments import PointerSegmentTracker

    use_fast_paths(fast)
    net = load_checkpoint(REPO / "assets" / "models" / "cpu_track" / "model.ckpt").net
    times: dict[str, float] = {}
    tracker = PointerSegmentTracker(TimedEmbedder(net, times), instantiate(propagator_config(preset)))
    opened = videos.open_video(video, mask, 24.0, frames)
    start = time.perf_counter()
    count = videos.track_video(tracker, opened, out, frames, times=times, folder_fps=24.0)
    total = time.perf_counter() - start
    use_fast_paths(True)
    times["propagate"] = total - sum(times.get(s, 0.0) for s in STAGES if s != "propagate")
    row = dict(
        preset=preset,
        path="new" if fast else "old",
        frames=count,
        seconds=round(total, 3),
        frames_per_sec=round(count / total, 3),
    )
    for s in STAGES:
        row[f"{s}_sec_per_frame"] = round(times.get(s, 0.0) / count, 4)
        row[f"{s}_share"] = round(times.get(s, 0.0) / total, 3)
    # the propagation step alone, per propagated frame (what the 0.25 s/frame target is about)
    row["propagate_sec_per_step"] = round(times["propagate"] / max(count - 1, 1), 4)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "davis-mini"))
    ap.add_argument("--seq", default="dog")
    ap.add_argument("--frames", type=int, default=0, help="frames to track (0: the whole sequence)")
    ap.add_argument("--presets", nargs="+", default=["paper", "crw"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-compare", action="store_true", help="time the fast paths only (no old-path run)")
    ap.add_argument("--out", default="bench_results/track.json")
    args = ap.parse_args()

    import numpy as np
    import torch

    from vidcolor.io.images import read_label_png

    torch.set_num_threads(args.threads)
    root = Path(args.root)
    video = root / "JPEGImages" / "480p" / args.seq
    mask = root / "Annotations" / "480p" / args.seq / "00000.png"
    if not video.is_dir():
        sys.exit(f"bench_track: {video}: not found; pass --root (a DAVIS root) and --seq")
    frames = args.frames or None
    rows = []
    heads = ("frames/s", *(f"{s[:6]}" for s in STAGES), "prop s/step")
    print(f"{'preset':8s} {'path':4s} " + " ".join(f"{h:>11s}" for h in heads))
    with tempfile.TemporaryDirectory() as tmp:
        for preset in args.presets:
            outs = {}
            for fast in [True] if args.no_compare else [False, True]:
                out = Path(tmp) / f"{preset}_{fast}"
                row = run_preset(preset, fast, video, mask, frames, out)
                outs[fast] = np.stack([read_label_png(p) for p in sorted((out / "masks").glob("*.png"))])
                shares = " ".join(f"{row[f'{s}_sec_per_frame']:6.3f} {100 * row[f'{s}_share']:3.0f}%" for s in STAGES)
                print(
                    f"{preset:8s} {row['path']:4s} {row['frames_per_sec']:11.2f} {shares} "
                    f"{row['propagate_sec_per_step']:11.3f}",
                    flush=True,
                )
                rows.append(row)
            if len(outs) == 2:
                same = bool(np.array_equal(outs[False], outs[True]))
                rows[-1]["identical_to_old"] = same
                print(f"{preset}: new masks identical to old: {same}")
    from vidcolor.io.atomic import atomic_path

    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(
            json.dumps(
                dict(
                    command=" ".join(sys.argv),
                    sequence=args.seq,
                    threads=args.threads,
                    stages=list(STAGES),
                    results=rows,
                ),
                indent=2,
            )
            + "\n"
        )
    print(f"wrote {args.out} (cells: s/frame and share of the wall time per stage)")


if __name__ == "__main__":
    main()
