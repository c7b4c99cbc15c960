"""The preset, in one module: what a model tracks with when a call says nothing, stored, chosen and described.

- **Stored** (the schema): a model may store its inference preset, ``{"name": "cpu_track", "propagator": {window,
  temperature, ...}, "overrides": [...] (optional), "adapt": {kind, steps, ...} (optional)}``: plain
  `vidcolor.propagate.Propagator` arguments and `vidcolor.adapt.Adaptation` fields (no ``_target_``: a model file
  names no code). `make_preset` writes that form, `check_preset` holds any read one to it (one InputError naming the
  file), `stored_preset(ckpt)` reads it from a checkpoint's dict (``vidcolor.preset``); the loaders read the file
  (`vidcolor.checkpoint.load_checkpoint`, `vidcolor.export.exported_preset`, `vidcolor.embedders.read_preset`).
- **Chosen**: `propagator_config(cfg, overrides, stored)` is the ONE place every pointer command (eval, track,
  track-points, colorize) and the API decide what they propagate with:

  1. ``propagator=NAME`` on the command line: that preset as composed (with any ``propagator.KEY=VALUE`` on it);
  2. else the preset stored in the model, with the command line's ``propagator.KEY=VALUE`` (``+KEY``, ``~KEY``) on
     top of it: the stored preset fills in what the command line did not say;
  3. else (an older checkpoint, ``ckpt=random``, ``embedder=module``, a baseline) the config's own ``propagator``
     (its default group option: conf/eval.yaml and colorize.yaml ``paper``, track.yaml and track_points.yaml
     ``cpu_track``) with its overrides, as before.

  `adapt_config` decides the test-time adaptation by the same precedence; `choose` makes both into the `Preset` a
  `vidcolor.api.Model` holds. "On the command line" is Hydra's ``hydra.overrides.task`` (`command_line_overrides`):
  the group choice in ``hydra.runtime.choices`` cannot tell a default from an explicit one. Outside a Hydra run (the
  compose API) no command line is known, so the stored preset wins, unless the overrides are given or the config
  carries them (``compose(..., return_hydra_config=True)``).
- **Described**: `Preset.describe` / `Chosen.describe`: one line, ``cpu_track (stored in the model ...)``.
- **Composed**: `compose_preset` composes a conf/propagator preset (its ``defaults: [paper]`` chain) into the stored
  form, `compose_adaptation` a conf/adapt one.

Layers: this module reads no files and imports no loader (checkpoint, export and embedders import it).
"""

# Function-local imports: Hydra's override parser, HydraConfig and instantiate, vidcolor.adapt and
# vidcolor.propagate (torch) only when a preset is checked, chosen or composed (light to import for vidcolor.api).

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple, cast

from omegaconf import DictConfig, OmegaConf

from vidcolor.config import compose
from vidcolor.errors import InputError, first_line

if TYPE_CHECKING:
    from vidcolor.adapt import Adaptation
    from vidcolor.propagate import Propagator

log = logging.getLogger(__name__)

GROUP = "propagator"
STORED_KEY = "preset"  # checkpoint["vidcolor"]["preset"] / an export's embedder.json "preset": the stored preset
FIX = "re-ship it with scripts/ship_model.py --preset NAME"


def plain(node) -> dict[str, Any]:
    """A config node as a plain dict, interpolations resolved."""
    return cast("dict[str, Any]", OmegaConf.to_container(node, resolve=True))


# -- stored: the schema ---------------------------------------------------------------------------------------------


def is_plain(value) -> bool:
    """A config value a model file may hold: None, bool, int, float, str, or a list / tuple of those."""
    if isinstance(value, (list, tuple)):
        return all(is_plain(v) for v in value)
    return value is None or isinstance(value, (bool, int, float, str))


