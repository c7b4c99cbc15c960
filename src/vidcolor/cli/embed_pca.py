"""`vidcolor embed-pca video=PATH ckpt=PATH out=DIR`: the learned embeddings as RGB (paper Sec. 4.5, Fig. 7).

Writes out/pca.mp4 (frame | PCA side by side) and out/pca_strip.png (frames over their PCA pictures); one PCA is
fitted over all frames, so a color means the same embedding direction throughout the video.
"""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from vidcolor.cli import hydra_command
from vidcolor.io.atomic import check_apart
from vidcolor.viz.tiles import side_by_side, strip


def run(cfg: DictConfig) -> Path:
    import torch

    from vidcolor.embedders import from_config
    from vidcolor.inference import embed_video, embedder_input
    from vidcolor.io.images import write_rgb
    from vidcolor.io.video import read_video_limited, write_video
    from vidcolor.viz.pca import pca_rgb

    check_apart(cfg.out, {"video": cfg.video})
    torch.manual_seed(int(cfg.random_seed))
    frames, fps = read_video_limited(cfg.video, cfg.folder_fps, cfg.max_frames, cfg.max_side)  # T H W 3
    net = from_config(cfg).net
    x, _ = embedder_input(net, frames)  # T C H W, as it declares
    feats = embed_video(net, x, clip_len=int(cfg.clip_len), progress=bool(cfg.progress))
    pca = pca_rgb(feats, image_hw=frames.shape[1:3], percentiles=tuple(cfg.percentiles), seed=int(cfg.random_seed))
    out = Path(str(cfg.out))
    write_video(out / "pca.mp4", side_by_side(frames, pca), fps)
    write_rgb(out / "pca_strip.png", strip([frames, pca], max_columns=int(cfg.strip_columns)))
    print(f"wrote {out / 'pca.mp4'}, {out / 'pca_strip.png'} ({len(frames)} frames, embeddings {tuple(feats.shape)})")
    return out


main = hydra_command(run, "embed_pca")


if __name__ == "__main__":
    main()
