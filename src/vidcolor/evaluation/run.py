"""`vidcolor eval`'s body: one `vidcolor.api.Model` (a network or a baseline) on DAVIS / JHMDB / BADJA, scored.

    summary = evaluate(model, out, {"davis": {"root": ..., "sequences": [...]}, "jhmdb": {"root": ...}},
                       name="mine", header={"ckpt": ...})

Each task is one function taking the model and plain arguments (`davis`, `jhmdb`, `badja`, `failures`); each writes
``out/<task>/metrics.json`` with its pictures and returns its scores. `evaluate` runs the tasks it is given in their
order and writes ``out/summary.json``: the `header` (what the caller says about the run: method, checkpoint, ...),
the model's preset (``propagator``: its config as chosen, ``preset``: one line, ``adapt``: the adaptation's fields),
the DAVIS sequences scored and why (`davis_selection`), the simulated user's annotations (K > 1), and the headline
numbers of every task (``tasks``: what sweeps and the results table read).
"""

# Function-local imports: each task's evaluator (torch, the datasets' readers) loads when that task runs.

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vidcolor.errors import InputError
from vidcolor.io.atomic import write_strict_json

if TYPE_CHECKING:
    from vidcolor.api import Model
    from vidcolor.evaluation.davis import User

log = logging.getLogger(__name__)

HEADLINE = (
    "J&F-Mean",
    "J-Mean",
    "F-Mean",
    "J&F-Mean-unannotated",
    "J-Mean-unannotated",
    "F-Mean-unannotated",
    "pck@0.1",
    "pck@0.2",
    "pck@0.3",
    "pck@0.4",
    "pck@0.5",
    "odds_ratio",
    "seconds_per_video",
    "adapt_seconds_per_video",
)


def headline(scores: Mapping[str, Any]) -> dict:
    """The numbers of a task's scores that summary.json keeps (`HEADLINE`)."""
    return {k: scores[k] for k in HEADLINE if k in scores}


def davis_selection(root, split: str = "val", sequences: Sequence[str] | None = None) -> dict:
    """The DAVIS sequences to score and why (summary.json's ``davis_sequences``): `sequences` if given, else the
    list of ImageSets/2017/<split>.txt (so that the split counts), else (a root without ImageSets/) every sequence
    folder, with a warning line."""
    from vidcolor.io.davis import DavisRoot

    if sequences:
        return {"names": list(sequences), "why": "davis.sequences"}
    names, fallback = DavisRoot(root).select(split)
    if fallback:
        log.warning("%s", fallback)
        return {"names": names, "why": f"no ImageSets/2017/{split}.txt: every sequence folder"}
    return {"names": names, "why": f"ImageSets/2017/{split}.txt"}


def davis_user(method: str, annotations: int = 1, choice: str = "suggest", frames=None) -> User:
    """The simulated user (`vidcolor.evaluation.davis.User`: K annotated frames per sequence, how they are chosen,
    or a file of given frames), checked before any work: `method`'s tracker must have the confidence its choice
    reads."""
    from vidcolor.evaluation.davis import User

    user = User.from_file(annotations, choice, frames)
    if (
        user.annotations > 1
        and user.choice in ("suggest", "least_confident")
        and user.frames is None
        and method != "pointer"
    ):
        raise InputError(
            f"davis.annotation_choice={user.choice} needs the pointer's confidence, "
            f"method={method} has none; give it the pointer run's frames: "
            "davis.annotation_frames=<run>/davis/annotated_frames.json"
        )
    return user


def davis(
    model: Model,
    out,
    root,
    sequences: Sequence[str],
    *,
    db_info=None,
    overlays: bool = True,
    user: User | None = None,
    name: str = "vidcolor",
    progress: bool = False,
) -> dict:
    """J&F of `model`'s masks on the DAVIS `sequences` (`vidcolor.evaluation.davis.evaluate_tracker`: the official
    statistics; `user` gives K annotated frames per sequence), written under `out`."""
    from vidcolor.evaluation.davis import User, evaluate_tracker

    tracker = model.segment_tracker(adapt_progress=bool(progress))
    return evaluate_tracker(
        tracker,
        root,
        list(sequences),
        Path(out),
        method=name,
        db_info=db_info,
        overlays=overlays,
        progress=progress,
        user=user or User(),
    )


def jhmdb(
    model: Model,
    out,
    root,
    *,
    videos=None,
    split=None,
    protocol: str = "paper",
    keypoints: Mapping[str, Any] | None = None,
) -> dict:
    """PCK of `model`'s keypoint tracks on JHMDB (`vidcolor.evaluation.keypoints.evaluate_jhmdb`, its protocol),
    written under `out`; keypoints: conf/keypoints/default.yaml's fields."""
    from vidcolor.evaluation.keypoints import evaluate_jhmdb

    tracker = model.keypoint_tracker(keypoints=dict(keypoints or {}))
    return evaluate_jhmdb(tracker, root, videos=videos, split=split, protocol=protocol, out_dir=Path(out))


