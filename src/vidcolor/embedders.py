"""Where the embeddings come from at inference: the `embedder` config group (conf/embedder/) made into an embedder.

Every pointer entry point (eval, track, track-points, colorize, embed-pca, the API) calls `from_config(cfg)`, the
one loader; it returns an `Embedder`: the network, its color bins (or None) and the inference preset stored with it
(read with the weights: the model file is read once). Kinds (``embedder.kind``):
- ``vidcolor``: a checkpoint from `vidcolor train` (default: the shipped model);
- ``random``: the same net with random weights (the paper's no-learning reference): the paper net built from
  ``embedder.net``, or, with ``embedder.ckpt``, that checkpoint's architecture (its color bins kept);
- ``export`` / ``torchscript`` / ``onnx``: a folder written by ``vidcolor export format=...`` (backbone + clip-wise 3D
  head, its embedder.json declares the input), or for torchscript / onnx also a single file of your own 2D frame
  network ``N C H W -> N D h w`` (declare it: ``input``, ``mean`` / ``std``, ``stride``); no training code runs;
- ``module``: any Hydra ``_target_`` that returns a frame network (a torch module ``N C H W -> N D h w``), optionally
  loaded from a local weights file and truncated to a feature map by ``layers``; or an object that already has the
  embedder interface (``backbone`` / ``head`` or ``embed_frames``);
- ``vit``: a transformers ViT from a local folder (ViTModel for DINO-style checkpoints, Dinov2Model, Dinov2 with
  registers, ...: whatever ``AutoModel`` builds from its config.json): the patch tokens of one layer as a feature map
  at the patch stride (`VitEmbedder`); ``random_init: true`` reads only the folder's config and draws the weights.

What an embedder is fed is declared (the contract: `vidcolor.inference`'s docstring, its one statement), and
`vidcolor.inference.embedder_input` feeds it that. `FrameEmbedder` gives a plain 2D network that interface and
checks, on its first frames, that it returns a feature map at the declared stride.

The older short keys map onto the group (`from_config`): ``ckpt=PATH`` is ``embedder.ckpt`` (an export folder there
loads that export), ``ckpt=random`` is ``embedder=random``, ``random_weights=true`` is ``embedder=random`` with that
checkpoint, ``net`` / ``random_seed`` are the random net's arguments and seed.
"""

# Function-local imports: Hydra, vidcolor.checkpoint and vidcolor.export (onnxruntime) only for the kinds that need
# them.

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import torch

from vidcolor.errors import CheckpointError, InputError, first_line
from vidcolor.inference import INPUT_KINDS, feature_grid
from vidcolor.io.paths import input_path
from vidcolor.presets import stored_preset

KINDS = ("vidcolor", "random", "export", "torchscript", "onnx", "module", "vit")
IMAGENET_MEAN, IMAGENET_STD = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)


class Embedder(NamedTuple):
    """A loaded embedder (`build`, `from_config`)."""

    net: torch.nn.Module  # eval mode; the embedder interface (vidcolor.inference)
    centroids: torch.Tensor | None  # K 2 (a, b) color bins of a vidcolor checkpoint, else None
    preset: dict | None  # the inference preset stored with the model (vidcolor.presets), else None
    source: str | None  # the model file the preset is read from (None: no model file)


def available_devices() -> list[str]:
    """The ``device=`` values this torch can run on here: auto, cpu, and cuda / cuda:<i> / mps when present."""
    found = ["auto", "cpu"]
    if torch.cuda.is_available():
        found += ["cuda", *(f"cuda:{i}" for i in range(torch.cuda.device_count()))]
    mps = getattr(torch.backends, "mps", None)
    if mps is not None and mps.is_available():
        found.append("mps")
    return found


