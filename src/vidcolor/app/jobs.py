"""One tracking job at a time per app, the others waiting their turn, each cancellable by the page that started it.

`Runner.run(owner, work)` waits for the app's one slot (jobs queue in arrival order), then runs `work(check)` in the
calling thread; `check()` (which `work` calls between frames) raises `Cancelled` once `Runner.cancel(owner)` was
asked. A job that does not call back (points tracking, whose frames are one array) is stopped by raising
`Cancelled` in its thread at its next Python step. A job waiting for the slot is dropped when cancelled.
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Callable
from typing import TypeVar

from vidcolor.errors import InputError

T = TypeVar("T")


class Cancelled(Exception):
    """The job was cancelled from the page."""


class Runner:
    def __init__(self):
        self._slot = threading.Lock()  # the one running job
        self._state = threading.Lock()  # guards the dicts below
        self._cancel: dict[str, threading.Event] = {}  # owner -> its job's cancel flag (waiting or running)
        self._thread: dict[str, int] = {}  # owner -> the thread running its job
        self._waiting = 0

    @property
    def waiting(self) -> int:
        """Jobs waiting for the slot."""
        return self._waiting

    def busy(self) -> bool:
        return self._slot.locked()

    def run(self, owner: str, work: Callable[[Callable[[], None]], T], poll_sec: float = 0.2) -> T:
        """Run `work(check)` when the slot is free; raises Cancelled if cancelled before or while it runs."""
        flag = threading.Event()
        with self._state:
            if owner in self._cancel:
                raise InputError("this page already has a job running or waiting; wait for it or cancel it")
            self._cancel[owner] = flag
            self._waiting += 1
        try:
            while not self._slot.acquire(timeout=poll_sec):
                if flag.is_set():
                    raise Cancelled("cancelled before it started")
        except BaseException:
            with self._state:
                self._cancel.pop(owner, None)
                self._waiting -= 1
            raise
        try:
            with self._state:
                self._waiting -= 1
                self._thread[owner] = threading.get_ident()

            def check() -> None:
                if flag.is_set():
                    raise Cancelled("cancelled")

            check()
            return work(check)
        finally:
            self._finish(owner)
            self._slot.release()

    def cancel(self, owner: str) -> bool:
        """Ask `owner`'s job to stop (True if it had one)."""
        with self._state:
            flag, thread = self._cancel.get(owner), self._thread.get(owner)
            if flag is None:
                return False
            flag.set()
            if thread is not None:  # running: also stop it where it does not call check()
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread), ctypes.py_object(Cancelled))
        return True

    def _finish(self, owner: str) -> None:
        """Forget the owner's job and drop a stop that came too late to matter (the job has ended)."""
        while True:
            try:
                with self._state:
                    self._cancel.pop(owner, None)
                    self._thread.pop(owner, None)
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(threading.get_ident()), None)
                return
            except Cancelled:  # raised in this thread by a cancel() that came as the job ended
                continue
