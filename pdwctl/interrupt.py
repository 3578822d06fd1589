"""Ctrl-C, SIGTERM and SIGHUP for long computations that spend their time in compiled code.

A SIGINT raised inside a numba function surfaces as a SystemError, not KeyboardInterrupt,
so long loops install a handler that only records the request; they check it between units
of work (trials) and stop cleanly, keeping what they have. SIGTERM (``kill``, a batch
system's end of allotted time) and SIGHUP (a closed terminal or SSH session) are the same
request: every command keeps what SIGINT keeps. The exit status names the signal, 128 + its
number by the shell's convention: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP
(``exit_status``). Outside the long loops (``terminate_as_interrupt``) SIGTERM and SIGHUP
raise KeyboardInterrupt as SIGINT does, so a file being written is left whole or not at all.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any


class StopRequest:
    """Set by the first Ctrl-C; a second one interrupts at once. In a pool worker it is also
    set by the driver's request (``become_worker``)."""

    def __init__(self) -> None:
        self._requested = False

    @property
    def requested(self) -> bool:
        return self._requested or worker_stop_requested()

    @requested.setter
    def requested(self, value: bool) -> None:
        self._requested = value


# pool workers: the driver decides what a stop signal does, and tells the user
_worker = False
_worker_signalled = False
_driver_stop: Any = None  # the driver's request to stop after the work in hand (an Event)

STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
received: int | None = None  # the last stop signal this process got


def exit_status() -> int:
    """The exit status of a command that a signal stopped: 128 + its number (130 for SIGINT
    when none was recorded, as for a KeyboardInterrupt raised in a test)."""
    return 128 + int(received if received is not None else signal.SIGINT)


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    global received
    received = signum
    raise KeyboardInterrupt


def terminate_as_interrupt() -> None:
    """SIGTERM and SIGHUP raise KeyboardInterrupt, as SIGINT does by default (the command
    line's entry point, and pool workers): the same cleanup, recorded for ``exit_status``.
    A SIGHUP that the parent ignored (nohup) stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in STOP_SIGNALS:
        if sig != signal.SIGINT and _ours(sig):
            signal.signal(sig, _raise_interrupt)


def become_worker(driver_stop: Any) -> None:
    """This process is a pool worker (its initializer): a stop signal of its own, like the
    driver's ``driver_stop`` event, only asks it to stop after the trial in hand; it never
    raises, and the worker says nothing. The driver alone kills its workers."""
    global _worker, _driver_stop
    _worker, _driver_stop = True, driver_stop

    def asked(signum: int, frame: FrameType | None) -> None:
        global received, _worker_signalled
        received, _worker_signalled = signum, True

    for sig in STOP_SIGNALS:
        if _ours(sig):
            signal.signal(sig, asked)


def worker_stop_requested() -> bool:
    """In a pool worker: whether the driver (or a signal to this worker) asked it to stop."""
    if not _worker:
        return False
    return _worker_signalled or (_driver_stop is not None and _driver_stop.is_set())


def _ours(sig: int) -> bool:
    """Whether pdwctl handles ``sig``: always SIGINT and SIGTERM; SIGHUP unless the process
    was started with it ignored (nohup), which is a request to outlive the terminal."""
    sighup = getattr(signal, "SIGHUP", None)
    return not (sig == sighup and signal.getsignal(sig) == signal.SIG_IGN)


@contextmanager
def graceful_interrupt(
    what: str = "stopping after the work in hand; Ctrl-C again to stop at once",
    on_stop: Callable[[], None] | None = None,
) -> Iterator[StopRequest]:
    """Within the block the first stop signal (Ctrl-C, SIGTERM, SIGHUP) sets ``requested``,
    calls ``on_stop`` (from the signal handler: it must only set flags) and says ``what`` on
    stderr; a second raises KeyboardInterrupt."""
    stop = StopRequest()
    if _worker or threading.current_thread() is not threading.main_thread():
        yield stop  # a worker's stop comes from its driver (become_worker)
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        global received
        received = signum
        if stop.requested:
            raise KeyboardInterrupt
        stop.requested = True
        if on_stop is not None:
            on_stop()
        name = "" if signum == signal.SIGINT else f" ({signal.Signals(signum).name})"
        sys.stderr.write(f"\npdwctl{name}: {what}\n")
        sys.stderr.flush()

    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS if _ours(s)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
