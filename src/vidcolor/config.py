"""The configs: where they live, the resolvers they need, and the one way to compose them.

- `CONF_DIR`: the Hydra config folder, ``vidcolor/conf/`` inside the package (a wheel carries it as package data,
  a checkout's top-level ``conf`` is a link to it: `vidcolor.resources.conf_dir`);
- the OmegaConf resolvers every command config uses (``conf/paths/default.yaml``): ``${repo_root:}`` and
  ``${shipped_model:}`` (`vidcolor.resources.repo_root`, `vidcolor.resources.shipped_model`), registered when
  this module is imported, so that a config composed or resolved by the library needs nothing else imported;
- `compose(config_name, overrides)`: a config as its command line would make it, leaving Hydra's global state
  as it found it (inside a running Hydra app, e.g. `vidcolor app`, or outside any); the API, the presets, the
  commands, the app and the tests all compose through it.

Imports OmegaConf (light); Hydra only when `compose` runs.
"""

from __future__ import annotations

from collections.abc import Sequence

from omegaconf import DictConfig, OmegaConf

from vidcolor.errors import InputError, first_line
from vidcolor.resources import conf_dir, repo_root, shipped_model

CONF_DIR = conf_dir()

__all__ = ["CONF_DIR", "compose", "register_resolvers"]


def register_resolvers() -> None:
    """Register ``${repo_root:}`` (the repository root, whatever the current directory; an installed package
    outside a checkout: the current directory) and ``${shipped_model:}`` (the shipped checkpoint,
    ``paths.default_model``) once per process."""
    if not OmegaConf.has_resolver("repo_root"):
        OmegaConf.register_new_resolver("repo_root", repo_root)
    if not OmegaConf.has_resolver("shipped_model"):
        OmegaConf.register_new_resolver("shipped_model", shipped_model)


register_resolvers()


def compose(
    config_name: str | None,
    overrides: Sequence[str] = (),
    *,
    return_hydra_config: bool = False,
    what: str | None = None,
) -> DictConfig:
    """The config ``conf/<config_name>.yaml`` (None: only the groups the overrides add, ``+propagator=paper``)
    composed by Hydra with `overrides`, as its command line would. Hydra's global state is put back as it was: a
    running Hydra app keeps its own, and a call outside one leaves none behind. A config Hydra cannot compose (an
    unknown group option, a bad override) is one `InputError`: ``<what>: <Hydra's first line>`` (what: the
    overrides, else the config's name)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    overrides = [str(o) for o in overrides]
    state = GlobalHydra.instance()
    saved = state.hydra if state.is_initialized() else None
    state.clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            return hydra_compose(config_name, overrides=overrides, return_hydra_config=return_hydra_config)
    except HydraException as err:
        raise InputError(f"{what or ' '.join(overrides) or config_name}: {first_line(err)}") from err
    finally:
        state.clear()
        if saved is not None:
            state.initialize(saved)
