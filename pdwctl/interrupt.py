"""Ctrl-C for long computations that spend their time in compiled code.

A SIGINT raised inside a numba function surfaces as a SystemError, not KeyboardInterrupt,
so long loops install a handler that only records the request; they check it between units
of work (trials) and stop cleanly, keeping what they have.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class StopRequest:
    """Set by the first Ctrl-C; a second one interrupts at once."""

    def __init__(self) -> None:
        self.requested = False


# pool workers set this: the driver, not each of its workers, tells the user
quiet = False


@contextmanager
def graceful_interrupt(
    what: str = "stopping after the work in hand; Ctrl-C again to stop at once",
) -> Iterator[StopRequest]:
    """Within the block the first Ctrl-C sets ``requested`` and says ``what`` on stderr;
    a second raises KeyboardInterrupt."""
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if stop.requested:
            raise KeyboardInterrupt
        stop.requested = True
        if not quiet:
            sys.stderr.write(f"\npdwctl: {what}\n")
            sys.stderr.flush()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)
