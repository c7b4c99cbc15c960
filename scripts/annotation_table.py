"""J&F against the number of annotated frames: a table and a plot from `vidcolor eval davis.annotations=K` runs.

    python scripts/annotation_table.py OUT_DIR NAME=RUN_DIR [NAME=RUN_DIR ...] [--ks 1 2 3 5]

Each RUN_DIR is an eval run folder (its davis/metrics.json holds "rounds": the figures after each round, K = 1 ..
davis.annotations). Writes OUT_DIR/annotations_table.md (J&F with the annotated frames counted, as XMem++ does,
and without them) and OUT_DIR/jf_vs_annotations.png, and prints the table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vidcolor.io.atomic import atomic_path
from vidcolor.viz.plots import plot_rounds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("runs", nargs="+", help="NAME=RUN_DIR")
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 2, 3, 5])
    args = parser.parse_args()
    methods = {}
    for item in args.runs:
        name, run = item.split("=", 1)
        scores = json.loads((Path(run) / "davis" / "metrics.json").read_text())
        methods[name] = [r for r in scores["rounds"] if r["annotations"] in args.ks]
    head = " | ".join(f"K={k}" for k in args.ks) + " | " + " | ".join(f"K={k} w/o" for k in args.ks)
    lines = [
        "J&F-Mean with the annotated frames counted (as XMem++), then without them (w/o)",
        "",
        f"| method | {head} |",
        "|---|" + "---|" * (2 * len(args.ks)),
    ]
    for name, rows in methods.items():
        by_k = {r["annotations"]: r for r in rows}
        with_ = [f"{100 * by_k[k]['J&F-Mean']:.1f}" if k in by_k else "-" for k in args.ks]
        without = [f"{100 * by_k[k]['J&F-Mean-unannotated']:.1f}" if k in by_k else "-" for k in args.ks]
        lines.append(f"| {name} | {' | '.join(with_)} | {' | '.join(without)} |")
    table = "\n".join(lines) + "\n"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "annotations_table.md") as tmp:
        Path(tmp).write_text(table)
    plot_rounds(methods, out / "jf_vs_annotations.png")
    print(table)


if __name__ == "__main__":
    main()
