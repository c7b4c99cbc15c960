"""Print one Markdown table from the summary.json of several `vidcolor eval` run dirs.

    python scripts/results_table.py outputs/demo/eval_*        (also writes nothing: redirect or tee it)
    python scripts/results_table.py --plot table.png RUN ...   (and the table as bars, `viz.plots.plot_table`)

Rows are read as the sweep table reads them (`vidcolor.cli.sweep_table.summary_row`); figures in percent.
"""

from __future__ import annotations

import sys
from pathlib import Path

from vidcolor.cli.sweep_table import summary_row

COLUMNS = [
    "davis/J&F-Mean",
    "davis/J-Mean",
    "davis/F-Mean",
    "jhmdb/pck@0.1",
    "jhmdb/pck@0.2",
    "badja/pck@0.1",
    "badja/pck@0.2",
]


def main(run_dirs: list[str], plot: str | None = None) -> None:
    rows = [summary_row(path) for run in run_dirs if (path := Path(run) / "summary.json").is_file()]
    used = [c for c in COLUMNS if any(c in r for r in rows)]
    if plot:
        from vidcolor.viz.plots import plot_table

        values = [[100 * r[c] if isinstance(r.get(c), (int, float)) else float("nan") for c in used] for r in rows]
        plot_table([str(r["name"]) for r in rows], used, values, plot)
    print("| method | " + " | ".join(c.replace("/", " ", 1) for c in used) + " |")
    print("|---|" + "---|" * len(used))
    for r in rows:
        cells = [r.get(c) for c in used]
        print(f"| {r['name']} | " + " | ".join("" if c is None else f"{100 * c:.1f}" for c in cells) + " |")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--plot"]:
        main(args[2:], plot=args[1])
    else:
        main(args)