def badja(model: Model, out, root, davis_root, *, sequences=None, keypoints: Mapping[str, Any] | None = None) -> dict:
    """PCK of `model`'s keypoint tracks on BADJA (`vidcolor.evaluation.keypoints.evaluate_badja`), written under
    `out`."""
    from vidcolor.evaluation.keypoints import evaluate_badja

    tracker = model.keypoint_tracker(keypoints=dict(keypoints or {}))
    return evaluate_badja(tracker, root, davis_root, sequences=sequences, out_dir=Path(out))


def failures(
    model: Model,
    out,
    root,
    sequences: Sequence[str],
    *,
    num_colors: int = 16,
    seed: int = 0,
    j_threshold: float = 0.5,
    color_threshold=None,
    max_frames=None,
    progress: bool = False,
) -> dict:
    """Tracking vs colorization failures on the DAVIS `sequences` (`vidcolor.evaluation.failures`): the net
    colorizes with its bins (a model without them: `num_colors` bins of the first frames, seeded by `seed`)."""
    from vidcolor.evaluation import failures as failure_eval

    if model.method != "pointer":
        raise InputError(f"task failures colorizes with the net: it needs method=pointer, not {model.method}")
    centroids = model.centroids
    if centroids is None:  # random weights: bins of the first frames, as `colorize` does
        centroids = failure_eval.first_frame_centroids(root, list(sequences), k=int(num_colors), seed=int(seed))
    return failure_eval.evaluate_failures(
        model.embedder,
        centroids,
        model.propagator,
        root,
        list(sequences),
        Path(out),
        j_threshold=float(j_threshold),
        color_threshold=color_threshold,
        max_frames=max_frames,
        progress=progress,
    )


RUNNERS: dict[str, Callable[..., dict]] = {"davis": davis, "jhmdb": jhmdb, "badja": badja, "failures": failures}
TASKS = tuple(RUNNERS)
RUN_OPTIONS = {"davis": ("name", "progress"), "failures": ("progress",)}  # which of evaluate's options a task takes


def check_tasks(names) -> list[str]:
    """`names` as a list if each is one of `TASKS`, else one InputError naming the first unknown one."""
    unknown = [t for t in names if t not in RUNNERS]
    if unknown:
        raise InputError(f"unknown task {unknown[0]!r}; choose from {', '.join(TASKS)}")
    return list(names)


def evaluate(
    model: Model,
    out,
    tasks: Mapping[str, Mapping[str, Any]],
    *,
    name: str = "vidcolor",
    progress: bool = False,
    header: Mapping[str, Any] | None = None,
    davis_sequences: Mapping[str, Any] | None = None,
) -> dict:
    """Run `tasks` (``{task: its keyword arguments}``, in order; tasks: `TASKS`) on `model` into ``out/<task>/``
    and write ``out/summary.json`` (module docstring; a baseline's ``propagator`` / ``preset`` / ``adapt``: None
    unless `header` gives them); returns the summary. davis_sequences: the
    `davis_selection` the davis / failures tasks score (recorded in the summary); a task's ``user`` (davis) is
    recorded as its annotations when it gives K > 1."""
    check_tasks(tasks)
    out = Path(out)
    summary: dict[str, Any] = dict(header or {})  # the caller's keys first, then the model's (the order of old runs)
    pointer = model.method == "pointer"
    summary["propagator"] = model.preset.config if pointer else summary.get("propagator")
    summary["preset"] = model.preset.describe() if pointer else summary.get("preset")
    summary["adapt"] = dataclasses.asdict(model.adaptation) if pointer else summary.get("adapt")
    summary["tasks"] = {}
    if davis_sequences is not None:
        summary["davis_sequences"] = dict(davis_sequences)
    user = tasks.get("davis", {}).get("user")
    if user is not None and user.annotations > 1:
        summary["annotations"] = {"count": user.annotations, "choice": user.choice, "frames": user.source}
    options = {"name": name, "progress": progress}
    for task, arguments in tasks.items():
        extra = {k: options[k] for k in RUN_OPTIONS.get(task, ())}
        scores = RUNNERS[task](model, out / task, **{**extra, **arguments})
        summary["tasks"][task] = headline(scores)
        log.info("%s %s: %s", name, task, ", ".join(f"{k} {v:.4f}" for k, v in headline(scores).items()))
    write_strict_json(out / "summary.json", summary)
    return summary
