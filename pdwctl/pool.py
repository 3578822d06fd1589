"""Local process pools whose workers do not outlive the process that started them.

A ProcessPoolExecutor worker waits for work for ever: when its driver is killed (SIGKILL, a
crash) it stays behind, holding its memory. On Linux each worker asks the kernel for SIGKILL
when its parent dies (prctl PR_SET_PDEATHSIG): nothing is left to take its results, and a
worker takes SIGTERM as Ctrl-C, finishing the work in hand. Elsewhere the pool is a plain
one. Where
there are several workers, each keeps to one thread (PDWCTL_EXPAND_THREADS=1).
"""

from __future__ import annotations

import os
import signal
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1


def _start_worker(parent: int, workers: int) -> None:
    from . import interrupt

    interrupt.quiet = True  # the driver says what a Ctrl-C does, not each worker
    interrupt.terminate_as_interrupt()  # SIGTERM and SIGHUP to the group: as Ctrl-C
    if workers > 1:  # the sibling workers have the other cores: no helper threads
        os.environ.setdefault("PDWCTL_EXPAND_THREADS", "1")
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: nothing to ask for
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A local pool of ``workers`` processes that end when this process does."""
    return ProcessPoolExecutor(
        max_workers=workers, initializer=_start_worker, initargs=(os.getpid(), workers)
    )