def pick_device(device: str | None = "auto") -> str:
    """``auto`` (or None): cuda when available, else cpu; anything else as given when this torch can run on it
    here, else one InputError listing what it can (a device name torch does not know, cuda on a CPU-only torch or
    a machine without a GPU, a GPU index past the last)."""
    if device in (None, "auto"):
        return "cuda" if torch.cuda.is_available() else "cpu"
    text, choose = str(device), ", ".join(available_devices())
    try:
        dev = torch.device(text)
    except (RuntimeError, ValueError, TypeError):
        raise InputError(f"device={text}: not a device torch knows; choose one of {choose}") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        build = "a CPU-only build" if torch.version.cuda is None else "it finds no GPU here"
        raise InputError(
            f"device={text}: this torch ({torch.__version__}, {build}) cannot run on CUDA; choose one of {choose}"
        )
    if text not in available_devices():
        raise InputError(f"device={text}: not available here; choose one of {choose}")
    return text


class FrameEmbedder(torch.nn.Module):
    """A 2D frame network as a propagator embedder: ``embed_frames(x N C H W) -> N D h w`` with the declared
    ``input_kind`` / ``input_mean`` / ``input_std`` / ``stride``. The first call checks that the network takes that
    input and returns a feature map ``N D h w`` at the stride (h, w = ceil(H / stride), ceil(W / stride)); a network
    that fails on it, or returns anything else (e.g. a class vector), is one InputError naming it."""

    def __init__(
        self,
        net,
        input: str = "rgb",
        mean: Sequence[float] | None = IMAGENET_MEAN,
        std: Sequence[float] | None = IMAGENET_STD,
        stride: int = 8,
        output=None,
        name: str = "module",
    ):
        super().__init__()
        if input not in INPUT_KINDS:
            raise InputError(f"{name}: embedder.input={input!r} is not known: choose gray (L in [-1, 1]), lab or rgb")
        if input == "rgb":
            mean = IMAGENET_MEAN if mean is None else tuple(float(v) for v in mean)
            std = IMAGENET_STD if std is None else tuple(float(v) for v in std)
            if len(mean) != 3 or len(std) != 3 or min(std) <= 0:
                raise InputError(
                    f"{name}: embedder.mean / std must be 3 values per RGB channel (std > 0), "
                    f"got {list(mean)} / {list(std)}"
                )
        if not int(stride) >= 1:
            raise InputError(f"{name}: embedder.stride must be >= 1, got {stride}")
        self.net, self.name, self.output = net, name, output
        self.input_kind, self.stride = input, int(stride)
        self.input_mean, self.input_std = (mean, std) if input == "rgb" else (None, None)
        self.checked = False

    def embed_frames(self, x: torch.Tensor) -> torch.Tensor:
        """``x N C H W`` (as declared) -> ``N D h w``."""
        if self.checked:
            return select_output(self.net(x), self.output, self.name)  # N D h w
        try:
            out = select_output(self.net(x), self.output, self.name)  # N D h w (to be checked)
        except (RuntimeError, ValueError, TypeError) as err:
            first = first_line(err, 160)
            raise InputError(
                f"{self.name} failed on {self.input_kind} frames {tuple(x.shape)} (N C H W): {first}; "
                "declare what it takes with embedder.input / mean / std"
            ) from err
        grid = feature_grid(tuple(x.shape[-2:]), self.stride)
        if not (
            torch.is_tensor(out) and out.ndim == 4 and out.shape[0] == x.shape[0] and tuple(out.shape[-2:]) == grid
        ):
            got = tuple(out.shape) if torch.is_tensor(out) else type(out).__name__
            raise InputError(
                f"{self.name} returns {got} for frames {tuple(x.shape)}, not a feature map N D h w at "
                f"stride {self.stride} (h w = {grid[0]} {grid[1]}): truncate it (embedder.layers, "
                "embedder.output) or declare its embedder.stride"
            )
        self.checked = True
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.embed_frames(x)

    @torch.no_grad()
    def probe(self, size: int = 128) -> FrameEmbedder:
        """Check the declaration on a blank ``1 C size size`` input now, before any video is read (the first real
        frames are checked again)."""
        device = next(self.parameters(), torch.empty(0)).device
        blank = torch.zeros(1, 1 if self.input_kind == "gray" else 3, size, size, device=device)  # 1 C H W
        self.embed_frames(blank)
        self.checked = False
        return self


def select_output(out, output, name: str = "module"):
    """The feature map of a network's output: itself, or ``out[output]`` for a tuple / list / dict / ModelOutput."""
    if output is None:
        return out
    try:
        return out[output] if not hasattr(out, str(output)) else getattr(out, str(output))
    except (KeyError, IndexError, TypeError) as err:
        raise InputError(f"{name}: embedder.output={output!r} is not in its output ({type(out).__name__})") from err


