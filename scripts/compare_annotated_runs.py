"""Score the last round of `vidcolor eval davis.annotations=K` runs on the sequences they all finished (e.g. a run
stopped early on a busy machine): J&F with the annotated frames counted and without them, per run.

    python scripts/compare_annotated_runs.py DAVIS_ROOT NAME=RUN_DIR [NAME=RUN_DIR ...]

A sequence counts when every run has written its results folder (``<run>/davis/results/<seq>/``, written after
its last round); the frames each run annotated are read from its annotated_frames.json when it has one, else (a
run stopped before writing it) taken as the frames whose results equal the ground truth outside void exactly (a
given frame is output as given; a propagated one never is).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vidcolor.evaluation.davis import score_results
from vidcolor.io.davis import DavisRoot, read_results


def exact_frames(root: DavisRoot, results: Path, seq: str) -> list[int]:
    """The frames of `seq` whose results equal the ground truth outside void."""
    gt, void = root.read_annotations(seq)
    pred = read_results(results, seq, root.frame_names(seq), gt.shape[1:])
    return [t for t in range(len(gt)) if ((pred[t] == gt[t]) | void[t]).all()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root")
    parser.add_argument("runs", nargs="+", help="NAME=RUN_DIR")
    args = parser.parse_args()
    root = DavisRoot(args.root)
    runs = dict(item.split("=", 1) for item in args.runs)
    done = [
        seq
        for seq in root.sequences()
        if all(any((Path(r) / "davis" / "results" / seq).glob("*.png")) for r in runs.values())
    ]
    lines = [f"sequences: {', '.join(done)}", "| run | J&F-Mean | J&F-Mean-unannotated |", "|---|---|---|"]
    for name, run in runs.items():
        frames_file = Path(run) / "davis" / "annotated_frames.json"
        if frames_file.is_file():
            annotated = json.loads(frames_file.read_text())["frames"]
        else:
            annotated = {seq: exact_frames(root, Path(run) / "davis" / "results", seq) for seq in done}
            lines.append(f"({name}: annotated frames recovered from its results: {annotated})")
        scores = score_results(root, Path(run) / "davis" / "results", done, annotated={s: annotated[s] for s in done})
        lines.append(f"| {name} | {100 * scores['J&F-Mean']:.1f} | {100 * scores['J&F-Mean-unannotated']:.1f} |")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
