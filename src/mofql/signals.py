"""Interruptions: SIGTERM handled as Ctrl-C is, and the exit status of each.

Python turns SIGINT (Ctrl-C) into :class:`KeyboardInterrupt`; SIGTERM, by default, ends the
process at once, with no chance to write what a run has done. Inside
:func:`terminate_as_interrupt` SIGTERM raises :class:`Terminated`, a ``KeyboardInterrupt``, so
that one ``except KeyboardInterrupt`` handles both. The command line exits 130 after SIGINT and
143 after SIGTERM (128 + the signal's number, as shells report them). :func:`holding_signals`
keeps either from landing inside a stretch that must finish whole (an epoch's bookkeeping).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any


class Terminated(KeyboardInterrupt):
    """Raised by SIGTERM inside :func:`terminate_as_interrupt`."""


def exit_status(exc: BaseException) -> int:
    """The exit status an interruption ends the process with."""
    return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; elsewhere, and
    where Python cannot install handlers, a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def interrupted_message(exc: BaseException, default: str = "interrupted") -> str:
    """What an interruption says: the message it was raised with, or ``default``."""
    return str(exc) if str(exc) else default


class HeldSignals:
    """Marks the stretches of code that SIGINT and SIGTERM must not cut in two.

    ``with held:`` blocks nest; a signal arriving inside one is recorded and delivered when the
    outermost block ends, to the Python handler that was in place before
    :func:`holding_signals` (so a held Ctrl-C still raises ``KeyboardInterrupt``). Outside the
    blocks signals are delivered at once.
    """

    def __init__(self) -> None:
        self.depth = 0
        self.pending: list[int] = []
        self.previous: dict[int, Callable[[int, FrameType | None], Any]] = {}

    def __enter__(self) -> HeldSignals:
        self.depth += 1
        return self

    def __exit__(self, *exc: object) -> None:
        self.depth -= 1
        if self.depth == 0 and self.pending:
            signums, self.pending = self.pending, []
            for signum in signums:
                self.deliver(signum, None)

    def handle(self, signum: int, frame: FrameType | None) -> None:
        if self.depth > 0:
            self.pending.append(signum)
            return
        self.deliver(signum, frame)

    def deliver(self, signum: int, frame: FrameType | None) -> None:
        self.previous[signum](signum, frame)


@contextmanager
def holding_signals() -> Iterator[HeldSignals]:
    """Within the block, SIGINT and SIGTERM wait for the end of any ``with held:`` stretch of
    the :class:`HeldSignals` it yields. Only a signal with a Python handler is held: one left
    at its default (SIGTERM in a sweep's worker: the end of the process) or ignored acts at
    once as before, since nothing then runs that could see half a record; outside the main
    thread nothing is held."""
    held = HeldSignals()
    if threading.current_thread() is not threading.main_thread():
        yield held
        return
    for signum in (signal.SIGINT, signal.SIGTERM):
        previous = signal.getsignal(signum)
        if callable(previous):
            held.previous[signum] = previous
            signal.signal(signum, held.handle)
    try:
        yield held
    finally:
        for number, handler in held.previous.items():
            signal.signal(number, handler)
