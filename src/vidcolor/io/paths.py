"""THE path check of every path a user gives (``video=``, ``mask=``, ``points=``, ``ckpt=``, ``results=``,
``data.root=``, ``davis.root=``, ...): `input_path` is called by each reader before it touches the file system, so
that a path the system cannot look up (a name too long, a folder that cannot be searched, a NUL byte) is one
InputError naming it, not an OSError traceback from deep inside."""

from __future__ import annotations

import os
from pathlib import Path

from vidcolor.errors import InputError, shown


def input_path(path: str | os.PathLike) -> Path:
    """`path` as a Path, checked that the system can look it up (its name not too long, its folders searchable):
    else one InputError naming it. A path that merely does not exist passes (the readers say so)."""
    try:
        path = Path(path)
    except TypeError:
        raise InputError(f"{path!r}: not a path; give a file or folder name") from None
    try:
        path.stat()
    except (FileNotFoundError, NotADirectoryError):
        pass
    except OSError as err:
        raise InputError(
            f"{shown(path)}: cannot be looked up ({err.strerror or type(err).__name__}); give a "
            "shorter or accessible path"
        ) from None
    except ValueError as err:  # an embedded NUL byte
        raise InputError(f"{shown(path)}: not a valid path ({err})") from None
    return path
