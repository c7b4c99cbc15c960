"""DAVIS-2017 semi-supervised evaluation: score a results folder, run a SegmentTracker over a root, or both.

Reads with io.davis, scores with metrics.davis (the official protocol), draws with viz. A SegmentTracker is any
callable `(frames uint8 T H W 3, first_mask int H W) -> uint8 T H W` of object ids; it gets the full first-frame id
mask (all objects at once).

A simulated user (`User`, `eval davis.annotations=K davis.annotation_choice=...`, as XMem++ measures J&F against
the number of annotated frames): each sequence gets the ground truth of K frames, frame 0 always first, chosen in K
rounds (round r tracks with r annotations and, for `suggest` and `worst`, picks the next frame from that round's
masks): `uniform` (round(i T / r), i < r), `suggest` (the tracker's own confidence, `tasks.annotations.
suggest_frames`), `least_confident` (the frame of lowest confidence, the plain rule `suggest` was chosen over on
davis-tune), `worst` (the oracle: the scored frame of lowest mean J so far), or the frames of an earlier run
(`frames`, e.g. the pointer's for the baselines: the same frames for every method). The last round's masks are the
results. Scores count every scored frame (1 .. T-2) with the annotated ones included, as XMem++ does: "J&F-Mean"
(the headline; with K = 1 today's protocol exactly); "J&F-Mean-unannotated" leaves the annotated frames out.
"""

# Function-local imports: matplotlib and the drawing code only when pictures are written.

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.atomic import write_strict_json
from vidcolor.io.davis import DavisRoot, read_attributes, read_results, write_results
from vidcolor.io.paths import input_path
from vidcolor.metrics.davis import sequence_jf, summarize
from vidcolor.tasks.annotations import suggest_frames, uniform_frames
from vidcolor.tasks.videos import progress_bar

CHOICES = ("suggest", "uniform", "worst", "least_confident")
UNANNOTATED = "-unannotated"  # suffix of the scores without the annotated frames