def truncate(net: torch.nn.Module, layers: Sequence[str], name: str = "module") -> torch.nn.Sequential:
    """The named submodules of `net` (dotted paths, e.g. ``layer2`` or ``encoder.stages.1``) run one after the
    other: a classifier cut to a feature map (torchvision ResNet-18 to stride 8: conv1 bn1 relu maxpool layer1
    layer2)."""
    mods = []
    for layer in layers:
        try:
            mods.append(net.get_submodule(str(layer)))
        except AttributeError as err:
            children = ", ".join(n for n, _ in net.named_children())
            raise InputError(
                f"{name}: embedder.layers names {layer!r}, which it does not have (its children: {children})"
            ) from err
    return torch.nn.Sequential(*mods)


def load_weights(net: torch.nn.Module, path: str | os.PathLike, name: str = "module") -> None:
    """Load a local state_dict file (`vidcolor.checkpoint.read_weights`) into `net`, strictly."""
    from vidcolor.checkpoint import read_weights

    state = read_weights(path)
    try:
        net.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as err:
        first = first_line(err, 160)
        raise CheckpointError(f"{path}: does not fit {name} ({first})") from err


def has_embedder_interface(obj) -> bool:
    return (hasattr(obj, "backbone") and hasattr(obj, "head")) or hasattr(obj, "embed_frames")


def resolve(cfg) -> dict:
    """The embedder spec (a plain dict with ``kind``) of a command config, the older short keys mapped onto it."""
    from omegaconf import OmegaConf

    spec = dict(OmegaConf.to_container(cfg.embedder, resolve=True)) if "embedder" in cfg else {"kind": "vidcolor"}
    kind = spec.get("kind", "vidcolor")
    if kind not in KINDS:
        raise InputError(f"embedder.kind={kind!r} is not known: choose one of {', '.join(KINDS)}")
    if kind == "vidcolor":
        from vidcolor.export import exported_format, is_exported

        ckpt = spec.get("ckpt")
        if ckpt in (None, "", "none"):
            raise InputError("embedder=vidcolor needs ckpt=PATH (a .ckpt from `vidcolor train`) or ckpt=random")
        rnd = {"kind": "random", "seed": spec.get("seed", 0), "net": spec.get("net") or {}}
        if str(ckpt) == "random":
            return {**rnd, "ckpt": None}
        if is_exported(ckpt):  # a folder written by `vidcolor export`: its programs, no training code
            if spec.get("random_weights"):
                raise InputError(f"{ckpt}: random_weights needs a checkpoint, not an exported embedder")
            return {"kind": exported_format(ckpt), "path": str(ckpt)}
        if spec.get("random_weights"):
            return {**rnd, "ckpt": str(ckpt)}
    return spec


def build(spec: dict, device: str = "cpu") -> Embedder:
    """The `Embedder` on `device` of a resolved spec (see `resolve`)."""
    from vidcolor.checkpoint import load_checkpoint, random_embedder

    kind = spec["kind"]
    if kind == "vidcolor":
        loaded = load_checkpoint(spec["ckpt"])
        return Embedder(loaded.net.to(device), loaded.centroids, loaded.preset, str(spec["ckpt"]))
    if kind == "random":
        seed = int(spec.get("seed", 0))
        if spec.get("ckpt"):  # that checkpoint's architecture, bins and preset, random weights
            loaded = load_checkpoint(spec["ckpt"])
            return Embedder(
                random_embedder(seed=seed, **loaded.net.config).to(device),
                loaded.centroids,
                loaded.preset,
                str(spec["ckpt"]),
            )
        return Embedder(random_embedder(seed=seed, **(spec.get("net") or {})).to(device), None, None, None)
    if kind == "vit":
        return Embedder(_vit(spec).to(device), None, None, None)
    if kind in ("export", "torchscript", "onnx"):
        net, folder = _exported(spec, kind)
        if folder is None:  # a single file of your own network: no preset
            return Embedder(net.to(device), None, None, None)
        from vidcolor.export import MANIFEST, exported_preset

        return Embedder(net.to(device), None, exported_preset(folder), str(folder / MANIFEST))
    return Embedder(_module(spec).to(device), None, None, None)