def check_preset(preset, source: str) -> dict:
    """`preset` as a plain dict if it is a well-formed stored preset (a name; `Propagator` arguments of plain
    values that build a Propagator; optional overrides, a list of str; optional ``adapt``: `vidcolor.adapt.Adaptation`
    fields of plain values that build one), else one InputError naming `source`."""
    from vidcolor.adapt import Adaptation
    from vidcolor.propagate import Propagator

    if not (
        isinstance(preset, dict)
        and isinstance(preset.get("name"), str)
        and preset["name"]
        and isinstance(preset.get("propagator"), dict)
    ):
        raise InputError(
            f"{source}: the stored inference preset is malformed (a {type(preset).__name__}, not "
            f"{{name: str, propagator: dict}}); {FIX}"
        )
    name, values, overrides = preset["name"], dict(preset["propagator"]), preset.get("overrides") or []
    problems = {
        "unknown propagator keys": sorted(
            str(k) for k in values if k not in {f.name for f in dataclasses.fields(Propagator)}
        ),
        "values that are not plain data": sorted(str(k) for k, v in values.items() if not is_plain(v)),
        "overrides that are not a list of str": []
        if isinstance(overrides, list) and all(isinstance(o, str) for o in overrides)
        else [type(overrides).__name__],
    }
    for what, found in problems.items():
        if found:
            raise InputError(f"{source}: the stored inference preset {name!r} has {what} {found}; {FIX}")
    try:
        Propagator(**values)
    except (InputError, TypeError, ValueError) as err:
        raise InputError(
            f"{source}: the stored inference preset {name!r} is invalid ({first_line(err)}); {FIX}"
        ) from err
    adapt = preset.get("adapt")
    if adapt is not None:
        known = {f.name for f in dataclasses.fields(Adaptation)}
        if not isinstance(adapt, dict) or any(k not in known or not is_plain(v) for k, v in adapt.items()):
            raise InputError(
                f"{source}: the stored inference preset {name!r} has an adapt entry that is not a "
                f"mapping of plain Adaptation fields ({', '.join(sorted(known))}); {FIX}"
            )
        try:
            Adaptation(**adapt)
        except InputError as err:
            raise InputError(f"{source}: the stored inference preset {name!r} is invalid ({err}); {FIX}") from err
    return {
        "name": name,
        "propagator": values,
        **({"overrides": list(overrides)} if overrides else {}),
        **({"adapt": dict(adapt)} if adapt is not None else {}),
    }


def make_preset(name: str, values: dict, overrides=(), adapt: dict | None = None) -> dict:
    """The stored form of a preset: `name`, the propagator config `values` without ``_target_``, the `overrides`
    applied to the named preset, and the test-time adaptation `adapt` (Adaptation fields) when the model adapts to
    each video by default (checked by `check_preset`)."""
    fields = {str(k): v for k, v in values.items() if k != "_target_"}
    return check_preset(
        {
            "name": str(name),
            "propagator": fields,
            "overrides": [str(o) for o in overrides],
            **({"adapt": dict(adapt)} if adapt else {}),
        },
        f"preset {name}",
    )


def stored_preset(ckpt: dict, source: str | os.PathLike = "checkpoint") -> dict | None:
    """The preset stored in a checkpoint's dict (``vidcolor.preset``: name, propagator values, overrides, adapt)
    or None when it stores none (older checkpoints); a malformed one is one InputError naming `source`."""
    meta = ckpt.get("vidcolor")
    if not isinstance(meta, dict) or meta.get(STORED_KEY) is None:
        return None
    return check_preset(meta[STORED_KEY], str(source))


# -- chosen ---------------------------------------------------------------------------------------------------------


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


def apply_key_overrides(values: dict, keys: list, cfg: DictConfig, group: str = GROUP) -> dict:
    """`values` with each ``<group>.KEY`` override of `keys` applied: its value as composed in `cfg`
    (``~KEY``: removed)."""
    conf = OmegaConf.create(values)
    for o in keys:
        rel = o.key_or_group[len(group) + 1 :]
        if o.is_delete():
            conf.pop(rel, None)
        else:
            OmegaConf.update(conf, rel, OmegaConf.select(cfg[group], rel), merge=False, force_add=True)
    return plain(conf)


Stored = tuple[dict | None, str | None]  # (the model's stored preset or None, its file or None)


def propagator_config(cfg: DictConfig, overrides: Sequence[str] | None, stored: Stored) -> Chosen:
    """The propagator config a command runs with (precedence: the module docstring). `overrides`: the command
    line (None: the running Hydra job's, `command_line_overrides`); `stored`: (preset, its file) of the model
    (`vidcolor.embedders.Embedder`'s, or `vidcolor.embedders.read_preset` without loading it)."""
    overrides = command_line_overrides(cfg) if overrides is None else list(overrides)
    choice, keys = split_overrides(overrides)
    composed = plain(cfg[GROUP])
    said = ", ".join(o.input_line for o in keys)  # e.g. "propagator.temperature=0.3"
    if choice is not None:
        return Chosen(composed, choice, "from the command line" + (f": {said}" if said else ""))
    extra = f"; {said} from the command line" if said else ""
    preset, source = stored
    if preset is None:
        stores_none = "; the model stores no preset" if source else ""
        return Chosen(composed, default_choice(), f"the config's default{stores_none}{extra}")
    values = apply_key_overrides({"_target_": composed["_target_"], **preset["propagator"]}, keys, cfg)
    name = " ".join([preset["name"], *preset.get("overrides", [])])
    return Chosen(values, name, f"stored in the model {source}{extra}")


