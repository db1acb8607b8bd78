"""Interruptions: SIGTERM handled as Ctrl-C is, and the exit status of each.

Python turns SIGINT (Ctrl-C) into :class:`KeyboardInterrupt`; SIGTERM, by default, ends the
process at once, with no chance to write what a run has done. Inside
:func:`terminate_as_interrupt` SIGTERM raises :class:`Terminated`, a ``KeyboardInterrupt``, so
that one ``except KeyboardInterrupt`` handles both. The command line exits 130 after SIGINT and
143 after SIGTERM (128 + the signal's number, as shells report them).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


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
