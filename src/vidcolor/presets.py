"""Which propagator setting a command runs: the inference preset stored in the model, or the command line's.

A model may store its inference preset (`vidcolor.checkpoint.inference_preset`: a checkpoint's
``vidcolor.preset``; an export folder's embedder.json ``"preset"``). `propagator_config(cfg)` is the ONE place
every pointer command (eval, track, track-points, colorize) decides what it propagates with:

1. ``propagator=NAME`` on the command line: that preset as composed (with any ``propagator.KEY=VALUE`` on it);
2. else the preset stored in the model, with the command line's ``propagator.KEY=VALUE`` (``+KEY``, ``~KEY``) on
   top of it: the stored preset fills in what the command line did not say;
3. else (an older checkpoint, ``ckpt=random``, ``embedder=module``, a baseline) the config's own ``propagator``
   (its default group option: conf/eval.yaml and colorize.yaml ``paper``, track.yaml and track_points.yaml
   ``cpu_track``) with its overrides, as before.

"On the command line" is Hydra's ``hydra.overrides.task`` (`command_line_overrides`): the group choice in
``hydra.runtime.choices`` cannot tell a default from an explicit one. Outside a Hydra run (the compose API) no
command line is known, so the stored preset wins, unless `propagator_config` is given the overrides or the config
carries them (``compose(..., return_hydra_config=True)``).

The stored preset comes with the loaded model (`vidcolor.embedders.Embedder`: the commands and the API pass it as
``stored=``, so the model's file is read once); without one it is read here, only with ``method=pointer`` and an
embedder from a file: a checkpoint
(``embedder=vidcolor``, and ``random_weights=true`` / ``embedder=random embedder.ckpt=PATH``: the no-learning
reference of that model runs with its setting) or an export folder.
`compose_preset` composes a conf/propagator preset (its ``defaults: [paper]`` chain) into the stored form.
"""

# Function-local imports: Hydra's override parser and HydraConfig, vidcolor.embedders (torch) and vidcolor.checkpoint
# only when a preset is chosen or composed (light to import for vidcolor.api).

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import NamedTuple

from omegaconf import DictConfig, OmegaConf

from vidcolor.config import compose

log = logging.getLogger(__name__)

GROUP = "propagator"


class Chosen(NamedTuple):
    config: dict  # the propagator config to instantiate (``_target_`` + Propagator arguments)
    name: str  # the preset's name, e.g. "cpu_track" (with the stored overrides, if any)
    why: str  # where it comes from, e.g. "stored in the model assets/models/cpu_track/model.ckpt"

    def describe(self) -> str:
        """One line: ``cpu_track (stored in the model ...)``."""
        return f"{self.name} ({self.why})"


def command_line_overrides(cfg: DictConfig | None = None) -> list[str]:
    """The running Hydra job's command-line overrides (``hydra.overrides.task``); outside a Hydra run those `cfg`
    carries (``compose(..., return_hydra_config=True)``), else []."""
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        return [str(o) for o in HydraConfig.get().overrides.task]
    task = OmegaConf.select(cfg, "hydra.overrides.task", default=None) if cfg is not None else None
    return [str(o) for o in task] if task is not None else []


def split_overrides(overrides: Sequence[str], group: str = GROUP) -> tuple[str | None, list]:
    """(the ``<group>=NAME`` choice or None, the ``<group>.KEY`` overrides as Hydra `Override`s); group: propagator
    or adapt."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    choice, keys = None, []
    for o in OverridesParser.create().parse_overrides([str(o) for o in overrides]):
        if o.key_or_group == group and not o.is_delete():
            choice = str(o.value())
        elif o.key_or_group.startswith(group + "."):
            keys.append(o)
    return choice, keys


def default_choice() -> str:
    """The config's propagator group option in the running Hydra job (e.g. "paper"), else "default"."""
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        return str(HydraConfig.get().runtime.choices.get(GROUP, "default"))
    return "default"


def stored_preset(cfg: DictConfig) -> tuple[dict | None, str | None]:
    """(the inference preset stored in the model `cfg` embeds with, its file) or (None, None), read without loading
    the model (`vidcolor.embedders.read_preset`); a malformed one is one InputError."""
    from vidcolor import embedders

    if cfg.get("method", "pointer") != "pointer":
        return None, None
    return embedders.read_preset(embedders.resolve(cfg))


def apply_key_overrides(values: dict, keys: list, cfg: DictConfig, group: str = GROUP) -> dict:
    """`values` with each ``<group>.KEY`` override of `keys` applied: its value as composed in `cfg`
    (``~KEY``: removed)."""
    conf = OmegaConf.create(values)
    for o in keys:
        rel = o.key_or_group[len(group) + 1:]
        if o.is_delete():
            conf.pop(rel, None)
        else:
            OmegaConf.update(conf, rel, OmegaConf.select(cfg[group], rel), merge=False, force_add=True)
    return OmegaConf.to_container(conf, resolve=True)


