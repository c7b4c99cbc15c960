"""`vidcolor eval`: one method (a checkpoint, random weights, or a baseline) on DAVIS / JHMDB / BADJA.

Writes, under the Hydra run dir: ``<task>/metrics.json`` with its pictures (task ``failures``, tracking vs
colorization failures on the DAVIS sequences: ``failures/failures.json`` and ``failures.png``), and
``summary.json`` with the headline numbers of every task (what sweeps and the results table read) and, for the
DAVIS tasks, ``davis_sequences``: the sequences scored and why (a root without ``ImageSets/`` scores every sequence
folder, with a warning line).
"""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from vidcolor.cli import hydra_command
from vidcolor.errors import InputError

log = logging.getLogger(__name__)

HEADLINE = ("J&F-Mean", "J-Mean", "F-Mean", "J&F-Mean-unannotated", "J-Mean-unannotated", "F-Mean-unannotated",
            "pck@0.1", "pck@0.2", "pck@0.3", "pck@0.4", "pck@0.5", "odds_ratio",
            "seconds_per_video", "adapt_seconds_per_video")


def headline(scores: dict) -> dict:
    return {k: scores[k] for k in HEADLINE if k in scores}


def davis_selection(cfg: DictConfig) -> dict:
    """The DAVIS sequences to score and why (summary.json's ``davis_sequences``): davis.sequences if given, else
    the list of ImageSets/2017/<davis.split>.txt (so that davis.split counts), else (a root without ImageSets/)
    every sequence folder, with a warning line."""
    from vidcolor.io.davis import DavisRoot

    if cfg.davis.sequences:
        return {"names": list(cfg.davis.sequences), "why": "davis.sequences"}
    names, fallback = DavisRoot(cfg.davis.root).select(cfg.davis.split)
    if fallback:
        log.warning("%s", fallback)
        return {"names": names, "why": f"no ImageSets/2017/{cfg.davis.split}.txt: every sequence folder"}
    return {"names": names, "why": f"ImageSets/2017/{cfg.davis.split}.txt"}


def davis_sequences(cfg: DictConfig) -> list[str]:
    """The names of `davis_selection`."""
    return davis_selection(cfg)["names"]


def davis_user(cfg: DictConfig):
    """The simulated user of `vidcolor.evaluation.davis.User` from davis.annotations, davis.annotation_choice and
    davis.annotation_frames, checked before any work."""
    from vidcolor.evaluation.davis import User

    user = User.from_file(cfg.davis.get("annotations", 1), cfg.davis.get("annotation_choice", "suggest"),
                          cfg.davis.get("annotation_frames"))
    if (user.annotations > 1 and user.choice in ("suggest", "least_confident") and user.frames is None
            and cfg.method != "pointer"):
        raise InputError(f"davis.annotation_choice={user.choice} needs the pointer's confidence, "
                         f"method={cfg.method} has none; give it the pointer run's frames: "
                         "davis.annotation_frames=<run>/davis/annotated_frames.json")
    return user


def run(cfg: DictConfig) -> dict:
    from vidcolor import embedders
    from vidcolor.api import Model
    from vidcolor.io.atomic import write_strict_json

    out = Path(cfg.paths.output_dir)
    # the API's model (the model's stored preset unless the command line says), or the baseline of method=
    model = Model.from_config(cfg)
    pointer, preset = model.method == "pointer", model.preset
    summary = {"method": cfg.method, "name": cfg.name, "ckpt": cfg.ckpt, "random_weights": cfg.random_weights,
               "embedder": embedders.describe_config(cfg) if pointer else None,
               "propagator": preset.config if pointer else OmegaConf.to_container(cfg.propagator),
               "preset": preset.describe() if pointer else None,
               "adapt": dataclasses.asdict(model.adaptation) if pointer else None, "tasks": {}}
    if {"davis", "failures"} & set(cfg.tasks):  # which sequences are scored, and why, in the summary
        summary["davis_sequences"] = davis_selection(cfg)
    user = davis_user(cfg) if "davis" in cfg.tasks else None
    if user is not None and user.annotations > 1:
        summary["annotations"] = {"count": user.annotations, "choice": user.choice,
                                  "frames": cfg.davis.get("annotation_frames")}
    for task in cfg.tasks:
        if task == "davis":
            from vidcolor.evaluation.davis import evaluate_tracker

            tracker = model.segment_tracker(adapt_progress=bool(cfg.progress))
            scores = evaluate_tracker(tracker, cfg.davis.root, summary["davis_sequences"]["names"], out / "davis",
                                      method=cfg.name, db_info=cfg.davis.db_info, overlays=cfg.davis.overlays,
                                      progress=cfg.progress, user=user)
        elif task in ("jhmdb", "badja"):
            from vidcolor.evaluation import keypoints as kp_eval

            tracker = model.keypoint_tracker(keypoints=OmegaConf.to_container(cfg.keypoints))
            if task == "jhmdb":
                scores = kp_eval.evaluate_jhmdb(tracker, cfg.jhmdb.root, videos=cfg.jhmdb.videos,
                                                split=cfg.jhmdb.get("split"), protocol=cfg.jhmdb.protocol,
                                                out_dir=out / "jhmdb")
            else:
                scores = kp_eval.evaluate_badja(tracker, cfg.badja.root, cfg.badja.davis_root,
                                                sequences=cfg.badja.sequences, out_dir=out / "badja")
        elif task == "failures":
            from vidcolor.evaluation import failures

            if not pointer:
                raise InputError(f"task failures colorizes with the net: it needs method=pointer, not {cfg.method}")
            centroids = model.centroids
            if centroids is None:                     # ckpt=random: bins of the first frames, as `colorize` does
                centroids = failures.first_frame_centroids(cfg.davis.root, summary["davis_sequences"]["names"],
                                                           k=int(cfg.failures.num_colors), seed=int(cfg.random_seed))
            scores = failures.evaluate_failures(model.embedder, centroids, model.propagator, cfg.davis.root,
                                                summary["davis_sequences"]["names"],
                                                out / "failures", j_threshold=float(cfg.failures.j_threshold),
                                                color_threshold=cfg.failures.color_threshold,
                                                max_frames=cfg.failures.max_frames, progress=cfg.progress)
        else:
            raise InputError(f"unknown task {task!r}; choose from davis, jhmdb, badja, failures")
        summary["tasks"][task] = headline(scores)
        log.info("%s %s: %s", cfg.name, task, ", ".join(f"{k} {v:.4f}" for k, v in headline(scores).items()))
    write_strict_json(out / "summary.json", summary)
    return summary


main = hydra_command(run, "eval")


if __name__ == "__main__":
    main()
