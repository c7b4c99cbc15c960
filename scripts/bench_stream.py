"""Benchmark streaming `vidcolor track` on long videos: frames/s and peak RSS for each length.

    python scripts/bench_stream.py [--minutes 1 5] [--fps 30] [--size 1280 720] [--propagator cpu_track]
        [--in-memory] [--out bench_results/stream.json]

Makes a synthetic video of moving shapes (a disc and a box over a textured background; H.264) of each length,
then tracks it with `vidcolor track`'s own code (cli/track.run, the shipped model) in a fresh subprocess, so each
peak resident memory (getrusage ru_maxrss of that process) is its own. Streaming holds only the propagator's
context, so the peaks of the lengths should agree (the issue: within 10%); `--in-memory` also times the
in-memory reference (the whole video decoded and every mask held, through the API), whose peak grows with the
length. Writes JSON and a markdown table.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def make_video(path: Path, num_frames: int, fps: float, size_wh: tuple[int, int]) -> Path:
    """Moving shapes, written frame by frame; the first-frame mask (disc = 1, box = 2) beside it as .png."""
    import cv2
    import numpy as np

    from vidcolor.io.images import write_label_png
    from vidcolor.io.video import VideoWriter

    w, h = size_wh
    rng = np.random.default_rng(0)
    noise = rng.integers(0, 256, (h // 16 + 1, w // 16 + 1, 3)).astype(np.uint8)
    background = (cv2.resize(noise, (w, h), interpolation=cv2.INTER_LINEAR) // 2).astype(np.uint8)  # H W 3
    r = h // 8
    with VideoWriter(path, fps, preset="veryfast") as out:
        for t in range(num_frames):
            phase = 2 * np.pi * t / (fps * 10)  # one loop every 10 s
            frame, mask = background.copy(), np.zeros((h, w), np.uint8)
            cx, cy = int(w / 2 + w / 3 * np.cos(phase)), int(h / 2 + h / 4 * np.sin(phase))
            bx, by = int(w / 2 - w / 4 * np.sin(phase)), int(h / 2 + h / 5 * np.cos(2 * phase))
            cv2.rectangle(frame, (bx - r, by - r), (bx + r, by + r), (40, 200, 60), -1)
            cv2.rectangle(mask, (bx - r, by - r), (bx + r, by + r), 2, -1)
            cv2.circle(frame, (cx, cy), r, (230, 80, 40), -1)
            cv2.circle(mask, (cx, cy), r, 1, -1)
            out.write(frame)
            if t == 0:
                write_label_png(path.with_suffix(".png"), mask)
    return path


def worker(video: str, out: str, propagator: str, stream: bool, threads: int) -> dict:
    """stream: `vidcolor track`'s own code (cli/track.run); else the in-memory reference: the whole video decoded
    (io.video.read_video), all masks held (`vidcolor.load().track` on the array), then written."""
    import torch
    from hydra import compose, initialize_config_dir

    import vidcolor
    from vidcolor.cli.track import run
    from vidcolor.io.davis import write_results
    from vidcolor.io.video import read_video

    torch.set_num_threads(threads)
    mask = Path(video).with_suffix(".png")
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(
            "track",
            overrides=[
                f"video={video}",
                f"mask={mask}",
                f"propagator={propagator}",
                "device=cpu",
                "adapt=none",
                f"out={out}",
            ],
            return_hydra_config=True,
        )  # the overrides as a command line's
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    start = time.perf_counter()
    if stream:
        run(cfg)
    else:
        frames, _ = read_video(video)  # T H W 3: the whole video
        model = vidcolor.load(propagator=propagator, device="cpu", adapt="none")
        masks = model.track(frames, mask)  # T H W: all masks held
        write_results(Path(out), "masks", [f"{i:05d}" for i in range(len(masks))], masks)
    sec = time.perf_counter() - start
    frames = len(list((Path(out) / "masks").glob("*.png")))
    return dict(
        frames=frames,
        seconds=round(sec, 2),
        frames_per_sec=round(frames / sec, 3),
        rss_base_mb=round(base, 1),
        rss_peak_mb=round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1.0, 5.0], help="video lengths in minutes")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--size", type=int, nargs=2, default=[1280, 720], metavar=("W", "H"))
    ap.add_argument("--propagator", default="cpu_track", help="conf/propagator preset (track's default)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument(
        "--in-memory", action="store_true", help="also run the in-memory reference (whole video, all masks)"
    )
    ap.add_argument("--out", default="bench_results/stream.json")
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        video, out, stream = args.worker
        print(json.dumps(worker(video, out, args.propagator, stream == "stream", args.threads)))
        return

    rows = []
    print(f"{'minutes':>7s} {'frames':>7s} {'path':>9s} {'frames/s':>9s} {'peak RSS MB':>12s}")
    with tempfile.TemporaryDirectory() as tmp:
        for minutes in args.minutes:
            num_frames = max(2, round(minutes * 60 * args.fps))
            video = make_video(Path(tmp) / f"shapes_{num_frames}.mp4", num_frames, args.fps, tuple(args.size))
            for path in ["stream", "in_memory"] if args.in_memory else ["stream"]:
                out = Path(tmp) / f"out_{num_frames}_{path}"
                res = subprocess.run(
                    [
                        sys.executable,
                        __file__,
                        "--worker",
                        str(video),
                        str(out),
                        path,
                        "--propagator",
                        args.propagator,
                        "--threads",
                        str(args.threads),
                    ],
                    capture_output=True,
                    text=True,
                )
                if res.returncode != 0:
                    print(f"{minutes:7.2f} {num_frames:7d} {path:>9s} failed: {res.stderr.strip().splitlines()[-1:]}")
                    continue
                r = dict(minutes=minutes, path=path, **json.loads(res.stdout.strip().splitlines()[-1]))
                rows.append(r)
                print(
                    f"{minutes:7.2f} {r['frames']:7d} {path:>9s} {r['frames_per_sec']:9.2f} {r['rss_peak_mb']:12.0f}",
                    flush=True,
                )
    streams = [r["rss_peak_mb"] for r in rows if r["path"] == "stream"]
    spread = (max(streams) - min(streams)) / min(streams) if len(streams) > 1 else 0.0
    print(f"streaming peak RSS spread over the lengths: {100 * spread:.1f}% (max vs min)")
    from vidcolor.io.atomic import atomic_path

    summary = dict(
        command=" ".join(sys.argv),
        fps=args.fps,
        size_wh=args.size,
        propagator=args.propagator,
        threads=args.threads,
        results=rows,
        stream_peak_spread=round(spread, 4),
    )
    with atomic_path(Path(args.out)) as tmp_path:
        tmp_path.write_text(json.dumps(summary, indent=2) + "\n")
    lines = ["| minutes | frames | path | frames/s | peak RSS MB |", "|---|---|---|---|---|"]
    lines += [
        f"| {r['minutes']} | {r['frames']} | {r['path']} | {r['frames_per_sec']} | {r['rss_peak_mb']} |" for r in rows
    ]
    with atomic_path(Path(args.out).with_suffix(".md")) as tmp_path:
        tmp_path.write_text(f"`{summary['command']}`\n\n" + "\n".join(lines) + "\n")
    print(f"wrote {args.out} and {Path(args.out).with_suffix('.md')}")


if __name__ == "__main__":
    main()
