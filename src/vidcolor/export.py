"""Export the embedding net so that tracking runs without the training code: programs on disk, three formats.

`export_embedder(net, out_dir, format=...)` writes ``out_dir/backbone.<ext>`` (the input ``N C_in H W`` ->
``N C h w``, the 2D ResNet shared over frames), ``out_dir/head.<ext>`` (``B T C h w`` -> ``B T D h w``, the 3D head) and
``out_dir/embedder.json`` (the format, what the propagator must feed it: gray L/50 - 1 in [-1, 1], stride 8, the
clip-wise 3D head, the source checkpoint and its stored inference preset, "preset", when it has one: read back by
`exported_preset`). Formats: ``export`` (`torch.export` programs, .pt2), ``torchscript``
(`torch.jit.trace`, .pt: the traced graph keeps N, T, H, W dynamic) and ``onnx`` (torch's ONNX exporter with
dynamic axes, .onnx, run by onnxruntime). The two parts are exported apart because inference embeds each frame's
backbone once and runs the head per clip (vidcolor.propagate's embedding rules), exactly as with the eager net.
`load_exported(out_dir)` gives an object with the same ``backbone`` / ``head`` / ``stride`` the propagator uses,
so ``ckpt=<out_dir>`` (or ``embedder=<format> embedder.path=<out_dir>``) works wherever a checkpoint does.
`parity` measures exported against eager embeddings. `OnnxProgram` / `load_torchscript` also load a user's own
single-file frame network (vidcolor.embedders).
"""

# Function-local imports: onnxruntime (optional) and torch.export only for their formats.

from __future__ import annotations

import json
import logging
import os
import warnings
from pathlib import Path

import torch

from vidcolor.errors import CheckpointError, InputError
from vidcolor.io.atomic import atomic_dir
from vidcolor.io.paths import input_path
from vidcolor.model.embed import INPUT_CHANNELS, INPUT_NORMALISATION
from vidcolor.presets import check_preset

log = logging.getLogger(__name__)

MANIFEST = "embedder.json"
FORMATS = {"export": "torch.export", "torchscript": "torchscript", "onnx": "onnx"}  # format= -> manifest name
SUFFIX = {"torch.export": "pt2", "torchscript": "pt", "onnx": "onnx"}


def export_embedder(
    net,
    out_dir: str | os.PathLike,
    source: str = "",
    example_hw: tuple[int, int] = (256, 256),
    format: str = "export",
    preset: dict | None = None,
) -> Path:
    """Write the exported backbone and head of `net` (an `EmbeddingNet`, eval mode) to `out_dir` (atomic folder)
    in `format` (export | torchscript | onnx); `preset` (the checkpoint's `inference_preset`) goes into the
    manifest, without its test-time adaptation: an exported program cannot be trained (logged)."""
    if format not in FORMATS:
        raise InputError(f"format={format!r} is not known: choose one of {', '.join(FORMATS)}")
    kind = FORMATS[format]
    net = net.eval()
    h, w = example_hw
    c_in = INPUT_CHANNELS[net.input_kind]
    x = torch.zeros(6, c_in, h, w)  # N C_in H W (examples > 1: not specialised)
    with torch.no_grad():
        clip = net.backbone(x).unflatten(0, (2, 3))  # B T C h w
    manifest = {
        "format": kind,
        "input": net.input_kind,
        "normalisation": INPUT_NORMALISATION[net.input_kind],
        "range": [-1.0, 1.0],
        "stride": int(net.stride),
        "dim": int(net.config["dim"]),
        "temporal": "clip-wise 3D head",
        "model": dict(net.config),
        "source": str(source),
        "torch": torch.__version__,
    }
    if preset is not None:
        if preset.get("adapt"):
            log.info(
                "export: the model's stored adaptation (%s) is left out: an exported program cannot be "
                "trained, so the export tracks without it",
                preset["adapt"].get("kind"),
            )
        manifest["preset"] = {k: v for k, v in preset.items() if k != "adapt"}
    with atomic_dir(out_dir) as tmp, torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit.trace / save and the TorchScript ONNX exporter
        files = {part: tmp / f"{part}.{SUFFIX[kind]}" for part in ("backbone", "head")}
        if kind == "torch.export":
            _save_torch_export(net, x, clip, files)
        elif kind == "torchscript":
            torch.jit.save(torch.jit.trace(net.backbone, (x,)), str(files["backbone"]))
            torch.jit.save(torch.jit.trace(net.head, (clip,)), str(files["head"]))
        else:
            _save_onnx(net, x, clip, files)
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1))
    return Path(out_dir)


