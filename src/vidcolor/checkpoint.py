"""Checkpoints: load a trained embedder from the checkpoint alone, the random-weights baseline, atomic saving.

A checkpoint written by `vidcolor.lit.module.ColorizationModule` holds, besides Lightning's own keys:
``state_dict`` (``net.*`` weights, ``criterion.centroids``), ``hyper_parameters`` (incl. ``net``: the model
config), ``centroids`` (K 2 Lab (a, b)) and ``vidcolor`` (model config, input normalisation, stride,
num_colors, git commit, package version).
"""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import NamedTuple

import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO

from vidcolor.errors import CheckpointError
from vidcolor.io.atomic import atomic_path
from vidcolor.model.embed import EmbeddingNet


class Loaded(NamedTuple):
    net: EmbeddingNet  # eval mode
    centroids: torch.Tensor  # K 2 (a, b)
    config: dict  # checkpoint["vidcolor"]: model config, normalisation, stride, num_colors, commit, version


def _net_config(ckpt: dict) -> dict | None:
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
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint not found; pass the .ckpt written by `vidcolor train` "
                              "(outputs/<run>/checkpoints/last.ckpt)")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)  # data only: never runs code
    except (pickle.UnpicklingError, zipfile.BadZipFile, RuntimeError, EOFError, ValueError, OSError, IndexError,
            KeyError, TypeError, AttributeError) as err:  # the weights-only unpickler on garbage raises any of these
        raise CheckpointError(f"{path}: not a readable torch checkpoint ({type(err).__name__}); "
                              "pass a .ckpt written by `vidcolor train`") from err
    if not isinstance(ckpt, dict):
        raise CheckpointError(f"{path}: not a vidcolor checkpoint (a {type(ckpt).__name__}, not a dict)")
    return ckpt


def check_resumable(path: str | os.PathLike) -> dict:
    """The checkpoint a training run resumes from: readable as data only and holding the training state."""
    ckpt = read_checkpoint(path)
    missing = [k for k in ("state_dict", "optimizer_states", "loops", "centroids") if k not in ckpt]
    if missing:
        raise CheckpointError(f"{path}: not a training checkpoint of `vidcolor train` (no {', '.join(missing)}; "
                              "a slim inference checkpoint cannot be resumed); give <run>/checkpoints/last.ckpt")
    return ckpt


def load_checkpoint(path: str | os.PathLike, map_location="cpu") -> Loaded:
    """Rebuild the embedding net from the config stored in the checkpoint (no training config needed)."""
    path = Path(path)
    ckpt = read_checkpoint(path, map_location)
    cfg = _net_config(ckpt)
    missing = [k for k, ok in (("state_dict", "state_dict" in ckpt), ("centroids", "centroids" in ckpt),
                               ("model config", cfg is not None)) if not ok]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {', '.join(missing)}; it was not written by "
                              "`vidcolor train` (re-save it with ColorizationModule)")
    net = EmbeddingNet(**cfg)
    weights = {k[len("net."):]: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    try:
        net.load_state_dict(weights)
    except RuntimeError as err:
        first = str(err).strip().splitlines()[0]
        raise CheckpointError(f"{path}: weights do not match the stored model config ({first})") from err
    config = dict(ckpt.get("vidcolor") or {"model": cfg})
    return Loaded(net.eval(), torch.as_tensor(ckpt["centroids"], dtype=torch.float32), config)


def slim_checkpoint(src: str | os.PathLike, dst: str | os.PathLike, card: dict | None = None) -> Path:
    """Write the inference part of a training checkpoint to `dst` (atomically): the net's weights, the color
    centroids, the model config and `vidcolor` metadata (+ `card`: how it was trained), no optimizer or loop state.
    The result loads with `load_checkpoint` like the original, a few MB instead of three times that."""
    loaded = load_checkpoint(src)  # validates the source
    ckpt = read_checkpoint(src)  # its metadata and step (load_checkpoint keeps only what inference needs)
    meta = dict(ckpt.get("vidcolor") or {"model": loaded.net.config})
    meta["global_step"] = int(ckpt.get("global_step", 0))
    if card:
        meta["card"] = dict(card)
    slim = {"state_dict": {f"net.{k}": v.clone() for k, v in loaded.net.state_dict().items()},
            "centroids": loaded.centroids.clone(), "vidcolor": meta,
            "hyper_parameters": {"net": dict(loaded.net.config)}}
    with atomic_path(dst) as tmp:
        torch.save(slim, tmp)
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


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's local save goes through a temp file in the system temp dir and `shutil.move`, which turns
    into a non-atomic copy when that dir is another filesystem (e.g. /tmp vs a shared run dir). Save beside
    the target and `os.replace` instead, so a killed run never leaves a half-written last.ckpt."""

    def save_checkpoint(self, checkpoint, path, storage_options=None) -> None:
        with atomic_path(path) as tmp:
            torch.save(checkpoint, tmp)


class RoleCheckpoint(ModelCheckpoint):
    """Lightning's ModelCheckpoint with a `role` ("last", "snapshots") in its state key: two of them with the same
    ``every_n_train_steps`` otherwise share one key, and Lightning refuses to start."""

    def __init__(self, role: str, **kwargs):
        super().__init__(**kwargs)
        self.role = str(role)

    @property
    def state_key(self) -> str:
        return self._generate_state_key(role=self.role, monitor=self.monitor, mode=self.mode,
                                        every_n_train_steps=self._every_n_train_steps,
                                        every_n_epochs=self._every_n_epochs,
                                        train_time_interval=self._train_time_interval)