def from_config(cfg, device: str | None = None) -> Embedder:
    """The `Embedder` of a command config: `resolve` then `build` (device None: ``cfg.device``, auto by default)."""
    return build(resolve(cfg), pick_device(cfg.get("device", "auto") if device is None else device))


def read_preset(spec: dict) -> tuple[dict | None, str | None]:
    """(the inference preset stored in the model of a resolved spec, its file) without building the net, or
    (None, None) when there is no model file; a checkpoint's ``vidcolor.preset`` or an export folder's
    embedder.json ``"preset"``; a malformed one is one InputError. `build` returns the same with the weights."""
    from vidcolor.checkpoint import read_checkpoint
    from vidcolor.export import MANIFEST, exported_preset, is_exported

    if spec["kind"] in ("vidcolor", "random") and spec.get("ckpt"):
        path = str(spec["ckpt"])
        return stored_preset(read_checkpoint(path), path), path
    if spec["kind"] in ("export", "torchscript", "onnx") and spec.get("path") not in (None, "", "???"):
        folder = _export_path(spec["path"])
        if is_exported(folder):
            return exported_preset(folder), str(folder / MANIFEST)
    return None, None


def describe(spec: dict) -> str:
    """One short name of what embeds: the checkpoint, export or module (summaries, logs)."""
    kind = spec["kind"]
    if kind == "random":
        return f"random (seed {spec.get('seed', 0)}{', ' + str(spec['ckpt']) if spec.get('ckpt') else ''})"
    if kind == "module":
        return f"module {(spec.get('net') or {}).get('_target_', '?')}"
    if kind == "vit":
        init = f", random init (seed {spec.get('seed', 0)})" if spec.get("random_init") else ""
        return f"vit {spec.get('path')} (layer {spec.get('layer', -1)}{init})"
    return f"{kind} {spec.get('ckpt') or spec.get('path')}"


def model_files(spec: dict) -> list[Path]:
    """The files the embedder of a resolved spec is read from (a checkpoint, an export folder's files, a single
    exported file, a module's weights); none for random weights without a checkpoint."""
    kind = spec["kind"]
    if kind in ("vidcolor", "random"):
        paths = [spec.get("ckpt")]
    elif kind == "module":
        paths = [spec.get("weights")]
    else:
        paths = [spec.get("path")]
    files: list[Path] = []
    for path in paths:
        if path in (None, "", "???"):
            continue
        path = _export_path(path)
        if path.is_dir():
            files += sorted(p for p in path.rglob("*") if p.is_file() and not p.name.startswith("."))
        elif path.is_file():
            files.append(path)
    return files


def model_identity(spec: dict) -> str | None:
    """What the embedder's weights are, by content: the SHA-256 (16 hex digits) of its `model_files`, or None when
    it reads none. Another model copied onto the same path has another identity (done.json records it)."""
    import hashlib

    files = model_files(spec)
    if not files:
        return None
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + b"\0")
        try:
            with open(path, "rb") as f:
                for block in iter(lambda: f.read(1 << 20), b""):
                    digest.update(block)
        except OSError as err:
            raise InputError(f"{path}: cannot read the model ({err.strerror or type(err).__name__})") from err
    return digest.hexdigest()[:16]


def describe_config(cfg) -> str:
    """What embeds for a command config, in one line (summaries): `describe` of its resolved spec."""
    return describe(resolve(cfg))


def _export_path(path) -> Path:
    """`embedder.path` as a Path; a manifest named itself (``.../embedder.json``) means its folder."""
    from vidcolor.export import MANIFEST

    path = input_path(str(path))
    return path.parent if path.name == MANIFEST and path.is_file() else path


