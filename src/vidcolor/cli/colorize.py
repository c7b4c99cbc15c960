"""`vidcolor colorize video=PATH ckpt=PATH out=DIR [reference_frames=[0]] [decode=expected] [propagator=paper]`

Colorizes the video from the true colors of its reference frames (paper Sec. 4.2, Fig. 4) and writes
  out/colorized.mp4     the colorized video (each frame's own L, propagated ab)
  out/strip.png         a few frames: gray input | colorized | ground truth (when the video is in color)
  out/color_error.json  per-frame mean ab error against the true colors (when the video is in color), settings;
                        color_error_mean over the non-reference frames (null when every frame is a reference)
`ckpt=random` uses a random-weights net and k-means color bins fitted on the reference frames (smoke runs); so
does any embedder without color bins (an export, `embedder=module`), which must be fed gray frames.
"""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

from omegaconf import DictConfig

from vidcolor.api import Model
from vidcolor.cli import hydra_command


def run(cfg: DictConfig) -> dict:
    """Colorize `cfg.video` into `cfg.out` (`vidcolor.outputs`); returns the report of color_error.json."""
    import torch

    from vidcolor import outputs
    from vidcolor.embedders import describe_config

    opened = outputs.open_colorize(
        cfg.video,
        cfg.out,
        cfg.reference_frames,
        max_frames=cfg.max_frames,
        max_side=cfg.max_side,
        folder_fps=cfg.folder_fps,
    )
    torch.manual_seed(int(cfg.random_seed))  # ckpt=random: the net's weights
    model = Model.from_config(cfg)  # the model's stored preset unless the command line says
    return outputs.colorize_to(
        model,
        opened,
        cfg.out,
        decode=cfg.decode,
        num_colors=int(cfg.num_colors),
        seed=int(cfg.random_seed),
        strip_columns=int(cfg.strip_columns),
        progress=bool(cfg.progress),
        about={"ckpt": str(cfg.ckpt), "embedder": describe_config(cfg)},
    )


main = hydra_command(run, "colorize")


if __name__ == "__main__":
    main()
