"""`vidcolor prepare-videos src=... out=...`: re-encode a Kinetics-style tree for training (conf/prepare_videos.yaml;
the work is `vidcolor.data.prepare.prepare_tree`)."""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

from omegaconf import DictConfig

from vidcolor.cli import hydra_command


def run(cfg: DictConfig) -> None:
    from vidcolor import options
    from vidcolor.data.prepare import PrepareSettings, prepare_tree

    # the values as given: PrepareSettings checks each (one line naming it) before any work
    settings = PrepareSettings(
        short_side=cfg.short_side,
        fps=cfg.fps,
        gop=cfg.gop,
        crf=cfg.crf,
        preset=cfg.preset,
        tune=cfg.tune,
        folder_fps=cfg.folder_fps,
    )
    workers = options.integer("workers", cfg.workers, minimum=1, none=True)
    report = prepare_tree(cfg.src, cfg.out, settings, workers=workers, progress=bool(cfg.progress))
    print(f"prepare-videos: {report.summary()} -> {cfg.out}")
    for src, reason in report.failed:
        print(f"  failed: {src}: {reason}")


main = hydra_command(run, "prepare_videos")


if __name__ == "__main__":
    main()
