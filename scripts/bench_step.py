"""The frame-by-frame tracker (`Model.tracker().step`) against the streaming `track` of a reference commit (main
before the tracker with state), per frame, on a davis-mini video at 480p with the shipped model; masks compared.

    python scripts/bench_step.py [--video dog] [--ref main] [--repeats 2] [--threads 1]

Each measurement runs in its own process (the reference's source is `git archive`d into a temporary folder and put
first on PYTHONPATH), alternating reference and new so that a busy machine slows both alike. Prints a table and
writes bench_results/bench_step.json. A benchmark, not a test: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def worker(mode: str, video: Path, mask: Path, out: Path) -> None:
    """One timed run in this process: ``stream`` (the batch call, either version) or ``step`` (new only)."""
    import numpy as np

    import vidcolor
    from vidcolor.io.images import read_label_png
    from vidcolor.io.video import read_video

    model = vidcolor.load(device="cpu", adapt="none")  # tracking alone
    frames, _ = read_video(video)  # T H W 3, decoded first
    first = read_label_png(mask)
    tracker = model.segment_tracker()
    list(tracker.stream(frames[:4], first))  # warm-up
    t0, c0 = time.perf_counter(), time.process_time()
    if mode == "step":
        step = model.tracker(num_frames=len(frames))
        masks = [step.step(f, first if t == 0 else None) for t, f in enumerate(frames)]
    else:
        masks = [m for _, m in tracker.stream(frames, first, num_frames=len(frames))]
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    np.save(out.with_suffix(".npy"), np.stack(masks))
    out.write_text(
        json.dumps(
            {
                "mode": mode,
                "frames": len(frames),
                "seconds": seconds,
                "ms_per_frame": 1000 * seconds / len(frames),
                "cpu_ms_per_frame": 1000 * cpu / len(frames),
            }
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", default="dog")
    parser.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "davis-mini"))
    parser.add_argument("--ref", default="main", help="the reference commit (its streaming track)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--worker", nargs=2, metavar=("MODE", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    video = Path(args.data) / "JPEGImages" / "480p" / args.video
    mask = Path(args.data) / "Annotations" / "480p" / args.video / "00000.png"
    if args.worker:
        worker(args.worker[0], video, mask, Path(args.worker[1]))
        return
    import numpy as np

    env = {
        **os.environ,
        "OMP_NUM_THREADS": str(args.threads),
        "MKL_NUM_THREADS": str(args.threads),
        "VIDCOLOR_MODEL": str(ROOT / "assets" / "models" / "cpu_track" / "model.ckpt"),
    }
    with tempfile.TemporaryDirectory() as tmp:
        old_src = Path(tmp) / "ref"
        old_src.mkdir()
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", args.ref, "src", "conf"], check=True, capture_output=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(old_src)], input=archive, check=True)
        runs = []
        for r in range(args.repeats):
            for label, mode, path in (
                ("ref stream", "stream", old_src / "src"),
                ("new stream", "stream", ROOT / "src"),
                ("new step", "step", ROOT / "src"),
            ):
                out = Path(tmp) / f"{label.replace(' ', '_')}_{r}.json"
                run_env = {**env, "PYTHONPATH": str(path)}
                subprocess.run(
                    [sys.executable, __file__, "--video", args.video, "--data", args.data, "--worker", mode, str(out)],
                    check=True,
                    env=run_env,
                )
                result = json.loads(out.read_text())
                result.update(label=label, repeat=r, masks=str(out.with_suffix(".npy")))
                runs.append(result)
        ref = np.load(runs[0]["masks"])
        for run in runs:
            run["identical_to_ref"] = bool(np.array_equal(np.load(run.pop("masks")), ref))
    print(f"{args.video} 480p, shipped model, {args.threads} thread(s), {runs[0]['frames']} frames (decoded first)")
    print("| run | repeat | wall ms / frame | CPU ms / frame | masks identical to the reference |")
    print("|---|---|---|---|---|")
    for run in runs:
        print(
            f"| {run['label']} | {run['repeat']} | {run['ms_per_frame']:.1f} | {run['cpu_ms_per_frame']:.1f} | "
            f"{run['identical_to_ref']} |"
        )
    best = {}
    for run in runs:
        best[run["label"]] = min(best.get(run["label"], float("inf")), run["cpu_ms_per_frame"])
    print("best CPU ms / frame:", ", ".join(f"{k} {v:.1f}" for k, v in best.items()))
    dest = ROOT / "bench_results" / "bench_step.json"
    dest.parent.mkdir(exist_ok=True)
    dest.write_text(
        json.dumps(
            {
                "video": args.video,
                "ref": args.ref,
                "threads": args.threads,
                "runs": runs,
                "best_cpu_ms_per_frame": best,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
