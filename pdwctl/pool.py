"""Local process pools whose workers do not outlive the process that started them.

A ProcessPoolExecutor worker waits for work for ever: when its driver is killed (SIGKILL, a
crash) it stays behind, holding its memory. On Linux each worker asks the kernel for SIGTERM
when its parent dies (prctl PR_SET_PDEATHSIG); elsewhere the pool is a plain one.
"""

from __future__ import annotations

import os
import signal
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    from . import interrupt

    interrupt.quiet = True  # the driver says what a Ctrl-C does, not each worker
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: nothing to ask for
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A local pool of ``workers`` processes that end when this process does."""
    return ProcessPoolExecutor(
        max_workers=workers, initializer=_die_with_parent, initargs=(os.getpid(),)
    )