def adapt_config(cfg: DictConfig, overrides: Sequence[str] | None, stored: Stored) -> tuple[dict, str]:
    """(the `vidcolor.adapt.Adaptation` fields a command runs with, where they come from), by the propagator's
    precedence: ``adapt=NAME`` on the command line: as composed; else the adaptation stored in the model's preset
    (``preset["adapt"]``) with the command line's ``adapt.KEY=VALUE`` on it; else the config's own ``adapt`` group
    (``none`` by default) with its overrides. A config without an ``adapt`` node: none."""
    if "adapt" not in cfg or cfg.adapt is None:
        return {"kind": "none"}, "the config has no adapt group"
    overrides = command_line_overrides(cfg) if overrides is None else list(overrides)
    choice, keys = split_overrides(overrides, "adapt")
    composed = plain(cfg.adapt)
    if choice is not None:
        return composed, "from the command line"
    preset, source = stored
    if preset is None or not preset.get("adapt"):
        return composed, "the config's default"
    return apply_key_overrides(dict(preset["adapt"]), keys, cfg, "adapt"), f"stored in the model {source}"


@dataclasses.dataclass(frozen=True)
class Preset:
    """What a `vidcolor.api.Model` tracks with when a call gives nothing, and why.

    propagator: the `vidcolor.propagate.Propagator` (None: a baseline, which propagates no embeddings);
    adaptation: the `vidcolor.adapt.Adaptation` (``NONE``: off); name: the preset's name (e.g. ``cpu_track``,
    ``identity baseline``); why: where it comes from (e.g. ``stored in the model assets/.../model.ckpt``);
    config: the propagator config as chosen (``_target_`` + fields: what summary.json records), None when the
    propagator was given as an object or a baseline has none.
    """

    propagator: Propagator | None
    adaptation: Adaptation
    name: str
    why: str = ""
    config: dict | None = None

    def describe(self) -> str:
        """One line: ``cpu_track (stored in the model ...)``; a baseline: its name."""
        return f"{self.name} ({self.why})" if self.why else self.name

    def __str__(self) -> str:
        return self.describe()


def baseline_preset(method: str) -> Preset:
    """The `Preset` of a baseline (``identity`` / ``flow``): no propagator, no adaptation."""
    from vidcolor.adapt import NONE

    return Preset(None, NONE, f"{method} baseline")


def choose(cfg: DictConfig, overrides: Sequence[str] | None, stored: Stored) -> Preset:
    """The `Preset` a command config runs with: the propagator of `propagator_config` (instantiated) and the
    adaptation of `adapt_config`, with one log line saying which propagator and why."""
    from hydra.utils import instantiate

    from vidcolor.adapt import as_adaptation

    chosen = propagator_config(cfg, overrides, stored)
    log.info("propagator: %s", chosen.describe())
    fields, _ = adapt_config(cfg, overrides, stored)
    return Preset(instantiate(chosen.config), as_adaptation(fields), chosen.name, chosen.why, chosen.config)


def compose_adaptation(name: str, overrides: Sequence[str] = ()) -> dict:
    """The `vidcolor.adapt.Adaptation` fields of conf/adapt/NAME.yaml composed by Hydra with `overrides`
    (``KEY=VALUE``; ``adapt.`` optional), checked."""
    from vidcolor.adapt import Adaptation

    keys = [o if str(o).startswith("adapt.") else f"adapt.{o}" for o in map(str, overrides)]
    composed = compose(
        None, [f"+adapt={name}", *keys], what=f"conf/adapt/{name}.yaml: cannot compose it with {list(overrides)}"
    )
    values = plain(composed.adapt)
    Adaptation(**values)
    return values


def compose_preset(name: str, overrides: Sequence[str] = (), adapt: dict | None = None) -> dict:
    """The stored form (`make_preset`) of conf/propagator/NAME.yaml composed by Hydra (its
    ``defaults`` chain) with `overrides` (``KEY=VALUE``, ``+KEY=VALUE``, ``~KEY``; ``propagator.`` optional), and
    the `adapt` fields (`vidcolor.adapt.Adaptation`) the model adapts with by default, if any."""
    rel = []
    for o in map(str, overrides):
        sign = o[:1] if o[:1] in ("+", "~") else ""
        body = o[len(sign) :]
        rel.append(sign + (body[len(GROUP) + 1 :] if body.startswith(GROUP + ".") else body))
    full = [f"{o[:1]}{GROUP}.{o[1:]}" if o[:1] in ("+", "~") else f"{GROUP}.{o}" for o in rel]
    values = compose(
        None, [f"+{GROUP}={name}", *full], what=f"conf/{GROUP}/{name}.yaml: cannot compose the preset with {rel}"
    )[GROUP]
    return make_preset(name, plain(values), rel, adapt)