def _save_torch_export(net, x: torch.Tensor, clip: torch.Tensor, files: dict) -> None:
    from torch.export import Dim

    H, W = Dim("H", min=16, max=8192), Dim("W", min=16, max=8192)
    N, B, T = Dim("N", min=1, max=1024), Dim("B", min=1, max=1024), Dim("T", min=1, max=256)
    backbone = torch.export.export(net.backbone, (x,), dynamic_shapes=({0: N, 2: H, 3: W},))
    h8, w8 = Dim("h", min=2, max=1024), Dim("w", min=2, max=1024)
    head = torch.export.export(net.head, (clip,), dynamic_shapes=({0: B, 1: T, 3: h8, 4: w8},))
    torch.export.save(backbone, files["backbone"])
    torch.export.save(head, files["head"])


def _save_onnx(net, x: torch.Tensor, clip: torch.Tensor, files: dict) -> None:
    """The TorchScript-based exporter (dynamo=False): its dynamic axes keep N, T, H, W free (the torch.export-based
    one fixed h, w of the head to the example's here) and it needs no onnxscript."""
    kw = dict(dynamo=False, opset_version=17, do_constant_folding=True)
    torch.onnx.export(
        net.backbone,
        (x,),
        str(files["backbone"]),
        input_names=["x"],
        output_names=["y"],
        dynamic_axes={"x": {0: "N", 2: "H", 3: "W"}, "y": {0: "N", 2: "h", 3: "w"}},
        **kw,
    )
    torch.onnx.export(
        net.head,
        (clip,),
        str(files["head"]),
        input_names=["x"],
        output_names=["y"],
        dynamic_axes={"x": {0: "B", 1: "T", 3: "h", 4: "w"}, "y": {0: "B", 1: "T", 3: "h", 4: "w"}},
        **kw,
    )


class OnnxProgram:
    """One ONNX model run by onnxruntime (CPU) as a torch callable: ``x`` -> its first output, float32 tensors."""

    def __init__(self, path: str | os.PathLike):
        try:
            import onnxruntime as ort
        except ImportError as err:
            raise InputError(f"{path}: running ONNX needs onnxruntime: pip install -e '.[onnx]'") from err
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: no such ONNX file")
        try:
            self.session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime raises its own types (InvalidProtobuf, Fail, ...)
            raise CheckpointError(
                f"{path}: not a readable ONNX model ({type(err).__name__}); write one with "
                "`vidcolor export format=onnx` or torch.onnx.export"
            ) from err
        self.path, self.input_name = path, self.session.get_inputs()[0].name

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        out = self.session.run(None, {self.input_name: x.detach().float().cpu().numpy()})[0]
        return torch.from_numpy(out).to(x.device)


