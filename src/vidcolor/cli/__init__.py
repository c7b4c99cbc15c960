"""Thin Hydra entry points: parse config, call library code, nothing else."""

from vidcolor.resources import conf_dir, repo_root, shipped_model

# The configs: the package data of a wheel install, else conf/ at the repository root (vidcolor.resources).
CONF_DIR = conf_dir()
PROG: str | None = None  # "vidcolor <command>" when started through `vidcolor` (cli/main.py sets it)


def user_errors(fn):
    """Wrap a Hydra task function: a VidcolorError becomes one line on stderr and exit status 2 (no traceback).

    Hydra would otherwise print its own traceback for any exception raised inside the task function; an input error
    raised while Hydra instantiates a config (e.g. a propagator with temperature -1) is unwrapped the same way.
    """
    import functools
    import sys

    from vidcolor.errors import VidcolorError

    from hydra.errors import InstantiationException

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (VidcolorError, InstantiationException) as err:
            cause = err if isinstance(err, VidcolorError) else err.__cause__
            if not isinstance(cause, VidcolorError):  # a bug or a config typo: Hydra's own report
                raise
            print(f"{PROG or sys.argv[0]}: error: {cause}", file=sys.stderr)
            sys.exit(2)

    return wrapper


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    # ${repo_root:} -> the repository root, whatever the current directory (configs name data relative to it); an
    # installed package outside a checkout: the current directory
    if not OmegaConf.has_resolver("repo_root"):
        OmegaConf.register_new_resolver("repo_root", repo_root)
    # ${shipped_model:} -> the shipped checkpoint: package data, else the checkout's assets/models/ (paths.default_model)
    if not OmegaConf.has_resolver("shipped_model"):
        OmegaConf.register_new_resolver("shipped_model", shipped_model)


_register_resolvers()
