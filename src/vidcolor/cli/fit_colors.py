"""`vidcolor fit-colors`: k-means color bins (paper Sec. 3.4: 16 clusters of Lab ab over the training videos).

The fitting lives in `vidcolor.data.bins`; this entry point (conf/fit_colors.yaml) calls it and also writes a
picture of the palette (`vidcolor.viz.palette`) beside the .npy.
"""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

import numpy as np
from omegaconf import DictConfig

from vidcolor.cli import hydra_command
from vidcolor.data.bins import fit_and_save_colors


def run(cfg: DictConfig) -> None:
    from vidcolor.io.images import write_rgb
    from vidcolor.viz.palette import palette_image

    out = fit_and_save_colors(
        cfg.root,
        cfg.out,
        k=int(cfg.k),
        split=str(cfg.split),
        clips=int(cfg.clips),
        pixels_per_clip=int(cfg.pixels_per_clip),
        seed=int(cfg.seed),
        num_frames=int(cfg.num_frames),
        fps=float(cfg.fps),
        size=int(cfg.size),
        stride=int(cfg.stride),
        folder_fps=float(cfg.folder_fps),
        cache_dir=cfg.cache_dir,
    )
    picture = out.with_suffix(".png")
    write_rgb(picture, palette_image(np.load(out)))
    print(f"wrote {out} ({int(cfg.k)} color bins) and {picture}")


main = hydra_command(run, "fit_colors")


if __name__ == "__main__":
    main()