def load_torchscript(path: str | os.PathLike) -> torch.nn.Module:
    """A TorchScript file (torch.jit.save) on the CPU; one CheckpointError when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such TorchScript file")
    try:
        return torch.jit.load(str(path), map_location="cpu").eval()
    except Exception as err:  # torch.jit.load raises RuntimeError / ValueError on a damaged or foreign file
        raise CheckpointError(
            f"{path}: not a readable TorchScript file ({type(err).__name__}); write one with "
            "`vidcolor export format=torchscript` or torch.jit.save"
        ) from err


class ExportedEmbedder(torch.nn.Module):
    """The exported backbone + head with the eager net's inference interface (``backbone``, ``head``, ``stride``,
    ``forward(x B T C_in H W) -> B T D h w``)."""

    def __init__(self, backbone, head, manifest: dict):
        """backbone / head: torch modules (torch.export, TorchScript) or `OnnxProgram` callables."""
        super().__init__()
        self.backbone, self.head, self.manifest = backbone, head, manifest
        self.stride, self.input_kind = int(manifest["stride"]), str(manifest["input"])
        self.config = dict(manifest.get("model", {}))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, t = x.shape[:2]
        feats = self.backbone(x.flatten(0, 1))  # (B T) C h w
        return self.head(feats.unflatten(0, (b, t)))  # B T D h w

    def train(self, mode: bool = True):  # exported programs are inference-only; keep the eager call shape
        return self


def is_exported(path: str | os.PathLike) -> bool:
    path = input_path(path)  # a path the system cannot look up: one line
    return path.is_dir() and (path / MANIFEST).is_file()


def exported_format(path: str | os.PathLike) -> str:
    """The `format=` name (export | torchscript | onnx) of an export folder; one CheckpointError otherwise."""
    try:
        kind = json.loads((Path(path) / MANIFEST).read_text()).get("format", "torch.export")
    except (OSError, ValueError, AttributeError) as err:
        raise CheckpointError(
            f"{Path(path) / MANIFEST}: not a readable embedder manifest ({type(err).__name__}); "
            "write the folder with `vidcolor export`"
        ) from err
    names = {v: k for k, v in FORMATS.items()}
    if kind not in names:
        raise CheckpointError(f"{Path(path) / MANIFEST}: unknown format {kind!r}; write it with `vidcolor export`")
    return names[kind]


def exported_preset(path: str | os.PathLike) -> dict | None:
    """The inference preset an export folder's embedder.json carries (its checkpoint's), or None; a malformed one
    is one InputError naming the manifest."""
    manifest_path = Path(path) / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as err:
        raise CheckpointError(
            f"{manifest_path}: not a readable embedder manifest ({type(err).__name__}); "
            "write the folder with `vidcolor export`"
        ) from err
    preset = manifest.get("preset") if isinstance(manifest, dict) else None
    return None if preset is None else check_preset(preset, str(manifest_path))


def load_exported(path: str | os.PathLike) -> ExportedEmbedder:
    """Load a folder written by `export_embedder`; one CheckpointError naming what is missing or unreadable."""
    path = Path(path)
    kind = FORMATS[exported_format(path)]
    manifest = json.loads((path / MANIFEST).read_text())
    if not isinstance(manifest, dict) or manifest.get("input") not in INPUT_CHANNELS or "stride" not in manifest:
        raise CheckpointError(f"{path / MANIFEST}: not a vidcolor embedder manifest (input gray or lab, stride)")
    files = [path / f"{part}.{SUFFIX[kind]}" for part in ("backbone", "head")]
    if kind != "torch.export":
        load = OnnxProgram if kind == "onnx" else load_torchscript
        return ExportedEmbedder(*[load(f) for f in files], manifest)
    quiet = logging.getLogger("torch.export")  # it logs a traceback before raising on a damaged file
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    try:
        parts = [torch.export.load(f).module() for f in files]
    except Exception as err:  # torch.export.load on a damaged file raises many types (BadZipFile, ...)
        raise CheckpointError(
            f"{path}: not a readable exported embedder ({type(err).__name__}); write one with `vidcolor export`"
        ) from err
    finally:
        quiet.setLevel(level)
    return ExportedEmbedder(*parts, manifest)


@torch.no_grad()
def parity(net, exported, x: torch.Tensor) -> float:
    """Max |exported - eager| over the embeddings of clip ``x 1 T C_in H W`` (the network input)."""
    return float((exported(x) - net.eval()(x)).abs().max())
