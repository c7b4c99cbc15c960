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

from pathlib import Path

from omegaconf import DictConfig

from vidcolor.cli import hydra_command


def run(cfg: DictConfig) -> dict:
    import torch

    from vidcolor.api import Model
    from vidcolor.data.color import lightness_rgb
    from vidcolor.embedders import describe_config
    from vidcolor.io.atomic import check_apart, write_strict_json
    from vidcolor.io.images import write_rgb
    from vidcolor.io.video import read_video_limited, write_video
    from vidcolor.metrics.colorization import score_colorization
    from vidcolor.tasks.colors import reference_indices
    from vidcolor.viz.tiles import strip

    check_apart(cfg.out, {"video": cfg.video})
    torch.manual_seed(int(cfg.random_seed))
    frames, fps = read_video_limited(cfg.video, cfg.folder_fps, cfg.max_frames, cfg.max_side)
    refs = reference_indices(cfg.reference_frames, len(frames), cfg.video)
    model = Model.from_config(cfg)  # the model's stored preset unless the command line says
    # ckpt=random and embedders without color bins: k-means bins of the references (the API fits them)
    colorized = model.colorize(frames, refs, decode=cfg.decode, num_colors=int(cfg.num_colors),
                               seed=int(cfg.random_seed), progress=bool(cfg.progress))   # T H W 3
    score = score_colorization(colorized, frames, refs)

    out = Path(str(cfg.out))
    write_video(out / "colorized.mp4", colorized, fps)
    rows = [lightness_rgb(frames), colorized] + ([frames] if score["in_color"] else [])
    write_rgb(out / "strip.png", strip(rows, max_columns=int(cfg.strip_columns)))
    report = {"video": str(cfg.video), "ckpt": str(cfg.ckpt), "embedder": describe_config(cfg),
              "num_frames": len(frames), "fps": fps, "size_hw": list(frames.shape[1:3]), "reference_frames": refs,
              "decode": cfg.decode,
              "num_colors": len(model.centroids) if model.centroids is not None else int(cfg.num_colors),
              "propagator": model.chosen.config, "preset": model.preset, **score}
    write_strict_json(out / "color_error.json", report)
    if score["in_color"] and score["color_error_mean"] is None:
        print("no frame to score: every frame is a reference frame (color_error_mean is null)")
    elif score["in_color"]:
        print(f"mean ab error over {len(frames) - len(refs)} non-reference frames: {score['color_error_mean']:.2f}")
    print(f"wrote {out / 'colorized.mp4'}, {out / 'strip.png'}, {out / 'color_error.json'}")
    return report


main = hydra_command(run, "colorize")


if __name__ == "__main__":
    main()