@dataclass(frozen=True)
class User:
    """The simulated user of the module docstring: `annotations` frames per sequence (1: the first frame only,
    today's protocol), chosen by `choice`, or the given `frames` ``{seq: [0, t1, t2, ...]}`` (in the order chosen;
    round r takes the first r)."""

    annotations: int = 1
    choice: str = "suggest"
    frames: dict | None = None
    source: str | None = None  # the annotated_frames.json the frames were read from (`from_file`), else None

    def __post_init__(self):
        if int(self.annotations) < 1:
            raise InputError(f"davis.annotations={self.annotations}: give the number of annotated frames, >= 1")
        if self.choice not in CHOICES:
            raise InputError(f"davis.annotation_choice={self.choice!r}: choose one of {', '.join(CHOICES)}")

    @classmethod
    def from_file(cls, annotations: int, choice: str, path) -> User:
        """A user with the frames of an earlier run's ``davis/annotated_frames.json`` (None: none given)."""
        if path is None:
            return cls(int(annotations), str(choice))
        path = Path(path)
        try:
            frames = json.loads(path.read_text())["frames"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise InputError(f"{path}: not an annotated_frames.json of vidcolor eval ({type(err).__name__})") from None
        return cls(int(annotations), str(choice), {str(k): [int(t) for t in v] for k, v in frames.items()}, str(path))

    def next_frame(
        self, seq: str, chosen: list[int], masks: np.ndarray, gt: np.ndarray, void: np.ndarray, confidence: list[float]
    ) -> list[int]:
        """The annotated frames of the next round, given this round's (`chosen`), masks and confidence."""
        T, r = len(gt), len(chosen) + 1
        if self.frames is not None:
            given = self.frames.get(seq)
            if given is None or len(given) < r:
                raise InputError(
                    f"davis.annotation_frames: {seq} has {0 if given is None else len(given)} frames "
                    f"listed, round {r} needs {r}"
                )
            return list(given[:r])
        if self.choice == "uniform":
            return uniform_frames(T, r)
        scored = np.full(T, np.nan)  # T, NaN: not a candidate
        if self.choice == "worst":
            j, _ = sequence_jf(gt, masks, void=void)  # N T-2
            scored[1:-1] = j.mean(0)
            scored[chosen] = np.nan
            if np.all(np.isnan(scored)):
                return chosen
            return chosen + [int(np.nanargmin(scored))]
        if not confidence:
            raise InputError(
                f"davis.annotation_choice={self.choice} needs the tracker's confidence "
                "(method=pointer); give a baseline the pointer's frames: "
                "davis.annotation_frames=<run>/davis/annotated_frames.json"
            )
        scored[1:-1] = np.asarray(confidence, np.float64)[1:-1]  # the scored frames only
        if self.choice == "least_confident":
            scored[chosen] = np.nan
            return chosen if np.all(np.isnan(scored)) else chosen + [int(np.nanargmin(scored))]
        return chosen + suggest_frames(scored, 1, chosen)


SegmentTracker = Callable[[np.ndarray, np.ndarray], np.ndarray]


def as_davis_root(root) -> DavisRoot:
    return root if isinstance(root, DavisRoot) else DavisRoot(root)


def score_results(
    root,
    results_dir,
    sequences: Sequence[str] | None = None,
    progress: bool = False,
    annotated: dict[str, Sequence[int]] | None = None,
) -> dict:
    """Score `<results_dir>/<seq>/<frame>.png` (or, per sequence, `<results_dir>/<seq>/masks/<frame>.png`: what
    `vidcolor track video=<DAVIS root>` writes; `io.davis.sequence_results_dir`) against the root's ground truth,
    official semi-supervised protocol.

    Returns the golden JSON's keys ("J&F-Mean", "J-Mean", "J-Recall", "J-Decay", "F-*", "per_object",
    "seconds") plus "sequences" (scored names) and "per_frame": {"<seq>_<k>": {"J": [...], "F": [...]}} over frames
    1..T-2 (the frames the protocol scores) for plots. annotated (optional): {seq: frames given by a user}: the
    global figures also without them, keys with the suffix "-unannotated" (the headline counts them, as XMem++).
    """
    start = time.perf_counter()
    root = as_davis_root(root)
    if not input_path(results_dir).is_dir():
        raise InputError(f"{results_dir}: results folder not found")
    sequences = list(sequences) if sequences else root.sequences()
    per_object: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    unannotated: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for seq in progress_bar(sequences, progress, "score"):
        gt, void = root.read_annotations(seq)  # T H W ids, T H W void
        if len(gt) < 3:
            raise InputError(f"{root.masks_dir(seq)}: {len(gt)} frames; the protocol needs at least 3")
        if not gt[0].any():
            raise InputError(f"{root.masks_dir(seq)}: first-frame mask has no object")
        names = root.frame_names(seq)
        pred = np.zeros_like(gt)
        pred[1:-1] = read_results(results_dir, seq, names[1:-1], gt.shape[1:])  # the scored frames only
        j, f = sequence_jf(gt, pred, void=void)
        given = set((annotated or {}).get(seq, ()))
        keep = [i for i in range(j.shape[1]) if i + 1 not in given]  # frame i + 1
        for k in range(len(j)):
            per_object[f"{seq}_{k + 1}"] = (j[k], f[k])
            unannotated[f"{seq}_{k + 1}"] = (j[k][keep], f[k][keep])
    out = summarize(per_object)
    if annotated is not None:
        out.update({k + UNANNOTATED: v for k, v in summarize(unannotated).items() if k != "per_object"})
    out["per_frame"] = {name: {"J": j.tolist(), "F": f.tolist()} for name, (j, f) in per_object.items()}
    out["sequences"] = sequences
    out["seconds"] = time.perf_counter() - start
    return out


def run_tracker(
    tracker: SegmentTracker,
    root,
    sequences: Sequence[str] | None,
    results_dir,
    progress: bool = False,
    user: User = User(),
    rounds: dict | None = None,
) -> dict[str, dict[str, float]]:
    """Track every sequence from its first-frame mask (and, with a `user`, the ground truth of the frames it
    annotates) and write palette PNGs to `<results_dir>/<seq>/`.

    Returns {seq: {"seconds": wall seconds of the tracker (its last round), "adapt_seconds": of its adaptation
    step (a tracker that adapts: `last_adapted`), "adapt_steps", "annotated": the frames given, in the order
    chosen}}. rounds (optional) gets {seq: [per round: {"annotated": frames, "J": N T-2, "F": N T-2}]}."""
    root = as_davis_root(root)
    sequences = list(sequences) if sequences else root.sequences()
    timing = {}
    for seq in progress_bar(sequences, progress, "track"):
        frames = root.read_frames(seq)  # T H W 3
        first = root.read_first_mask(seq)  # H W
        gt = void = None
        if user.annotations > 1 or rounds is not None:
            gt, void = root.read_annotations(seq)  # T H W ids, T H W void
            gt = np.where(gt > first.max(), 0, gt)  # the objects of frame 0 (the protocol's)
        chosen, done, masks, confidence = [0], [], None, []
        for r in range(1, min(user.annotations, len(frames)) + 1):
            if r > 1:
                chosen = user.next_frame(seq, chosen, masks, gt, void, confidence)
            given = {t: (first if t == 0 else gt[t]) for t in chosen}
            confidence = []
            t0 = time.perf_counter()
            masks = np.asarray(_track(tracker, frames, given, confidence))
            seconds = time.perf_counter() - t0
            if masks.shape != frames.shape[:3]:
                raise ValueError(f"tracker returned {masks.shape} for {seq}, expected {frames.shape[:3]}")
            if rounds is not None:
                j, f = sequence_jf(gt, masks, void=void)
                done.append({"annotated": list(chosen), "J": j, "F": f})
        timing[seq] = {"seconds": seconds, "annotated": list(chosen)}
        adapted = getattr(tracker, "last_adapted", None)
        if adapted is not None:
            timing[seq].update(adapt_seconds=adapted.seconds, adapt_steps=adapted.steps)
        if rounds is not None:
            rounds[seq] = done
        write_results(results_dir, seq, root.frame_names(seq), masks.astype(np.uint8))
    return timing


def _track(tracker, frames: np.ndarray, given: dict[int, np.ndarray], confidence: list[float]) -> np.ndarray:
    """The tracker on one sequence with the annotated frames `given`: a tracker with a streaming form (the pointer,
    the baselines: their ``__call__`` is it) runs it and fills `confidence` (the pointer's); any other callable
    gets the first mask alone (today's SegmentTracker), else the mapping."""
    if hasattr(tracker, "stream"):
        return np.stack([m for _, m in tracker.stream(frames, given, num_frames=len(frames), confidence=confidence)])
    return tracker(frames, given[0] if list(given) == [0] else given)


def summarize_rounds(rounds: dict) -> list[dict]:
    """Per round r (r annotated frames): the global figures over every sequence, annotated frames included and
    (suffix `UNANNOTATED`) left out."""
    out = []
    for r in range(max(len(v) for v in rounds.values())):
        per_object, unannotated = {}, {}
        for seq, done in rounds.items():
            step = done[min(r, len(done) - 1)]
            keep = [i for i in range(step["J"].shape[1]) if i + 1 not in step["annotated"]]
            for k in range(len(step["J"])):
                per_object[f"{seq}_{k + 1}"] = (step["J"][k], step["F"][k])
                unannotated[f"{seq}_{k + 1}"] = (step["J"][k][keep], step["F"][k][keep])
        row = {"annotations": r + 1}
        row.update({k: v for k, v in summarize(per_object).items() if k != "per_object"})
        row.update({k + UNANNOTATED: v for k, v in summarize(unannotated).items() if k != "per_object"})
        out.append(row)
    return out


def evaluate_tracker(
    tracker: SegmentTracker,
    root,
    sequences: Sequence[str] | None,
    out_dir,
    method: str = "tracker",
    db_info: str | os.PathLike | None = None,
    overlays: bool = True,
    progress: bool = False,
    user: User = User(),
) -> dict:
    """Run `tracker`, score it, and write into `out_dir`: results/ (PNGs), metrics.json, j_over_time.png,
    j_per_attribute.png (when a db_info_davis2016.yml is found: `db_info`, or `<root>/db_info_davis2016.yml`),
    overlays/<seq>.png strips (first, middle, last frames). Returns the score dict (with "timing", `run_tracker`'s
    seconds per sequence; "seconds_per_video" their mean, and "adapt_seconds_per_video" of the adaptation).
    With a `user` annotating more than frame 0: also "-unannotated" scores, "rounds" (the figures after each
    round, `summarize_rounds`), "annotated_frames" {seq: frames}, and annotated_frames.json (which
    `davis.annotation_frames=` reads: the same frames for another method) and jf_per_round.png."""
    from vidcolor.viz.overlay import write_strip
    from vidcolor.viz.plots import plot_over_time, plot_per_attribute

    root = as_davis_root(root)
    out_dir = Path(out_dir)
    sequences = list(sequences) if sequences else root.sequences()
    results_dir = out_dir / "results"
    rounds: dict | None = {} if user.annotations > 1 else None
    timing = run_tracker(tracker, root, sequences, results_dir, progress, user, rounds)
    annotated = {seq: t.pop("annotated") for seq, t in timing.items()}
    scores = score_results(root, results_dir, sequences, progress, annotated if rounds is not None else None)
    scores["method"] = method
    if rounds is not None:
        from vidcolor.viz.plots import plot_rounds

        scores["annotation_choice"] = "frames given" if user.frames is not None else user.choice
        scores["rounds"] = summarize_rounds(rounds)
        scores["annotated_frames"] = annotated
        write_strict_json(
            out_dir / "annotated_frames.json", {"choice": scores["annotation_choice"], "frames": annotated}
        )
        plot_rounds({method: scores["rounds"]}, out_dir / "jf_per_round.png")
    scores["timing"] = timing
    scores["seconds_per_video"] = float(np.mean([t["seconds"] for t in timing.values()])) if timing else 0.0
    if any("adapt_seconds" in t for t in timing.values()):
        scores["adapt_seconds_per_video"] = float(np.mean([t.get("adapt_seconds", 0.0) for t in timing.values()]))
    write_strict_json(out_dir / "metrics.json", scores)
    plot_over_time({method: scores}, out_dir / "j_over_time.png")
    db_info = Path(db_info) if db_info else root.root / "db_info_davis2016.yml"
    if db_info.is_file():
        plot_per_attribute({method: scores}, read_attributes(db_info), out_dir / "j_per_attribute.png")
    if overlays:
        for seq in sequences:
            frames = root.read_frames(seq)
            pred = read_results(results_dir, seq, root.frame_names(seq), frames.shape[1:3])
            write_strip(out_dir / "overlays" / f"{seq}.png", frames, pred)
    return scores
