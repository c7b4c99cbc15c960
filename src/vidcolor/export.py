"""Export the embedding net so that tracking runs without the training code: `torch.export` programs on disk.

`export_embedder(net, out_dir)` writes ``out_dir/backbone.pt2`` (gray ``N 1 H W`` -> ``N C h w``, the 2D ResNet
shared over frames), ``out_dir/head.pt2`` (``B T C h w`` -> ``B T D h w``, the 3D head) and ``out_dir/embedder.json``
(what the propagator must feed it: gray L/50 - 1 in [-1, 1], stride 8, the clip-wise 3D head, and the source
checkpoint). H, W and T are dynamic. The two parts are exported apart because inference embeds each frame's
backbone once and runs the head per clip (vidcolor.propagate's embedding rules), exactly as with the eager net.
`load_exported(out_dir)` gives an object with the same ``backbone`` / ``head`` / ``stride`` the propagator uses,
so ``ckpt=<out_dir>`` works wherever a checkpoint does. `parity` measures exported against eager embeddings.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import torch

from vidcolor.errors import CheckpointError
from vidcolor.io.atomic import atomic_dir

MANIFEST = "embedder.json"


def export_embedder(net, out_dir: str | os.PathLike, source: str = "", example_hw: tuple[int, int] = (256, 256)) -> Path:
    """Write the exported backbone and head of `net` (an `EmbeddingNet`, eval mode) to `out_dir` (atomic folder)."""
    from torch.export import Dim

    net = net.eval()
    h, w = example_hw
    gray = torch.zeros(6, 1, h, w)                                 # N 1 H W (examples > 1: not specialised)
    H, W = Dim("H", min=16, max=8192), Dim("W", min=16, max=8192)
    N, B, T = Dim("N", min=1, max=1024), Dim("B", min=1, max=1024), Dim("T", min=1, max=256)
    with torch.no_grad():
        feats = net.backbone(gray)                                                     # N C h w
        backbone = torch.export.export(net.backbone, (gray,), dynamic_shapes=({0: N, 2: H, 3: W},))
        clip = feats.unflatten(0, (2, 3))                                              # B T C h w
        h8, w8 = Dim("h", min=2, max=1024), Dim("w", min=2, max=1024)
        head = torch.export.export(net.head, (clip,), dynamic_shapes=({0: B, 1: T, 3: h8, 4: w8},))
    manifest = {"format": "torch.export", "input": "gray", "normalisation": "L/50-1", "range": [-1.0, 1.0],
                "stride": int(net.stride), "dim": int(net.config["dim"]), "temporal": "clip-wise 3D head",
                "model": dict(net.config), "source": str(source), "torch": torch.__version__}
    with atomic_dir(out_dir) as tmp:
        torch.export.save(backbone, tmp / "backbone.pt2")
        torch.export.save(head, tmp / "head.pt2")
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1))
    return Path(out_dir)


class ExportedEmbedder(torch.nn.Module):
    """The exported backbone + head with the eager net's inference interface (``backbone``, ``head``, ``stride``,
    ``forward(gray B T 1 H W) -> B T D h w``)."""

    def __init__(self, backbone: torch.nn.Module, head: torch.nn.Module, manifest: dict):
        super().__init__()
        self.backbone, self.head, self.manifest = backbone, head, manifest
        self.stride = int(manifest["stride"])
        self.config = dict(manifest.get("model", {}))

    def forward(self, gray: torch.Tensor) -> torch.Tensor:
        b, t = gray.shape[:2]
        feats = self.backbone(gray.flatten(0, 1))                                      # (B T) C h w
        return self.head(feats.unflatten(0, (b, t)))                                   # B T D h w

    def train(self, mode: bool = True):  # exported programs are inference-only; keep the eager call shape
        return self


def is_exported(path: str | os.PathLike) -> bool:
    return Path(path).is_dir() and (Path(path) / MANIFEST).is_file()


def load_exported(path: str | os.PathLike) -> ExportedEmbedder:
    """Load a folder written by `export_embedder`; one CheckpointError naming what is missing or unreadable."""
    path = Path(path)
    try:
        manifest = json.loads((path / MANIFEST).read_text())
        if manifest.get("input") != "gray" or "stride" not in manifest:
            raise CheckpointError(f"{path / MANIFEST}: not a vidcolor embedder manifest (input gray, stride)")
        quiet = logging.getLogger("torch.export")  # it logs a traceback before raising on a damaged file
        level = quiet.level
        quiet.setLevel(logging.CRITICAL)
        try:
            parts = [torch.export.load(path / f"{name}.pt2").module() for name in ("backbone", "head")]
        finally:
            quiet.setLevel(level)
    except CheckpointError:
        raise
    except Exception as err:  # torch.export.load on a damaged file raises many types (BadZipFile, ...)
        raise CheckpointError(f"{path}: not a readable exported embedder ({type(err).__name__}); "
                              "write one with `vidcolor export`") from err
    return ExportedEmbedder(*parts, manifest)


@torch.no_grad()
def parity(net, exported, gray: torch.Tensor) -> float:
    """Max |exported - eager| over the embeddings of clip ``gray 1 T 1 H W``."""
    return float((exported(gray) - net.eval()(gray)).abs().max())
