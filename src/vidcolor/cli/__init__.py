"""Thin Hydra entry points: parse config, call library code, nothing else."""

# Function-local imports: Hydra and the errors only when a command runs (the dispatcher imports this package first).

import contextlib
import functools
import sys

from vidcolor.config import CONF_DIR  # the configs (package data) and their resolvers, registered on import
from vidcolor.errors import Interrupted, VidcolorError
from vidcolor.options import check_values

PROG: str | None = None  # "vidcolor <command>" when started through `vidcolor` (cli/main.py sets it)


INTERRUPTED = "interrupted; rerun to resume"  # what Ctrl-C prints when the command has nothing more to say


@contextlib.contextmanager
def one_line_errors():
    """The one place input errors and Ctrl-C become one stderr line: a VidcolorError (also one raised while Hydra
    instantiates a config, e.g. a propagator with temperature -1) -> ``<prog>: error: <text>``, exit status 2;
    KeyboardInterrupt -> ``<prog>: interrupted; rerun to resume`` (an `Interrupted`'s own text), exit status 130;
    a value whose ``${...}`` names no config key (a file name holding ``${x}``) -> one line saying how to escape it
    (`escape_hint`), exit status 2. Anything else (a bug, a config typo) goes on as it came."""
    from hydra.errors import InstantiationException
    from omegaconf.errors import InterpolationKeyError, UnsupportedInterpolationType

    try:
        yield
    except (InterpolationKeyError, UnsupportedInterpolationType) as err:
        print(f"{PROG or sys.argv[0]}: error: {escape_hint(err)}", file=sys.stderr, flush=True)
        sys.exit(2)
    except (VidcolorError, InstantiationException) as err:
        cause = err if isinstance(err, VidcolorError) else err.__cause__
        if not isinstance(cause, VidcolorError):  # a bug or a config typo: Hydra's own report
            raise
        print(f"{PROG or sys.argv[0]}: error: {cause}", file=sys.stderr, flush=True)
        sys.exit(2)
    except KeyboardInterrupt as err:
        text = str(err) if isinstance(err, Interrupted) and str(err) else INTERRUPTED
        print(f"{PROG or sys.argv[0]}: {text}", file=sys.stderr, flush=True)
        sys.exit(130)


def escape_hint(err) -> str:
    """One line for a value OmegaConf read as an interpolation that resolves to nothing: the key, what it tried,
    and the escape that keeps a literal ``${`` (``\\${``)."""
    key = getattr(err, "full_key", None) or "a value"
    what = str(getattr(err, "msg", None) or err).strip().splitlines()[0]
    return (
        f"{key}: {what}: a ${{...}} in a value is read as an interpolation; to keep a literal ${{ (a file name), "
        f"escape it as \\${{, e.g. '{key}=/data/clip\\${{x}}.mp4'"
    )


def user_errors(fn):
    """Wrap a task function in `one_line_errors` (Hydra would otherwise print its own traceback)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with one_line_errors():
            return fn(*args, **kwargs)

    return wrapper


def hydra_command(task, config_name: str):
    """A command's Hydra entry point: ``task(cfg)`` with the config `config_name` of CONF_DIR, its input errors as
    one line (`one_line_errors`), its shared option values checked first (`vidcolor.options.check_values`); returns
    what `task` returns (the training loss, for a sweeper). Hydra names the
    job, and so its run folder and log, after `task`'s module, as it would a ``@hydra.main`` function there."""
    import hydra

    @functools.wraps(task)
    def main(cfg):
        with one_line_errors():
            check_values(cfg)  # the shared options (max_frames, folder_fps, num_colors, ...) before any work
            return task(cfg)

    return hydra.main(version_base="1.3", config_path=CONF_DIR, config_name=config_name)(main)
