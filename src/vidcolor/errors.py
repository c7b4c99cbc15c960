"""User-facing errors: one line that names the file and says what to do. The CLI prints them without a traceback."""

from __future__ import annotations

SHOWN_MAX = 240  # characters of a path shown in a message; a longer one is cut in the middle


def shown(path) -> str:
    """`path` as a message shows it: whole, or for a very long one its ends and its length."""
    text = str(path)
    return text if len(text) <= SHOWN_MAX else f"{text[:120]}...{text[-80:]} ({len(text)} characters)"


def first_line(err: BaseException, limit: int | None = None) -> str:
    """The first line of an exception's message (at most `limit` characters), or its type's name when the
    message is empty: what a one-line error quotes of a library's own exception."""
    text = str(err).strip()
    line = text.splitlines()[0] if text else type(err).__name__
    return line[:limit] if limit else line


class VidcolorError(Exception):
    """Base class of errors caused by input (files, shapes, configs), not by a bug."""


class InputError(VidcolorError):
    """A file or argument is missing, unreadable, or of the wrong size/mode."""


class WriteError(InputError):
    """An output cannot be written for a reason of the machine (disk full, permissions, a read-only folder), not
    of the input: a batch that wrote nothing because of it fails as a whole."""


class CheckpointError(VidcolorError):
    """A checkpoint is missing, unreadable or lacks what inference needs."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a long command; its text (optional) says how to go on. The CLI prints one line, exit 130."""
