"""Where Hydra meets the command line and the disk before a task function runs: the two checks that turn Hydra's
own tracebacks into one line (through `vidcolor.cli.one_line_errors`).

- `check_overrides(argv)`: an override Hydra's grammar cannot lex (a path with non-ASCII letters, e.g.
  ``video=/data/vidéo.mp4``) is one InputError showing the quoting that works (``'video="/data/vidéo.mp4"'``).
- `RunDirCheck` (a Hydra callback, conf/hydra/default.yaml): the run folder (``hydra.run.dir``, or
  ``hydra.sweep.dir`` of a multirun) is made and checked writable before Hydra's own mkdir, so that a folder that
  cannot be made (under a file, a name too long, read-only) is one line naming it, exit status 2; a missing
  mandatory value the folder is made of (``out=???``) is one line naming the key; a folder that is, lies inside
  or holds an input (``video=``, ``mask=``, ``points=``, ``src=``) is one line too (`io.atomic.check_apart`).
"""

# Function-local imports: Hydra's override parser only when an override is checked (the dispatcher calls this before
# any command loads).

from __future__ import annotations

import re

from hydra.experimental.callback import Callback

from vidcolor.errors import InputError


def quoted(override: str) -> tuple[str, str] | None:
    """(`override` with its value quoted as Hydra's grammar takes it, the shell argument that passes it):
    ``key="value"`` and ``'key="value"'``; None for a value holding both kinds of quote."""
    key, _, value = override.partition("=")
    if '"' not in value:
        return f'{key}="{value}"', f"'{key}=\"{value}\"'"
    if "'" not in value:
        return f"{key}='{value}'", f"\"{key}='{value}'\""
    return None


def check_overrides(argv: list[str]) -> None:
    """Raise one InputError for the first ``key=value`` argument with non-ASCII letters that Hydra's override
    grammar rejects but takes quoted, showing that quoting; other arguments are left to Hydra's own message."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    parser = OverridesParser.create()
    for arg in argv:
        if arg.startswith("-") or "=" not in arg or arg.isascii():
            continue  # Hydra's flags (-m, --cfg job, ...) and their values; ASCII typos: Hydra's message
        try:
            parser.parse_overrides([arg])
            continue
        except OverrideParseException:
            fixed = quoted(arg)
        if fixed is None:
            continue
        try:
            parser.parse_overrides([fixed[0]])
        except OverrideParseException:
            continue  # not a quoting problem
        raise InputError(
            f"{arg}: Hydra's override grammar cannot read non-ASCII letters unquoted; quote the value: {fixed[1]}"
        )


INPUT_KEYS = ("video", "mask", "points", "src")  # what a run folder must not be, lie inside or hold (check_apart)
MISSING = re.compile(r"Missing mandatory value: ([\w.]+)")


class RunDirCheck(Callback):
    """Make and check the run folder before Hydra does (see the module docstring)."""

    def on_run_start(self, config, **kwargs) -> None:
        self.check(config, "hydra.run.dir")

    def on_multirun_start(self, config, **kwargs) -> None:
        self.check(config, "hydra.sweep.dir")

    @staticmethod
    def check(config, key: str) -> None:
        from omegaconf import OmegaConf
        from omegaconf.errors import InterpolationToMissingValueError, MissingMandatoryValue

        from vidcolor.cli import one_line_errors
        from vidcolor.io.atomic import check_apart, writable_dir

        with one_line_errors():
            try:
                folder = OmegaConf.select(config, key)
            except (MissingMandatoryValue, InterpolationToMissingValueError) as err:
                found = MISSING.search(str(err))
                name = found.group(1) if found else key
                raise InputError(f"{name}=??? is required: give {name}=... on the command line") from None
            if folder is not None:
                inputs = {k: RunDirCheck.value(config, k) for k in INPUT_KEYS}
                same = str(RunDirCheck.value(config, "out")) == str(folder)
                check_apart(str(folder), inputs, "out" if same else key)  # before Hydra writes .hydra/ there
                writable_dir(str(folder))

    @staticmethod
    def value(config, key: str):
        """`key`'s value, or None when it is absent or cannot be resolved yet (``${hydra:runtime...}`` before the
        run; a value the task reports itself)."""
        from omegaconf import OmegaConf
        from omegaconf.errors import OmegaConfBaseException

        try:
            return OmegaConf.select(config, key, default=None)
        except OmegaConfBaseException:
            return None
