"""The training loader's order and position: an epoch sampler whose clips depend on (seed, key) only, the
workers' start, and a DataLoader whose position is saved in the checkpoint (an exact resume, also under DDP)."""

from __future__ import annotations

import random
from collections.abc import Iterator

import numpy as np
import torch
from torch.utils.data import DataLoader, Sampler

from vidcolor.errors import InputError


class EpochSampler(Sampler[int]):
    """Yields clip keys ``epoch * num_clips + i``: a clip's randomness depends only on (seed, key), so clips are the
    same whatever the number of workers, and differ between epochs.

    The sampler counts its own position: each pass yields the rest of the current epoch and moves to the next.
    `seek` sets it (a resume: `ResumableLoader.load_state_dict`). It has no ``set_epoch``: after a resume from a
    checkpoint written at an epoch's last batch Lightning's epoch number lags the clips' epoch by one, and its
    ``set_epoch`` would replay an epoch. Under DDP (torch.distributed initialised when a pass starts) rank r of W
    takes keys ``r, r + W, ...`` of each epoch, ``num_clips // W`` of them (the trainer runs with
    ``use_distributed_sampler=False``: the sampler shards itself, so its position is one number on every rank).
    """

    def __init__(self, num_clips: int, epoch: int = 0):
        self.num_clips, self.epoch, self.offset = int(num_clips), int(epoch), 0

    @staticmethod
    def _shard() -> tuple[int, int]:
        dist = torch.distributed
        if dist.is_available() and dist.is_initialized():
            return dist.get_rank(), dist.get_world_size()
        return 0, 1

    def seek(self, epoch: int, offset: int = 0) -> None:
        """Start the next pass at epoch `epoch`, skipping the first `offset` keys of this rank's share."""
        self.epoch, self.offset = int(epoch), int(offset)

    def __len__(self) -> int:
        return self.num_clips // self._shard()[1]

    def __iter__(self) -> Iterator[int]:
        rank, world = self._shard()
        epoch, offset = self.epoch, self.offset
        self.epoch, self.offset = epoch + 1, 0
        keys = range(epoch * self.num_clips + rank, (epoch + 1) * self.num_clips, world)[: len(self)]
        return iter(keys[offset:])


def worker_init(worker_id: int) -> None:
    """A DataLoader worker's start: one torch thread (workers already run in parallel) and global RNGs seeded from
    the worker seed (PyTorch's base seed, drawn anew whenever workers start: each epoch, or once with persistent
    workers, + worker id). Clip sampling itself does not use global RNGs, so the clips are the same either way.
    Kept here, beside the dataset, so that a spawned worker imports no more than the data code.

    cv2.setNumThreads is NOT called here: in a worker forked after the parent used OpenCV it deadlocks.
    """
    torch.set_num_threads(1)
    seed = torch.utils.data.get_worker_info().seed
    np.random.seed(seed % 2**32)
    random.seed(seed)


class ResumableLoader(DataLoader):
    """A DataLoader over an `EpochSampler` whose position is part of the checkpoint: Lightning stores
    `state_dict()` with its loops and, on resume, calls `load_state_dict` before iterating and then expects only the
    rest of the epoch, which the sampler yields. The position is ``batches_done()`` training batches (the trainer's
    ``global_step`` x gradient accumulation: exact whatever the loader has prefetched); every epoch has ``len(self)``
    batches (``drop_last``), so it maps to (epoch, offset) alone. Without a trainer (``batches_done`` None or
    returning None) the state is the start of the sampler's next epoch. A checkpoint without loader state (written
    before the loader was resumable) is positioned from ``batches_done()`` when the first pass starts."""

    def __init__(self, *args, batches_done=None, **kwargs):
        super().__init__(*args, **kwargs)
        if not isinstance(self.sampler, EpochSampler):
            raise TypeError(f"ResumableLoader needs an EpochSampler, got {type(self.sampler).__name__}")
        self.batches_done = batches_done
        self._positioned = False  # set by load_state_dict or by the first pass

    def _done(self) -> int | None:
        return self.batches_done() if self.batches_done is not None else None

    def __iter__(self):
        if not self._positioned:
            self._positioned = True
            if done := self._done():  # resumed, but no loader state in the checkpoint
                self.sampler.seek(*self._position(done))
        return super().__iter__()

    def _position(self, done: int) -> tuple[int, int]:
        epoch, batches = divmod(int(done), len(self))
        return epoch, batches * self.batch_size

    def state_dict(self) -> dict[str, int]:
        done = self._done()
        done = self.sampler.epoch * len(self) if done is None else done
        return {"batches_done": int(done), "batches_per_epoch": len(self), "batch_size": int(self.batch_size)}

    def load_state_dict(self, state: dict) -> None:
        if (state.get("batches_per_epoch"), state.get("batch_size")) != (len(self), self.batch_size):
            raise InputError(
                f"resume: the checkpoint's loader had {state.get('batches_per_epoch')} batches of "
                f"{state.get('batch_size')} per epoch, this run has {len(self)} of {self.batch_size}; "
                "resume with the same data.clips_per_epoch, data.batch_size and number of processes"
            )
        self.sampler.seek(*self._position(state["batches_done"]))
        self._positioned = True
