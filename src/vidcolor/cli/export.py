"""`vidcolor export [ckpt=...] [format=export|torchscript|onnx] out=DIR`: the embedding net as exported programs
(vidcolor/export.py: torch.export, TorchScript or ONNX), then a parity check on a real clip: exported vs eager
embeddings (the exported files loaded back, ONNX through onnxruntime), max abs difference printed (must be
<= `tolerance`). The checkpoint's stored inference preset goes into embedder.json (tracking with the export uses
it as the checkpoint's would be)."""

# Function-local imports: the command's library (torch, Hydra's instantiate, the model) loads only when it runs, so
# `--help`, `--cfg job` and a bad override answer without it.

from __future__ import annotations

import logging

from omegaconf import DictConfig

from vidcolor.cli import hydra_command
from vidcolor.errors import InputError
from vidcolor.presets import stored_preset

log = logging.getLogger(__name__)


def run(cfg: DictConfig) -> float:
    from vidcolor.checkpoint import load_checkpoint, read_checkpoint
    from vidcolor.export import export_embedder, load_exported, parity
    from vidcolor.inference import embedder_input
    from vidcolor.io.video import read_video

    net = load_checkpoint(cfg.ckpt).net
    preset = stored_preset(read_checkpoint(cfg.ckpt), cfg.ckpt)  # carried into embedder.json
    out = export_embedder(net, cfg.out, source=str(cfg.ckpt), format=str(cfg.format), preset=preset)
    frames, _ = read_video(cfg.parity_video, max_frames=int(cfg.parity_frames))  # decoding stops there
    x, _ = embedder_input(net, frames[: int(cfg.parity_frames)], list(cfg.parity_size) if cfg.parity_size else None)
    diff = parity(net, load_exported(out), x[None])  # 1 T C H W
    files = ", ".join(sorted(p.name for p in out.iterdir()))
    print(
        f"exported {cfg.ckpt} as format={cfg.format} -> {out} ({files}); parity on "
        f"{cfg.parity_video} ({x.shape[0]} frames, {x.shape[-1]}x{x.shape[-2]}): max |exported - eager| "
        f"= {diff:.2e}"
    )
    if not diff <= float(cfg.tolerance):
        raise InputError(
            f"{out}: exported embeddings differ from the checkpoint's by {diff:.2e} > "
            f"{cfg.tolerance}; do not use this export"
        )
    return diff


main = hydra_command(run, "export")


if __name__ == "__main__":
    main()