def _exported(spec: dict, kind: str):
    """(the exported or single-file network, its export folder or None for a single file)."""
    from vidcolor.export import OnnxProgram, exported_format, is_exported, load_exported, load_torchscript

    path = spec.get("path")
    if path in (None, "", "???"):
        raise InputError(f"embedder={kind} needs embedder.path=<a folder from `vidcolor export format={kind}`>")
    path = _export_path(path)
    if is_exported(path):
        found = exported_format(path)
        if found != kind:
            raise InputError(f"{path}: holds a format={found} export, not {kind}: use embedder={found}")
        return load_exported(path), path
    if not path.exists():
        raise InputError(f"{path}: no such export folder or file (embedder.path)")
    if kind == "export" or path.is_dir():
        raise InputError(
            f"{path}: not an export folder (no embedder.json); write one with `vidcolor export format={kind}`"
        )
    net = OnnxProgram(path) if kind == "onnx" else load_torchscript(path)  # your own 2D frame network, one file
    return FrameEmbedder(
        net, spec.get("input", "gray"), spec.get("mean"), spec.get("std"), int(spec.get("stride") or 8), name=str(path)
    ).probe(), None


def _module(spec: dict):
    from hydra.utils import instantiate

    target_cfg = spec.get("net") or {}
    target = target_cfg.get("_target_") if isinstance(target_cfg, dict) else None
    if target in (None, "", "???"):
        raise InputError("embedder=module needs embedder.net._target_=<a callable returning your torch network>")
    try:
        net = instantiate(target_cfg)
    except Exception as err:  # a wrong path or arguments: Hydra wraps whatever the target raised
        cause = err.__cause__ or err
        first = first_line(cause, 160)
        raise InputError(f"embedder.net._target_={target}: could not build it ({first})") from err
    if spec.get("weights"):
        load_weights(net, spec["weights"], target)
    if has_embedder_interface(net) and not spec.get("layers"):
        return net.eval() if isinstance(net, torch.nn.Module) else net
    if not callable(net):
        raise InputError(f"embedder.net._target_={target} returned {type(net).__name__}, not a network")
    if spec.get("layers"):
        if not isinstance(net, torch.nn.Module):
            raise InputError(f"embedder.layers needs a torch module, {target} returned {type(net).__name__}")
        net = truncate(net, list(spec["layers"]), target)
    if isinstance(net, torch.nn.Module):
        net = net.eval()
    return FrameEmbedder(
        net,
        spec.get("input", "rgb"),
        spec.get("mean"),
        spec.get("std"),
        int(spec.get("stride") or 8),
        spec.get("output"),
        name=str(target),
    ).probe()


# ---------------------------------------------------------------------------------------------------------------
# ViT patch features (embedder=vit)
# ---------------------------------------------------------------------------------------------------------------


