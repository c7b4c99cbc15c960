"""What the subprocess benchmarks share (scripts/bench_protocols.py, scripts/bench_propagate.py): each configuration
runs as a subprocess of the same script (``--worker NAME``), so that its peak resident memory (getrusage
ru_maxrss; tracemalloc does not see torch) is its own, and prints its result as one JSON line."""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
from collections.abc import Callable


def rss_mb() -> float:
    """Peak resident memory of this process so far, MB (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def parser(doc: str, frames: int, threads: int, out: str, frames_help: str) -> argparse.ArgumentParser:
    """The options every such benchmark takes: --frames, --threads, --out, and the hidden --worker / --save."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--frames", type=int, default=frames, help=frames_help)
    ap.add_argument("--threads", type=int, default=threads)
    ap.add_argument("--out", default=out)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--save", help=argparse.SUPPRESS)
    return ap


def serve(args: argparse.Namespace, worker: Callable[[str, int, int, str | None], dict]) -> bool:
    """In a worker subprocess (--worker NAME): run it, print its JSON line, True. Otherwise False."""
    if not args.worker:
        return False
    print(json.dumps(worker(args.worker, args.frames, args.threads, args.save)))
    return True


def run_worker(script: str, name: str, frames: int, threads: int, save: str) -> tuple[dict | None, str]:
    """Run configuration `name` of `script` in its own process with `threads` threads (OMP / MKL too):
    (its result, "") or (None, the last line of its error)."""
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
    run = subprocess.run(
        [sys.executable, script, "--worker", name, "--frames", str(frames), "--threads", str(threads), "--save", save],
        capture_output=True,
        text=True,
        env=env,
    )
    if run.returncode != 0:
        return None, " ".join(run.stderr.strip().splitlines()[-1:])
    return json.loads(run.stdout.strip().splitlines()[-1]), ""
