"""Saving checkpoints during training (Lightning's side): atomically beside the target, a failed save one line
naming the file and the space it needed, and a ModelCheckpoint with a role in its state key. Reading them is
`vidcolor.checkpoint`'s."""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO

from vidcolor.errors import InputError
from vidcolor.io.atomic import atomic_path, remove_stale


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's local save goes through a temp file in the system temp dir and `shutil.move`, which turns
    into a non-atomic copy when that dir is another filesystem (e.g. /tmp vs a shared run dir). Save beside
    the target and `os.replace` instead, so a killed run never leaves a half-written last.ckpt."""

    def save_checkpoint(self, checkpoint, path, storage_options=None) -> None:
        """A save that fails for a reason of the disk (full, gone) is one InputError naming the file and the space
        it needed; the previous file under `path` is left whole. A killed run's temporary of the same checkpoint
        (``.last.tmp-<pid>.ckpt``, its process gone) is removed first."""
        remove_stale(path)
        with atomic_path(path) as tmp:
            try:
                torch.save(checkpoint, tmp)
            except (OSError, RuntimeError) as err:
                if isinstance(err, RuntimeError) and not is_write_failure(err):
                    raise
                raise save_failure(Path(path), checkpoint, err) from None


# torch's zip writer reports a failed write (a full disk among them) as a RuntimeError with one of these
WRITE_FAILURE_MARKS = ("inline_container", "PytorchStreamWriter", "file write failed", "unexpected pos")


def is_write_failure(err: BaseException) -> bool:
    """True for the RuntimeError torch.save raises when the file cannot be written (or an OSError under it)."""
    chain = [err, err.__cause__, err.__context__]
    return any(isinstance(e, OSError) for e in chain) or any(m in str(err) for m in WRITE_FAILURE_MARKS)


class _ByteCounter:
    """A write-only file object that keeps only the number of bytes written (the size of a save, no disk)."""

    def __init__(self):
        self.size = 0

    def write(self, data) -> int:
        self.size += len(data)
        return len(data)

    def flush(self) -> None:
        pass


def saved_size(obj) -> int:
    """Bytes `torch.save(obj)` writes (serialized to a counter, nothing kept)."""
    counter = _ByteCounter()
    torch.save(obj, counter)
    return counter.size


def save_failure(path: Path, checkpoint, err: BaseException) -> InputError:
    """One line for a checkpoint save that failed: the file, the space it needed and the space free there."""
    try:
        needed = saved_size(checkpoint)
    except Exception:  # noqa: BLE001 - the size is only for the message
        needed = None
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        free = None
    full = (isinstance(err, OSError) and err.errno == errno.ENOSPC) or (
        needed is not None and free is not None and free < needed
    )
    reason = (
        "No space left on device"
        if full
        else (err.strerror if isinstance(err, OSError) and err.strerror else "write failed")
    )
    space = (
        ""
        if needed is None
        else f": it needs {needed / 2**20:.1f} MiB"
        + ("" if free is None else f", {free / 2**20:.1f} MiB are free there")
    )
    kept = f" (the previous {path.name} is kept)" if path.exists() else ""
    return InputError(
        f"{path}: cannot save the checkpoint ({reason}){space}{kept}; free space or give another "
        "run folder (hydra.run.dir=...)"
    )


class RoleCheckpoint(ModelCheckpoint):
    """Lightning's ModelCheckpoint with a `role` ("last", "snapshots") in its state key: two of them with the same
    ``every_n_train_steps`` otherwise share one key, and Lightning refuses to start."""

    def __init__(self, role: str, **kwargs):
        super().__init__(**kwargs)
        self.role = str(role)

    @property
    def state_key(self) -> str:
        return self._generate_state_key(
            role=self.role,
            monitor=self.monitor,
            mode=self.mode,
            every_n_train_steps=self._every_n_train_steps,
            every_n_epochs=self._every_n_epochs,
            train_time_interval=self._train_time_interval,
        )
