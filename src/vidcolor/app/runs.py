"""Evaluation runs as the app's second tab shows them: `vidcolor eval` folders and multirun sweeps.

A run is a folder with the ``summary.json`` that `vidcolor eval` writes (its DAVIS task in ``davis/``: metrics.json,
j_over_time.png, j_per_attribute.png, overlays/<seq>.png); a sweep is a Hydra multirun folder (multirun.yaml) whose
job folders are runs (its
table: `evaluation.sweeps.collect`, what the sweep callback writes as sweep_table.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from vidcolor.app.files import inside, walk
from vidcolor.errors import InputError
from vidcolor.evaluation.sweeps import collect

SUMMARY = "summary.json"
SWEEP_MARK = "multirun.yaml"  # Hydra writes it into every sweep folder
MAX_DEPTH = 4


@dataclass(frozen=True)
class Found:
    label: str  # as listed: "<root name>/<relative path>" (+ " (sweep)")
    path: Path
    sweep: bool


def find_runs(roots) -> list[Found]:
    """Runs and sweeps under the configured run folders (newest name last), at most MAX_DEPTH levels down."""
    found = []
    for root, here, subfolders, files in walk(roots, MAX_DEPTH):
        label = f"{root.name}/{here.relative_to(root)}".rstrip("/.")
        if SUMMARY in files:
            found.append(Found(label, here, False))
            subfolders.clear()
        elif SWEEP_MARK in files and any((here / d / SUMMARY).is_file() for d in subfolders):
            found.append(Found(f"{label} (sweep)", here, True))  # its jobs are listed next, as runs
    return found


def pick(roots, label: str) -> Found:
    """The listed run called `label` (anything not listed is refused)."""
    for run in find_runs(roots):
        if run.label == label:
            inside(run.path, roots)
            return run
    raise InputError(f"{label}: not a run of the app's run folders; pick one from the list")


@dataclass
class RunView:
    headline: list[list]  # [task, figure, value]
    sequences: list[list]  # [sequence, objects, J, F, J&F]
    overlays: list[tuple[Path, str]] = field(default_factory=list)
    j_over_time: Path | None = None
    per_attribute: Path | None = None
    sweep: tuple[list[str], list[list]] | None = None  # (columns, rows)


def view_run(path) -> RunView:
    """What a run folder shows: its headline figures, the per-sequence table, overlays and plots."""
    path = Path(path)
    try:
        summary = json.loads((path / SUMMARY).read_text())
        headline = [[task, k, v] for task, figures in summary.get("tasks", {}).items() for k, v in figures.items()]
    except (OSError, ValueError, AttributeError) as err:
        raise InputError(f"{path / SUMMARY}: cannot read the run's summary ({err})") from err
    view = RunView(headline, [])
    davis = path / "davis"
    metrics = davis / "metrics.json"
    if metrics.is_file():
        try:
            per_object = json.loads(metrics.read_text()).get("per_object", {})
        except ValueError as err:
            raise InputError(f"{metrics}: not valid JSON ({err})") from err
        per_seq: dict[str, list[dict]] = {}
        for name, scores in per_object.items():
            per_seq.setdefault(name.rsplit("_", 1)[0], []).append(scores)
        for seq, objs in sorted(per_seq.items()):
            j = sum(o["J"] for o in objs) / len(objs)
            f = sum(o["F"] for o in objs) / len(objs)
            view.sequences.append([seq, len(objs), round(j, 4), round(f, 4), round((j + f) / 2, 4)])
    view.overlays = [(p, p.stem) for p in sorted((davis / "overlays").glob("*.png"))]
    view.j_over_time = davis / "j_over_time.png" if (davis / "j_over_time.png").is_file() else None
    view.per_attribute = davis / "j_per_attribute.png" if (davis / "j_per_attribute.png").is_file() else None
    return view


def view_sweep(path) -> RunView:
    """A sweep: its table (one row per job: the setting that varies, every headline figure)."""
    columns, rows = collect(Path(path))
    return RunView([], [], sweep=(columns, [[r.get(c, "") for c in columns] for r in rows]))
