"""`vidcolor eval`: one method (a checkpoint, random weights, or a baseline) on DAVIS / JHMDB / BADJA.

Writes, under the Hydra run dir: ``<task>/metrics.json`` with its pictures (task ``failures``, tracking vs
colorization failures on the DAVIS sequences: ``failures/failures.json`` and ``failures.png``), and
``summary.json`` with the headline numbers of every task (what sweeps and the results table read) and, for the
DAVIS tasks, ``davis_sequences``: the sequences scored and why (a root without ``ImageSets/`` scores every sequence
folder, with a warning line). The body is the library's (`vidcolor.evaluation.run.evaluate`); this module parses.
"""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

import logging

from omegaconf import DictConfig, OmegaConf

from vidcolor.api import Model
from vidcolor.cli import hydra_command
from vidcolor.evaluation import run as evaluation

log = logging.getLogger(__name__)


def davis_selection(cfg: DictConfig) -> dict:
    """The DAVIS sequences `cfg` scores and why (`vidcolor.evaluation.run.davis_selection`)."""
    return evaluation.davis_selection(cfg.davis.root, cfg.davis.split, cfg.davis.sequences)


def davis_sequences(cfg: DictConfig) -> list[str]:
    """The names of `davis_selection`."""
    return davis_selection(cfg)["names"]


def run(cfg: DictConfig) -> dict:
    """Parse `cfg` into the library's call: `vidcolor.evaluation.run.evaluate` on the API's model (the model's
    stored preset unless the command line says), or the baseline of method=."""
    from vidcolor import embedders

    pointer = cfg.method == "pointer"
    header = {
        "method": cfg.method,
        "name": cfg.name,
        "ckpt": cfg.ckpt,
        "random_weights": cfg.random_weights,
        "embedder": embedders.describe_config(cfg) if pointer else None,
        **({} if pointer else {"propagator": OmegaConf.to_container(cfg.propagator)}),
    }
    wanted = evaluation.check_tasks(cfg.tasks)  # before any work
    selection = davis_selection(cfg) if {"davis", "failures"} & set(wanted) else None
    names = selection["names"] if selection else []
    keypoints = OmegaConf.to_container(cfg.keypoints)
    d, f = cfg.davis, cfg.failures
    arguments = {
        "davis": lambda: dict(
            root=d.root,
            sequences=names,
            db_info=d.db_info,
            overlays=d.overlays,
            user=evaluation.davis_user(
                cfg.method, d.get("annotations", 1), d.get("annotation_choice", "suggest"), d.get("annotation_frames")
            ),
        ),
        "jhmdb": lambda: dict(
            root=cfg.jhmdb.root,
            videos=cfg.jhmdb.videos,
            split=cfg.jhmdb.get("split"),
            protocol=cfg.jhmdb.protocol,
            keypoints=keypoints,
        ),
        "badja": lambda: dict(
            root=cfg.badja.root, davis_root=cfg.badja.davis_root, sequences=cfg.badja.sequences, keypoints=keypoints
        ),
        "failures": lambda: dict(
            root=d.root,
            sequences=names,
            num_colors=int(f.num_colors),
            seed=int(cfg.random_seed),
            j_threshold=float(f.j_threshold),
            color_threshold=f.color_threshold,
            max_frames=f.max_frames,
        ),
    }
    tasks = {task: arguments[task]() for task in wanted}  # the simulated user checked before any work
    model = Model.from_config(cfg)
    return evaluation.evaluate(
        model,
        cfg.paths.output_dir,
        tasks,
        name=cfg.name,
        progress=bool(cfg.progress),
        header=header,
        davis_sequences=selection,
    )


main = hydra_command(run, "eval")


if __name__ == "__main__":
    main()
