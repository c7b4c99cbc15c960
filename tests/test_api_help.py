"""`help(vidcolor.Model.track)` names argument types (VideoLike, MasksLike, ...): each is defined where the help
points (the module docstring of vidcolor.api, "Argument types")."""

from __future__ import annotations

import inspect
import pydoc
import re

import vidcolor
import vidcolor.api as api

NAMED = {"VideoLike", "MaskLike", "MasksLike", "PointsLike", "PropagatorLike", "AdaptLike"}


def rendered(obj) -> str:
    return pydoc.render_doc(obj, renderer=pydoc.plaintext)


def test_every_argument_type_is_defined_in_the_module_doc():
    aliases = {name for name in vars(api) if name.endswith("Like") and not name.startswith("_")}
    assert aliases == NAMED
    section = api.__doc__[api.__doc__.index("Argument types") : api.__doc__.index("Conventions:")]
    for name in aliases:
        assert f"- ``{name}``: " in section, name
    assert all(f"``{name}``" in rendered(api) for name in aliases)  # help(vidcolor.api) shows them


def test_help_of_each_call_points_to_the_types_it_names():
    functions = [vidcolor.load] + [
        getattr(vidcolor.Model, name) for name in vars(vidcolor.Model) if not name.startswith("_")
    ]
    used = set()
    for function in functions:
        if not (inspect.isfunction(function) or inspect.ismethod(function)):
            continue
        text = rendered(function)
        names = set(re.findall(r"\b[A-Z]\w*Like\b", text)) - {"PathLike"}  # os.PathLike is Python's
        assert names <= NAMED, (function.__name__, names - NAMED)
        if names:
            assert "Argument types" in text and "help(vidcolor.api)" in text, function.__name__
        used |= names
    assert used | {"MaskLike"} == NAMED  # MaskLike: in MasksLike
    assert {"VideoLike", "MasksLike", "PropagatorLike", "AdaptLike"} <= set(
        re.findall(r"\w+Like", rendered(vidcolor.Model.track))
    )
