"""Checkpoints: load a trained embedder from the checkpoint alone, slim one, the random-weights baseline (saving
during training, atomically: `vidcolor.lit.checkpointing`).

A checkpoint written by `vidcolor.lit.module.ColorizationModule` holds each thing once, besides Lightning's own
keys: ``state_dict`` (``net.*`` weights and ``criterion.centroids``: the color bins, K 2 Lab (a, b)),
``hyper_parameters`` (incl. ``net``: the model config) and ``vidcolor`` (input normalisation, stride, num_colors,
reference_frames, git commit, package version; slim ones also global_step and the model card). Older checkpoints
(the shipped assets/models/cpu_track/model.ckpt among them) also carry a top-level ``centroids`` and
``vidcolor.model``; they load unchanged (`centroids_of`, `net_config`). This module is the only reader of checkpoint
and weight files.

A checkpoint may also store its inference preset, ``vidcolor.preset`` (the schema, how it is read and chosen:
`vidcolor.presets`); `load_checkpoint` returns it checked, `slim_checkpoint` / `rewrite_metadata` write it.
"""

# Function-local imports: safetensors (optional).

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import NamedTuple

import torch

from vidcolor.errors import CheckpointError, InputError, first_line
from vidcolor.io.atomic import atomic_path
from vidcolor.io.paths import input_path
from vidcolor.model.embed import EmbeddingNet
from vidcolor.presets import STORED_KEY, check_preset, stored_preset
from vidcolor.resources import model_locations, shipped_model


class Loaded(NamedTuple):
    net: EmbeddingNet  # eval mode
    centroids: torch.Tensor  # K 2 (a, b)
    config: dict  # checkpoint["vidcolor"]: model config, normalisation, stride, num_colors, commit, version
    preset: dict | None  # the stored preset (`vidcolor.presets.stored_preset`), None: the checkpoint stores none


CENTROIDS_KEY = "criterion.centroids"  # the color bins in the state dict (the loss's buffer)


def centroids_of(ckpt: dict) -> torch.Tensor | None:
    """The color bins ``K 2`` of a checkpoint's dict: the loss's buffer, or an older checkpoint's top-level key."""
    state = ckpt.get("state_dict")
    if isinstance(state, dict) and CENTROIDS_KEY in state:
        return torch.as_tensor(state[CENTROIDS_KEY], dtype=torch.float32)
    if "centroids" in ckpt:
        return torch.as_tensor(ckpt["centroids"], dtype=torch.float32)
    return None


def net_config(ckpt: dict) -> dict | None:
    """The model config of a checkpoint's dict (``hyper_parameters.net``; older ones: ``vidcolor.model``)."""
    meta = ckpt.get("vidcolor")
    if isinstance(meta, dict) and isinstance(meta.get("model"), dict):
        return meta["model"]
    hp = ckpt.get("hyper_parameters")
    if isinstance(hp, dict) and isinstance(hp.get("net"), dict):
        return hp["net"]
    return None


def read_checkpoint(path: str | os.PathLike, map_location="cpu") -> dict:
    """The checkpoint's dict, unpickled as data only (``weights_only=True``: a crafted file cannot run code);
    anything else is one CheckpointError naming the file."""
    path = input_path(path)
    if not path.is_file() and path in model_locations():  # the shipped model: $VIDCOLOR_MODEL or every place
        shipped_model(required=True)
    if path.is_dir():  # not an export folder either (resolved before): say what it holds
        found = sorted([*path.glob("*.ckpt"), *path.glob("checkpoints/*.ckpt")])
        if found:
            raise CheckpointError(
                f"{path}: a folder, not a checkpoint or an export (no embedder.json); it holds "
                f"{len(found)} checkpoint(s): pass one, e.g. ckpt={found[-1]}"
            )
        raise CheckpointError(
            f"{path}: the folder holds no checkpoint or export (no .ckpt, no embedder.json); pass "
            "a .ckpt written by `vidcolor train` (<run>/checkpoints/last.ckpt) or a folder written "
            "by `vidcolor export`"
        )
    if not path.is_file():
        raise CheckpointError(
            f"{path}: checkpoint not found; pass the .ckpt written by `vidcolor train` "
            "(outputs/<run>/checkpoints/last.ckpt)"
        )
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)  # data only: never runs code
    except (
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        RuntimeError,
        EOFError,
        ValueError,
        OSError,
        IndexError,
        KeyError,
        TypeError,
        AttributeError,
    ) as err:  # the weights-only unpickler on garbage raises any of these
        raise CheckpointError(
            f"{path}: not a readable torch checkpoint ({type(err).__name__}); pass a .ckpt written by `vidcolor train`"
        ) from err
    if not isinstance(ckpt, dict):
        raise CheckpointError(f"{path}: not a vidcolor checkpoint (a {type(ckpt).__name__}, not a dict)")
    return ckpt


