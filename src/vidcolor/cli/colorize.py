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

import json
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from vidcolor.cli import hydra_command
from vidcolor.errors import InputError

# mean |ab| (Lab units) above which a video counts as "in color", so that its frames serve as ground truth
COLOR_VIDEO_MIN_AB = 2.0


def reference_frames(values, num_frames: int, video) -> list[int]:
    """The `reference_frames` setting as frame indices, checked: a non-empty list of integers in 0..num_frames-1,
    else one InputError showing the setting as given."""
    from omegaconf import ListConfig

    given = list(values) if isinstance(values, (list, tuple, ListConfig)) else [values]
    if not given or not all(isinstance(t, int) and not isinstance(t, bool) and 0 <= t < num_frames for t in given):
        raise InputError(f"{video}: reference_frames={given} must be a list of frame indices in 0..{num_frames - 1} "
                         "(e.g. reference_frames=[0])")
    return [int(t) for t in given]


def run(cfg: DictConfig) -> dict:
    import torch

    from vidcolor.api import Model
    from vidcolor.data.color import lab_to_rgb, rgb_to_lab
    from vidcolor.embedders import describe_config
    from vidcolor.io.atomic import atomic_path
    from vidcolor.io.images import write_rgb
    from vidcolor.io.video import read_video_limited, write_video
    from vidcolor.metrics.colorization import color_error
    from vidcolor.viz.tiles import strip

    torch.manual_seed(int(cfg.random_seed))
    frames, fps = read_video_limited(cfg.video, cfg.folder_fps, cfg.max_frames, cfg.max_side)
    refs = reference_frames(cfg.reference_frames, len(frames), cfg.video)
    model = Model.from_config(cfg)  # the model's stored preset unless the command line says
    lab = rgb_to_lab(frames)                                                      # T H W 3
    # ckpt=random and embedders without color bins: k-means bins of the references (the API fits them)
    colorized = model.colorize(frames, refs, decode=cfg.decode, num_colors=int(cfg.num_colors),
                               seed=int(cfg.random_seed), progress=bool(cfg.progress))   # T H W 3
    num_colors = len(model.centroids) if model.centroids is not None else int(cfg.num_colors)
    gray = lab_to_rgb(np.concatenate([lab[..., :1], np.zeros_like(lab[..., 1:])], -1))

    out = Path(str(cfg.out))
    in_color = float(np.abs(lab[..., 1:]).mean()) > COLOR_VIDEO_MIN_AB
    write_video(out / "colorized.mp4", colorized, fps)
    rows = [gray, colorized] + ([frames] if in_color else [])
    write_rgb(out / "strip.png", strip(rows, max_columns=int(cfg.strip_columns)))
    report = {"video": str(cfg.video), "ckpt": str(cfg.ckpt), "embedder": describe_config(cfg), "num_frames": len(frames), "fps": fps,
              "size_hw": list(frames.shape[1:3]), "reference_frames": refs, "decode": cfg.decode,
              "num_colors": num_colors,
              "propagator": model.chosen.config, "preset": model.preset, "in_color": in_color}
    if in_color:
        err = color_error(colorized, frames)                                      # T, Lab ab units
        others = [t for t in range(len(frames)) if t not in refs]
        report["color_error_per_frame"] = [round(float(e), 4) for e in err]
        # references left out; every frame a reference: no score (null), not a zero
        report["color_error_mean"] = float(err[others].mean()) if others else None
    with atomic_path(out / "color_error.json") as tmp:
        tmp.write_text(json.dumps(report, indent=2))
    if in_color and report["color_error_mean"] is None:
        print("no frame to score: every frame is a reference frame (color_error_mean is null)")
    elif in_color:
        print(f"mean ab error over {len(frames) - len(refs)} non-reference frames: {report['color_error_mean']:.2f}")
    print(f"wrote {out / 'colorized.mp4'}, {out / 'strip.png'}, {out / 'color_error.json'}")
    return report


main = hydra_command(run, "colorize")


if __name__ == "__main__":
    main()
