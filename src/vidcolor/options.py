"""Option values checked at the edge (the commands and the API), one rule each: a bad value is one `InputError`
naming the option, the value as given and what is allowed, before any work; below the edge the code assumes
valid values. Standard library only.

- `number(name, value, ...)`: an int or float (never a bool or a string), with bounds;
- `integer(name, value, ...)`: an int, with bounds (`frame_limit` in io/video.py is ``integer("max_frames", v,
  minimum=1, none=True)``);
- `choice(name, value, allowed)`: one of a few names;
- `check_values(values)`: the options shared by the commands and the API by name (`RULES`: max_frames, folder_fps,
  num_colors, clip_len, ...), each by its one rule: every command's config (`cli.hydra_command`) and every API
  call's arguments pass it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable

from vidcolor.errors import InputError


def _bounds(minimum, above, maximum) -> str:
    parts = [
        f">= {minimum}" if minimum is not None else "",
        f"> {above}" if above is not None else "",
        f"<= {maximum}" if maximum is not None else "",
    ]
    return " and ".join(p for p in parts if p)


def _refuse(name: str, value, what: str, none: bool):
    shown = repr(value) if isinstance(value, str) else value
    raise InputError(f"{name}={shown}: must be {what}{' (or null)' if none else ''}")


def number(
    name: str,
    value,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
    none: bool = False,
) -> float | int | None:
    """`value` if it is a finite int or float within the bounds (None too when `none`), else one InputError."""
    bounds = _bounds(minimum, above, maximum)
    what = f"a number{' ' + bounds if bounds else ''}"
    if value is None and none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        _refuse(name, value, what, none)
    if (
        (minimum is not None and value < minimum)
        or (above is not None and value <= above)
        or (maximum is not None and value > maximum)
    ):
        _refuse(name, value, what, none)
    return value


def integer(
    name: str, value, *, minimum: int | None = None, maximum: int | None = None, none: bool = False
) -> int | None:
    """`value` if it is an int within the bounds (None too when `none`), else one InputError."""
    bounds = _bounds(minimum, None, maximum)
    what = f"an integer{' ' + bounds if bounds else ''}"
    if value is None and none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):  # numpy integers pass
        _refuse(name, value, what, none)
    value = int(value)
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        _refuse(name, value, what, none)
    return value


def choice(name: str, value, allowed: Iterable, none: bool = False):
    """`value` if it is one of `allowed` (None too when `none`), else one InputError listing them."""
    allowed = list(allowed)
    if (value is None and none) or (value is not None and not isinstance(value, bool) and value in allowed):
        return value
    raise InputError(
        f"{name}={value!r}: not known; choose one of {', '.join(map(str, allowed))}{' (or null)' if none else ''}"
    )


# The options every command and the API share, by name: THE rule of each (`check_values`).
RULES = {
    "max_frames": lambda v: integer("max_frames", v, minimum=1, none=True),
    "folder_fps": lambda v: number("folder_fps", v, above=0),
    "num_colors": lambda v: integer("num_colors", v, minimum=1),
    "clip_len": lambda v: integer("clip_len", v, minimum=1),
    "max_side": lambda v: integer("max_side", v, minimum=8, none=True),
    "strip_columns": lambda v: integer("strip_columns", v, minimum=1),
    "trail": lambda v: integer("trail", v, minimum=0),
    "random_seed": lambda v: integer("random_seed", v, minimum=0),
    "seed": lambda v: integer("seed", v, minimum=0),
    "workers": lambda v: integer("workers", v, minimum=1, none=True),
}


def check_values(values) -> None:
    """Check every option of `values` (a command's config, or a mapping of an API call's arguments) that `RULES`
    names, before any work: the first bad one is one InputError."""
    for key, rule in RULES.items():
        if key in values:
            rule(values[key])