def read_weights(path: str | os.PathLike) -> dict:
    """A local state_dict file (torch.save'd, read as data only, or .safetensors; a checkpoint's ``state_dict`` is
    taken out of it) for `embedder.weights`; a missing or unreadable file is one error naming it."""
    path = input_path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such weights file (embedder.weights)")
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            state = load_file(str(path))
        else:
            state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # unpickling data-only raises UnpicklingError, RuntimeError, ...
        raise CheckpointError(
            f"{path}: not a readable weights file ({type(err).__name__}); save one with "
            "torch.save(net.state_dict(), path)"
        ) from err
    if isinstance(state, dict) and isinstance(state.get("state_dict"), dict):
        state = state["state_dict"]
    return state


def check_resumable(path: str | os.PathLike) -> dict:
    """The checkpoint a training run resumes from: readable as data only and holding the training state."""
    ckpt = read_checkpoint(path)
    missing = [k for k in ("state_dict", "optimizer_states", "loops") if k not in ckpt]
    if centroids_of(ckpt) is None:
        missing.append("centroids")
    if missing:
        raise CheckpointError(
            f"{path}: not a training checkpoint of `vidcolor train` (no {', '.join(missing)}; "
            "a slim inference checkpoint cannot be resumed); give <run>/checkpoints/last.ckpt"
        )
    return ckpt


NET_DEFAULTS = {"coords": True, "temporal": True, "stride": 8, "input": "gray"}  # stored only when not these


def check_same_model(ckpt: dict, path, net_cfg: dict, state: dict) -> None:
    """Refuse to resume the training checkpoint `ckpt` into a model of another make (one CheckpointError before
    Lightning's state-dict mismatch): the first ``model.net`` setting in which the checkpoint's model config and
    `net_cfg` (this run's ``EmbeddingNet.config``) differ, else the first tensor of `state` (this run's
    ``LightningModule.state_dict()``) whose shape differs from the checkpoint's (e.g. another colors.k)."""
    stored = {**NET_DEFAULTS, **(net_config(ckpt) or {})}
    asked = {**NET_DEFAULTS, **net_cfg}
    fix = "resume with the checkpoint's settings (its experiment= and overrides) or start a new run without ckpt_path"
    for key in [*asked, *(k for k in stored if k not in asked)]:
        if stored.get(key) != asked.get(key):
            raise CheckpointError(
                f"{path}: trained with model.net.{key}={stored.get(key)}, this run asks "
                f"model.net.{key}={asked.get(key)}; {fix}"
            )
    theirs = ckpt.get("state_dict") or {}
    for name, tensor in state.items():
        if name in theirs and hasattr(theirs[name], "shape") and tuple(theirs[name].shape) != tuple(tensor.shape):
            raise CheckpointError(
                f"{path}: {name} is {tuple(theirs[name].shape)} in the checkpoint but "
                f"{tuple(tensor.shape)} in this run's model (another colors.k or model setting); "
                f"{fix}"
            )


