"""Keypoint evaluation: run a KeypointTracker over JHMDB or BADJA and score PCK (metrics/pck.py).

A KeypointTracker is any callable `(frames uint8 T H W 3, keypoints0 float J 2 (x, y), visible0 bool J) ->
float T J 2` (x, y px, NaN = not predicted). It is given the first frame's ground truth only.

- JHMDB: every video from its frame 0, at its own 320x240 size (CRW resizes to 320x320; we do not); PCK under
`protocol` ("crw" by default, or "bbox"), first frame skipped,
  pooled per joint over all videos, mean over the 15 joints.
- BADJA: each sequence from its first annotated frame to its last one (io/badja.py); PCK on the other annotated
  frames with BADJA's reference size sqrt(mask area) ("badja"), alpha 0.2 by default (0.1..0.5 also reported);
  joints invisible in the first annotated frame cannot be tracked and, when visible later, count as misses.

With `out_dir`: metrics.json and skeletons/<video>.png strips (GT green, prediction red), all written atomically.
"""

# Function-local imports: the skeleton drawing only when pictures are written.

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.evaluation.davis import as_davis_root
from vidcolor.io import badja, jhmdb
from vidcolor.io.atomic import write_strict_json
from vidcolor.metrics.pck import DEFAULT_ALPHAS, PCK, pck
from vidcolor.tasks.videos import progress_bar

KeypointTracker = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
BADJA_ALPHAS = (0.1, 0.2, 0.3, 0.4, 0.5)


def _run(tracker: KeypointTracker, frames: np.ndarray, kp0: np.ndarray, vis0: np.ndarray, name: str) -> np.ndarray:
    pred = np.asarray(tracker(frames, kp0, vis0), dtype=np.float64)
    if pred.shape != (len(frames), len(kp0), 2):
        raise ValueError(f"tracker returned {pred.shape} for {name}, expected {(len(frames), len(kp0), 2)}")
    return pred


def _summary(metric: PCK, per_video: dict, names: list[str], seconds: float, joint_names=None) -> dict:
    per_joint = metric.per_joint().numpy()  # A J
    out = {
        "protocol": metric.protocol,
        **{k: float(v) for k, v in metric.compute().items()},
        "average": metric.average,
        "skip_first": metric.skip_first,
        "num_videos": len(names),
    }
    labels = joint_names or [str(j) for j in range(per_joint.shape[1])]
    out["per_joint"] = {
        f"pck@{a:g}": {
            labels[j]: float(per_joint[i, j]) for j in range(per_joint.shape[1]) if np.isfinite(per_joint[i, j])
        }
        for i, a in enumerate(metric.alphas)
    }
    out["per_video"] = per_video
    out["videos"] = names
    out["seconds"] = seconds
    return out


def evaluate_jhmdb(
    tracker: KeypointTracker,
    root,
    videos: Sequence[str] | None = None,
    protocol: str = "crw",
    out_dir=None,
    split: int | None = None,
    alphas: Sequence[float] = DEFAULT_ALPHAS,
    progress: bool = False,
) -> dict:
    """PCK of `tracker` on JHMDB videos ("<class>/<video>" or names; default: all, or the test list of `split`)."""
    start = time.perf_counter()
    refs = [jhmdb.resolve(root, v) for v in videos] if videos else jhmdb.list_videos(root, split, "test")
    if not refs:
        raise InputError(f"{root}: no JHMDB videos to evaluate (check the root, the split or the video names)")
    metric = PCK(num_joints=jhmdb.NUM_JOINTS, protocol=protocol, alphas=alphas)
    per_video = {}
    for ref in progress_bar(refs, progress, "jhmdb"):
        s = jhmdb.read_sample(root, ref)
        pred = _run(tracker, s.frames, s.keypoints[0], s.visible[0], ref.key)
        metric.update(pred, s.keypoints, s.visible)
        per_video[ref.key] = pck(pred, s.keypoints, s.visible, protocol, alphas)
        if out_dir is not None:
            _strip(
                Path(out_dir) / "skeletons" / f"{ref.key.replace('/', '__')}.png",
                s.frames,
                pred,
                s.keypoints,
                s.visible,
                jhmdb.SKELETON_EDGES,
            )
    out = _summary(metric, per_video, [r.key for r in refs], time.perf_counter() - start, list(jhmdb.JOINT_NAMES))
    out["dataset"] = "jhmdb"
    if out_dir is not None:
        write_strict_json(Path(out_dir) / "metrics.json", out)
    return out


def evaluate_badja(
    tracker: KeypointTracker,
    badja_root,
    davis_root,
    sequences: Sequence[str] | None = None,
    out_dir=None,
    alphas: Sequence[float] = BADJA_ALPHAS,
    protocol: str = "badja",
    progress: bool = False,
) -> dict:
    """PCK of `tracker` on BADJA sequences (default: every annotated sequence whose DAVIS frames exist)."""
    start = time.perf_counter()
    if sequences:
        names = list(sequences)
    else:
        davis = as_davis_root(davis_root)
        names = [n for n in badja.list_sequences(badja_root) if davis.frames_dir(n).is_dir()]
    if not names:
        raise InputError(f"{badja_root}: no BADJA sequence with DAVIS frames under {davis_root}")
    metric = PCK(num_joints=badja.NUM_JOINT_SLOTS, protocol=protocol, alphas=alphas)
    per_video = {}
    for name in progress_bar(names, progress, "badja"):
        s = badja.read_sequence(badja_root, davis_root, name)
        pred = _run(tracker, s.frames, s.keypoints[0], s.visible[0], name)[s.annotated]  # A J 2
        area = s.mask_area if protocol == "badja" else None
        metric.update(pred, s.keypoints, s.visible, area)
        per_video[name] = pck(pred, s.keypoints, s.visible, protocol, alphas, mask_area=area)
        if out_dir is not None:
            _strip(Path(out_dir) / "skeletons" / f"{name}.png", s.frames[s.annotated], pred, s.keypoints, s.visible)
    out = _summary(metric, per_video, names, time.perf_counter() - start)
    out["dataset"] = "badja"
    if out_dir is not None:
        write_strict_json(Path(out_dir) / "metrics.json", out)
    return out


def _strip(path: Path, frames, pred, gt, visible, edges=()) -> None:
    from vidcolor.viz.skeleton import save_strip

    save_strip(path, frames, pred, gt, edges, visible, max_frames=5)