class VitEmbedder(torch.nn.Module):
    """A transformers ViT as a 2D embedder: ``embed_frames(x N 3 H W) -> N D h w``, the patch tokens of one layer.

    x: RGB, (RGB/255 - mean) / std (`input_mean` / `input_std`, ImageNet's by default: what DINO and DINOv2 expect).
    The frame is padded at the bottom/right (edge replication) to a multiple of the patch size p, so the grid is
    ceil(H / p) x ceil(W / p) (`vidcolor.inference.feature_grid` at ``stride = p``, the labels' geometry); the
    position embeddings are interpolated to that grid (ViTModel: ``interpolate_pos_encoding``; DINOv2 always does).
    layer: -1 the last block (negative: from the end; 1..L: after block k; 0: the patch embeddings); norm: the
    model's final LayerNorm applied to that layer's tokens (as ``last_hidden_state`` and DINO's
    ``get_intermediate_layers``). The CLS token and any register tokens (``config.num_register_tokens``) are dropped;
    positions are row-major."""

    input_kind = "rgb"

    def __init__(
        self,
        model: torch.nn.Module,
        layer: int = -1,
        norm: bool = True,
        mean: Sequence[float] = IMAGENET_MEAN,
        std: Sequence[float] = IMAGENET_STD,
        name: str = "vit",
    ):
        super().__init__()
        import inspect

        config = model.config
        patch = config.patch_size
        patch = patch[0] if isinstance(patch, (tuple, list)) else patch
        num_layers = int(config.num_hidden_layers)
        if not -num_layers - 1 <= int(layer) <= num_layers:
            raise InputError(
                f"{name}: embedder.layer={layer} is not a layer of this {num_layers}-block ViT "
                f"(-1: the last, 1..{num_layers}: after block k, 0: the patch embeddings)"
            )
        if norm and getattr(model, "layernorm", None) is None:
            raise InputError(f"{name}: {type(model).__name__} has no final layernorm: use embedder.norm=false")
        mean, std = tuple(float(v) for v in mean), tuple(float(v) for v in std)
        if len(mean) != 3 or len(std) != 3 or min(std) <= 0:
            raise InputError(
                f"{name}: embedder.mean / std must be 3 values per RGB channel (std > 0), "
                f"got {list(mean)} / {list(std)}"
            )
        self.model, self.name = model.eval(), name
        self.stride, self.layer, self.norm = int(patch), int(layer), bool(norm)
        self.num_layers, self.dim = num_layers, int(config.hidden_size)
        self.prefix = 1 + int(getattr(config, "num_register_tokens", 0) or 0)  # CLS + registers
        self.input_mean, self.input_std = mean, std
        self.interpolate = "interpolate_pos_encoding" in inspect.signature(model.forward).parameters

    def embed_frames(self, x: torch.Tensor) -> torch.Tensor:
        """``x N 3 H W`` -> ``N D h w``, h w = ceil(H / p), ceil(W / p)."""
        N, _, H, W = x.shape
        p = self.stride
        h, w = -(-H // p), -(-W // p)
        if (h * p, w * p) != (H, W):
            x = torch.nn.functional.pad(x, (0, w * p - W, 0, h * p - H), mode="replicate")
        kwargs = {"interpolate_pos_encoding": True} if self.interpolate else {}
        last = self.layer in (-1, self.num_layers)
        out = self.model(pixel_values=x, output_hidden_states=not last, **kwargs)
        if last:
            tokens = out.last_hidden_state if self.norm else out.hidden_states[-1]  # N 1+R+hw D
        else:
            tokens = out.hidden_states[self.layer]
            tokens = self.model.layernorm(tokens) if self.norm else tokens
        tokens = tokens[:, self.prefix :]  # N hw D
        if tokens.shape[1] != h * w:
            raise InputError(
                f"{self.name}: {tokens.shape[1]} patch tokens for a {h}x{w} grid of {H}x{W} frames "
                f"(patch {p}, {self.prefix} prefix tokens)"
            )
        return tokens.transpose(1, 2).reshape(N, -1, h, w)  # N D h w

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.embed_frames(x)


def _vit(spec: dict) -> VitEmbedder:
    """embedder=vit: ``AutoModel`` of the local folder ``path`` (never the model hub), or with ``random_init`` its
    config with weights drawn from ``seed``."""
    path = spec.get("path")
    if path in (None, "", "???"):
        raise InputError(
            "embedder=vit needs embedder.path=<a local folder with a transformers ViT: config.json "
            "(+ weights unless embedder.random_init=true)>"
        )
    folder = Path(str(path))
    if not (folder / "config.json").is_file():
        raise InputError(
            f"{folder}: no config.json there: embedder.path must be a local folder saved by "
            "transformers (save_pretrained)"
        )
    try:
        import transformers
    except ImportError as err:
        raise InputError("embedder=vit needs transformers: pip install -e '.[external]'") from err
    try:
        config = transformers.AutoConfig.from_pretrained(str(folder), local_files_only=True)
        extra = {"add_pooling_layer": False} if config.model_type == "vit" else {}
        if spec.get("random_init"):
            torch.manual_seed(int(spec.get("seed") or 0))
            model = transformers.AutoModel.from_config(config, **extra)
        else:
            model = transformers.AutoModel.from_pretrained(str(folder), local_files_only=True, **extra)
    except (OSError, ValueError, KeyError, TypeError) as err:
        first = first_line(err, 160)
        raise InputError(f"{folder}: could not load a transformers ViT from it ({first})") from err
    if not hasattr(model.config, "patch_size"):
        raise InputError(f"{folder}: {type(model).__name__} is not a ViT (its config has no patch_size)")
    return VitEmbedder(
        model,
        int(spec.get("layer", -1)),
        bool(spec.get("norm", True)),
        spec.get("mean") or IMAGENET_MEAN,
        spec.get("std") or IMAGENET_STD,
        name=str(folder),
    )
