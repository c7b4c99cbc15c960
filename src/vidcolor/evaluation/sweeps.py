"""One table of every run's headline numbers in a sweep folder (the multirun callback `vidcolor.cli.sweep_table`,
the app's run view and scripts/results_table.py read runs through it).

Reads ``<sweep dir>/<job>/summary.json`` written by `vidcolor eval` and writes ``sweep_table.md`` and
``sweep_table.csv`` in the sweep dir, one row per setting (the job's overrides), one column per figure, and
``sweep_plot.png``: the headline figures (`HEADLINE`: DAVIS J&F, JHMDB and BADJA PCK) as bars, one per setting.
"""

# Function-local imports: PyYAML only when a sweep is read.

from __future__ import annotations

import csv
import json
from pathlib import Path

from vidcolor.io.atomic import atomic_path


def summary_row(summary: Path) -> dict:
    """One run's summary.json (written by `vidcolor eval`) as a flat row: {"name": ..., "<task>/<figure>": value}."""
    data = json.loads(Path(summary).read_text())
    row = {"name": data.get("name")}
    for task, figures in data["tasks"].items():
        row.update({f"{task}/{k}": v for k, v in figures.items()})
    return row


def collect(sweep_dir: Path) -> tuple[list[str], list[dict]]:
    """(columns, rows): one row per job, its `setting` the overrides that differ between jobs."""
    rows = []

    # job folders in job order: numbers numerically, then other names (a custom hydra.sweep.subdir) by name;
    # a tuple key, as int and str do not compare
    def job_order(p: Path):
        return (0, int(p.parent.name), "") if p.parent.name.isdigit() else (1, 0, p.parent.name)

    for summary in sorted(sweep_dir.glob("*/summary.json"), key=job_order):
        overrides_file = summary.parent / ".hydra" / "overrides.yaml"
        overrides = []
        if overrides_file.is_file():
            import yaml

            overrides = yaml.safe_load(overrides_file.read_text()) or []
        figures = {k: v for k, v in summary_row(summary).items() if k != "name"}
        rows.append({"job": summary.parent.name, "setting": overrides, **figures})
    # the setting column shows what varies between jobs; overrides shared by every job go in the table's title
    shared = set.intersection(*(set(r["setting"]) for r in rows)) if rows else set()
    for r in rows:
        r["setting"] = " ".join(o for o in r["setting"] if o not in shared) or "(all shared)"
    columns = ["job", "setting"] + sorted({k for r in rows for k in r} - {"job", "setting"})
    return columns, rows


HEADLINE = ["davis/J&F-Mean", "jhmdb/pck@0.1", "jhmdb/pck@0.2", "badja/pck@0.1", "badja/pck@0.2"]


def write_plot(sweep_dir: Path, columns: list[str], rows: list[dict]) -> Path | None:
    """sweep_plot.png: the headline figures the jobs report, in percent, one bar per job's setting."""
    from vidcolor.viz.plots import plot_table

    used = [c for c in HEADLINE if c in columns]
    if not used:
        return None
    values = [[100 * r[c] if isinstance(r.get(c), (int, float)) else float("nan") for c in used] for r in rows]
    plot_table([str(r["setting"]) for r in rows], used, values, sweep_dir / "sweep_plot.png", title=sweep_dir.name)
    return sweep_dir / "sweep_plot.png"


def write_table(sweep_dir: Path) -> Path | None:
    columns, rows = collect(sweep_dir)
    if not rows:
        return None
    fmt = lambda v: f"{v:.4f}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in columns) + " |" for r in rows]
    with atomic_path(sweep_dir / "sweep_table.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_path(sweep_dir / "sweep_table.csv") as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    print("\n".join(lines))
    write_plot(sweep_dir, columns, rows)
    return sweep_dir / "sweep_table.md"
