"""Where the package finds its configs and its shipped model, installed from a wheel or run from a checkout.

The Hydra configs are package data, ``vidcolor/conf/``, in a wheel and in a checkout alike (the checkout's
top-level ``conf`` is a link to ``src/vidcolor/conf``, for the paths the docs name). A wheel carries the shipped
model as package data too (``vidcolor/models/cpu_track/``, copied in by `setup.py` from the repository's
``assets/models/cpu_track/``); a checkout (an editable install, or ``PYTHONPATH=src``) uses its ``assets/``
instead. Nothing here imports more than the standard library (`vidcolor.config` registers the configs' resolvers
and composes them).

- `conf_dir()`: the configs (absolute path, for ``hydra.main(config_path=...)`` and the compose API);
- `repo_root()`: the checkout the package runs from, else the current directory (``paths.root_dir``: where the
  configs look for ``../shared/data`` and the bundled sample);
- `shipped_model()`: the shipped checkpoint (``paths.default_model``); `shipped_model(required=True)` raises one
  `CheckpointError` listing every place it looked;
- `sample_dir()`: the bundled real sample (``davis/``: 24 frames of 2 DAVIS val sequences with their masks, CC BY-NC
  4.0, its LICENSE.md beside it), package data in a wheel (``vidcolor/sample/``, copied in by `setup.py`), the
  checkout's ``assets/sample/`` otherwise: an absolute path, so the README's quick start runs from any folder.
"""

# Function-local imports: vidcolor.errors only when the shipped model or the sample is missing (standard library
# otherwise).

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
CHECKOUT_ROOT = PACKAGE_DIR.parents[1]  # src/vidcolor -> the repository root (when run from a checkout)
MODEL_NAME = "cpu_track"
MODEL_FILE = "model.ckpt"
MODEL_ENV = "VIDCOLOR_MODEL"  # a checkpoint to use as the shipped model (overrides the places below)


def is_checkout() -> bool:
    """True when the package runs from a repository checkout (src/vidcolor under a pyproject.toml), not from an
    install."""
    return (CHECKOUT_ROOT / "pyproject.toml").is_file() and (CHECKOUT_ROOT / "src" / "vidcolor").is_dir()


def conf_dir() -> str:
    """The Hydra config folder: the package's own ``conf/`` (package data, in a wheel and a checkout alike)."""
    return str(PACKAGE_DIR / "conf")


def repo_root() -> str:
    """The repository root when run from a checkout, else the current directory (the configs' ``${repo_root:}``)."""
    return str(CHECKOUT_ROOT) if is_checkout() else os.getcwd()


def model_locations() -> list[Path]:
    """Where the shipped model is looked for, in order: ``$VIDCOLOR_MODEL``, the package data
    (``vidcolor/models/cpu_track/model.ckpt``), the checkout's ``assets/models/cpu_track/model.ckpt``."""
    places = [Path(os.environ[MODEL_ENV])] if os.environ.get(MODEL_ENV) else []
    places.append(PACKAGE_DIR / "models" / MODEL_NAME / MODEL_FILE)
    places.append(CHECKOUT_ROOT / "assets" / "models" / MODEL_NAME / MODEL_FILE)
    return places


EXPORT_MANIFEST = "embedder.json"  # what makes a folder an export (vidcolor.export.MANIFEST)


def shipped_model(required: bool = False) -> str:
    """The shipped checkpoint: the first of `model_locations` that exists. A set ``$VIDCOLOR_MODEL`` is that
    place or an error: naming a checkpoint file or an export folder it is used, naming nothing (or a folder that
    is no export) it is one `CheckpointError` naming the variable (with ``required``; else its value is returned
    and the error comes when it is read), never a silent fall back to the packaged model. None exists: with
    ``required`` one `CheckpointError` naming every place looked in; else the last place."""
    given = os.environ.get(MODEL_ENV)
    if given:
        path = Path(given)
        if path.is_file() or (path / EXPORT_MANIFEST).is_file():
            return given
        if required:
            from vidcolor.errors import CheckpointError

            what = "a folder that is not an export (no embedder.json)" if path.is_dir() else "no such file"
            raise CheckpointError(
                f"{MODEL_ENV}={given}: {what}; point it at a .ckpt (or a `vidcolor export` "
                "folder), or unset it to use the shipped model"
            )
        return given
    places = model_locations()
    for place in places:
        if place.is_file():
            return str(place)
    if required:
        from vidcolor.errors import CheckpointError

        raise CheckpointError(
            f"the shipped model is not installed: looked in {', '.join(map(str, places))}; "
            f"reinstall vidcolor, set {MODEL_ENV}=PATH or pass a checkpoint"
        )
    return str(places[-1])


SAMPLE_NAME = "sample"


def sample_locations() -> list[Path]:
    """Where the bundled sample is looked for, in order: the package data (``vidcolor/sample/``), the checkout's
    ``assets/sample/``."""
    return [PACKAGE_DIR / SAMPLE_NAME, CHECKOUT_ROOT / "assets" / SAMPLE_NAME]


def sample_dir() -> str:
    """The bundled sample's folder (absolute): the first of `sample_locations` holding ``davis/``; none does: one
    `InputError` naming both places."""
    places = sample_locations()
    for place in places:
        if (place / "davis").is_dir():
            return str(place)
    from vidcolor.errors import InputError

    raise InputError(
        f"the bundled sample is not installed: looked in {', '.join(map(str, places))}; reinstall "
        "vidcolor or give your own video's path"
    )