def load_checkpoint(path: str | os.PathLike, map_location="cpu") -> Loaded:
    """Rebuild the embedding net from the config stored in the checkpoint (no training config needed)."""
    path = Path(path)
    ckpt = read_checkpoint(path, map_location)
    cfg = net_config(ckpt)
    centroids = centroids_of(ckpt)
    missing = [
        k
        for k, ok in (
            ("state_dict", "state_dict" in ckpt),
            ("centroids", centroids is not None),
            ("model config", cfg is not None),
        )
        if not ok
    ]
    if missing:
        raise CheckpointError(
            f"{path}: checkpoint lacks {', '.join(missing)}; it was not written by "
            "`vidcolor train` (re-save it with ColorizationModule)"
        )
    net = EmbeddingNet(**cfg)
    weights = {k[len("net.") :]: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    try:
        net.load_state_dict(weights)
    except RuntimeError as err:
        first = first_line(err)
        raise CheckpointError(f"{path}: weights do not match the stored model config ({first})") from err
    config = {**(ckpt.get("vidcolor") or {}), "model": cfg}
    return Loaded(net.eval(), centroids, config, stored_preset(ckpt, path))


def slim_checkpoint(
    src: str | os.PathLike, dst: str | os.PathLike, card: dict | None = None, preset: dict | None = None
) -> Path:
    """Write the inference part of a training checkpoint to `dst` (atomically): the net's weights, the color
    centroids, the model config and `vidcolor` metadata (+ `card`: how it was trained; + `preset`: the inference
    preset, `vidcolor.presets.make_preset`; else the source's stored one is kept), no optimizer or loop state.
    The result loads with `load_checkpoint` like the original, a few MB instead of three times that; each thing is
    stored once (the bins in the state dict, the model config in hyper_parameters)."""
    loaded = load_checkpoint(src)  # validates the source
    ckpt = read_checkpoint(src)  # its metadata and step (load_checkpoint keeps only what inference needs)
    meta = {k: v for k, v in (ckpt.get("vidcolor") or {}).items() if k != "model"}
    meta["global_step"] = int(ckpt.get("global_step", meta.get("global_step", 0)))  # a slim source keeps its step
    if card:
        meta["card"] = dict(card)
    kept = check_preset(preset, "preset") if preset is not None else stored_preset(ckpt, src)
    meta.pop(STORED_KEY, None)
    if kept is not None:
        meta[STORED_KEY] = kept
    state = {f"net.{k}": v.clone() for k, v in loaded.net.state_dict().items()}
    state[CENTROIDS_KEY] = loaded.centroids.clone()
    slim = {"state_dict": state, "vidcolor": meta, "hyper_parameters": {"net": dict(loaded.net.config)}}
    with atomic_path(dst) as tmp:
        torch.save(slim, tmp)
    return Path(dst)


def rewrite_metadata(
    src: str | os.PathLike, dst: str | os.PathLike, card: dict | None = None, preset: dict | None = None
) -> Path:
    """Write the checkpoint `src` as it is (every key, the state dict untouched) to `dst` (atomically), with its
    `card` and / or inference `preset` set: re-tags a shipped model without re-slimming it."""
    load_checkpoint(src)  # validates the source
    ckpt = read_checkpoint(src)
    meta = dict(ckpt.get("vidcolor") or {})
    if card:
        meta["card"] = dict(card)
    if preset is not None:
        meta[STORED_KEY] = check_preset(preset, "preset")
    ckpt["vidcolor"] = meta
    with atomic_path(dst) as tmp:
        torch.save(ckpt, tmp)
    return Path(dst)


def random_embedder(seed: int = 0, **net_cfg) -> EmbeddingNet:
    """The random-weights baseline: the same network, Gaussian-initialised from `seed`, in eval mode.

    (In eval mode BatchNorm uses its initial running statistics, mean 0 and variance 1.)
    """
    gen_state = torch.random.get_rng_state()
    try:
        torch.manual_seed(seed)
        net = EmbeddingNet(**net_cfg)
    finally:
        torch.random.set_rng_state(gen_state)
    return net.eval()