def propagator_config(cfg: DictConfig, overrides: Sequence[str] | None = None,
                      stored: tuple[dict | None, str | None] | None = None) -> Chosen:
    """The propagator config a command runs with (precedence: the module docstring). `overrides`: the command
    line (None: the running Hydra job's, `command_line_overrides`); `stored`: (preset, source) of the model already
    loaded (`vidcolor.embedders.Embedder`; None: read by `stored_preset`)."""
    overrides = command_line_overrides(cfg) if overrides is None else list(overrides)
    choice, keys = split_overrides(overrides)
    composed = OmegaConf.to_container(cfg[GROUP], resolve=True)
    said = ", ".join(o.input_line for o in keys)                       # e.g. "propagator.temperature=0.3"
    if choice is not None:
        return Chosen(composed, choice, "from the command line" + (f": {said}" if said else ""))
    extra = f"; {said} from the command line" if said else ""
    preset, source = stored_preset(cfg) if stored is None else stored
    if preset is None:
        stores_none = "; the model stores no preset" if source else ""
        return Chosen(composed, default_choice(), f"the config's default{stores_none}{extra}")
    values = apply_key_overrides({"_target_": composed["_target_"], **preset["propagator"]}, keys, cfg)
    name = " ".join([preset["name"], *preset.get("overrides", [])])
    return Chosen(values, name, f"stored in the model {source}{extra}")


def adapt_config(cfg: DictConfig, overrides: Sequence[str] | None = None,
                 stored: tuple[dict | None, str | None] | None = None) -> tuple[dict, str]:
    """(the `vidcolor.adapt.Adaptation` fields a command runs with, where they come from), by the propagator's
    precedence: ``adapt=NAME`` on the command line: as composed; else the adaptation stored in the model's preset
    (``preset["adapt"]``) with the command line's ``adapt.KEY=VALUE`` on it; else the config's own ``adapt`` group
    (``none`` by default) with its overrides. A config without an ``adapt`` node: none."""
    if "adapt" not in cfg or cfg.adapt is None:
        return {"kind": "none"}, "the config has no adapt group"
    overrides = command_line_overrides(cfg) if overrides is None else list(overrides)
    choice, keys = split_overrides(overrides, "adapt")
    composed = OmegaConf.to_container(cfg.adapt, resolve=True)
    if choice is not None:
        return composed, "from the command line"
    preset, source = stored_preset(cfg) if stored is None else stored
    if preset is None or not preset.get("adapt"):
        return composed, "the config's default"
    return apply_key_overrides(dict(preset["adapt"]), keys, cfg, "adapt"), f"stored in the model {source}"


def build_propagator(cfg: DictConfig, overrides: Sequence[str] | None = None,
                     stored: tuple[dict | None, str | None] | None = None):
    """(the `Propagator` of `propagator_config`, its `Chosen`), with one log line saying which and why."""
    from hydra.utils import instantiate

    chosen = propagator_config(cfg, overrides, stored)
    log.info("propagator: %s", chosen.describe())
    return instantiate(chosen.config), chosen


def compose_adaptation(name: str, overrides: Sequence[str] = ()) -> dict:
    """The `vidcolor.adapt.Adaptation` fields of conf/adapt/NAME.yaml composed by Hydra with `overrides`
    (``KEY=VALUE``; ``adapt.`` optional), checked."""
    from vidcolor.adapt import Adaptation

    keys = [o if str(o).startswith("adapt.") else f"adapt.{o}" for o in map(str, overrides)]
    composed = compose(None, [f"+adapt={name}", *keys],
                       what=f"conf/adapt/{name}.yaml: cannot compose it with {list(overrides)}")
    values = OmegaConf.to_container(composed.adapt, resolve=True)
    Adaptation(**values)
    return values


def compose_preset(name: str, overrides: Sequence[str] = (), adapt: dict | None = None) -> dict:
    """The stored form (`vidcolor.checkpoint.make_preset`) of conf/propagator/NAME.yaml composed by Hydra (its
    ``defaults`` chain) with `overrides` (``KEY=VALUE``, ``+KEY=VALUE``, ``~KEY``; ``propagator.`` optional), and
    the `adapt` fields (`vidcolor.adapt.Adaptation`) the model adapts with by default, if any."""
    from vidcolor.checkpoint import make_preset

    rel = []
    for o in map(str, overrides):
        sign = o[:1] if o[:1] in ("+", "~") else ""
        body = o[len(sign):]
        rel.append(sign + (body[len(GROUP) + 1:] if body.startswith(GROUP + ".") else body))
    full = [f"{o[:1]}{GROUP}.{o[1:]}" if o[:1] in ("+", "~") else f"{GROUP}.{o}" for o in rel]
    values = compose(None, [f"+{GROUP}={name}", *full],
                     what=f"conf/{GROUP}/{name}.yaml: cannot compose the preset with {rel}")[GROUP]
    return make_preset(name, OmegaConf.to_container(values, resolve=True), rel, adapt)
