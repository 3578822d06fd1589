"""Where work runs: local process pools, a Dask cluster, and the one interrupt contract for
work spread over them.

A ProcessPoolExecutor worker waits for work for ever: when its driver is killed (SIGKILL, a
crash) it stays behind, holding its memory. On Linux each worker asks the kernel for SIGKILL
when its parent dies (prctl PR_SET_PDEATHSIG). Where there are several workers, each keeps to
one thread (PDWCTL_EXPAND_THREADS=1).

The interrupt contract (``gather``), for every command that spreads work over a pool:

- Workers never act on a stop signal themselves. A Ctrl-C in a terminal reaches the whole
  process group, a ``kill`` only the driver; either way the driver decides. A worker's own
  signal only asks it to stop after its work in hand, as the driver's request does.
- The first stop signal cancels the work not yet started, asks the workers to stop after the
  trial in hand (a shared event that the trial loops check), and waits only for the runs in
  hand; they come back marked interrupted. The caller writes what is done and says how to
  resume.
- A second one kills the workers and raises KeyboardInterrupt at once.

On a Dask cluster the same holds, except that a run in hand on a remote worker runs to its
end (nothing reaches a remote worker's trial loop).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    wait,
)
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from typing import Any

from . import interrupt

PR_SET_PDEATHSIG = 1
POLL_S = 0.2  # how often the driver looks at a stop request while it waits for runs
KILL_JOIN_S = 1.0  # at most this long for a killed pool's manager thread to wind up


def _start_worker(parent: int, workers: int, stop_event: Any) -> None:
    interrupt.become_worker(stop_event)
    if workers > 1:  # the sibling workers have the other cores: no helper threads
        from .walker.runtime import keep_to_one_thread

        keep_to_one_thread()
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: nothing to ask for
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


class LocalPool(ProcessPoolExecutor):
    """A local pool of processes that end when this process does, and that the driver can
    ask to stop after their work in hand (``stop_after_work_in_hand``) or kill."""

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context()
        self.stop_event = context.Event()
        super().__init__(
            max_workers=workers,
            mp_context=context,
            initializer=_start_worker,
            initargs=(os.getpid(), workers, self.stop_event),
        )

    def stop_after_work_in_hand(self) -> None:
        self.stop_event.set()

    def kill(self) -> None:
        """End every worker now (a second Ctrl-C): nothing of theirs is waited for. The
        pool's manager thread, which then finds its workers gone, is given a moment to close
        its pipes: left to close them while the interpreter exits, it races
        concurrent.futures' exit hook, which then prints a traceback (CPython 3.11)."""
        for proc in list((getattr(self, "_processes", None) or {}).values()):
            with suppress(OSError, ValueError, AttributeError):  # already gone
                proc.kill()
        manager = getattr(self, "_executor_manager_thread", None)
        self.shutdown(wait=False, cancel_futures=True)
        if manager is not None:
            manager.join(KILL_JOIN_S)


def make_executor(workers: int, scheduler: str | None) -> tuple[Executor, Any]:
    """A local process pool, or a Dask cluster's executor (returns the client to close)."""
    if scheduler is None:
        return LocalPool(workers), None
    try:
        from distributed import Client
    except ImportError:
        from .errors import MissingExtraError

        raise MissingExtraError(
            "--scheduler needs dask.distributed: pip install 'pdwctl[cluster]'"
        ) from None
    from .errors import SchedulerError

    try:
        client = Client(scheduler)
    except ValueError as exc:  # distributed's word for an address it cannot parse
        raise SchedulerError(
            f"--scheduler {scheduler}: not an address ({exc}); e.g. tcp://host:8786"
        ) from None
    except OSError as exc:  # nothing answered within distributed's connect timeout
        raise SchedulerError(
            f"--scheduler {scheduler}: no scheduler answers ({exc}); "
            "is `dask scheduler` running there?"
        ) from None
    return client.get_executor(), client


@contextmanager
def executor(workers: int, scheduler: str | None = None) -> Iterator[Executor]:
    """``make_executor`` for the length of a command, closed when it ends: normally, with a
    wait; by KeyboardInterrupt (a second Ctrl-C), at once, workers killed; by any other
    exception (an error, a pipeline a stop cut short), with queued work dropped and only
    the work in hand waited for (after ``gather`` there is none). No Ctrl-C waits for work
    nobody will read."""
    ex, client = make_executor(workers, scheduler)
    try:
        yield ex
    except KeyboardInterrupt:  # a second Ctrl-C, or one outside gather: at once
        _drop(ex)
        raise
    except BaseException:  # an error, or a pipeline a stop cut short: nothing more to start
        _cancel(ex)
        raise
    else:
        ex.shutdown(wait=True)
    finally:
        if client is not None:
            client.close()


def _cancel(ex: Executor) -> None:
    """Shut ``ex`` down with its queued work dropped, waiting only for work in hand (after
    gather there is none)."""
    if isinstance(ex, ProcessPoolExecutor | ThreadPoolExecutor):
        ex.shutdown(wait=True, cancel_futures=True)
    else:
        ex.shutdown(wait=False)


def _drop(ex: Executor) -> None:
    """End ``ex`` without waiting: a local pool's workers killed; a Dask executor's futures
    cancelled (its shutdown without a wait does that, and takes no cancel_futures)."""
    if isinstance(ex, LocalPool):
        ex.kill()
    elif isinstance(ex, ProcessPoolExecutor | ThreadPoolExecutor):
        ex.shutdown(wait=False, cancel_futures=True)
    else:
        ex.shutdown(wait=False)


class StoppedError(Exception):
    """A stop signal cut a pipeline short after its work in hand (its finished parts are
    kept); the command says how to resume."""


class NotStarted:
    """What a task returns when the stop came before it began (it was already queued to a
    worker, so it could not be cancelled)."""


def _guarded(fn: Callable[..., Any], *args: Any) -> Any:
    if interrupt.worker_stop_requested():
        return NotStarted()
    return fn(*args)


@dataclass
class Gathered:
    """What ``gather`` brought back: a finished future per call that ran (in call order of
    the calls that ran), the indices of those that never started, and whether a stop
    signal cut the work short."""

    done: dict[int, Future] = field(default_factory=dict)
    not_started: list[int] = field(default_factory=list)
    stopped: bool = False


STOPPING = (
    "stopping: queued work cancelled, waiting for the runs in hand; Ctrl-C again to stop at once"
)


def gather(
    ex: Executor,
    calls: Sequence[tuple[Callable[..., Any], tuple]],
    on_done: Callable[[int, Future], None] | None = None,
    what: str = STOPPING,
) -> Gathered:
    """Run ``calls`` (each a function and its arguments) on ``ex`` under the interrupt
    contract; ``on_done(i, future)`` hears each as it finishes (``future.result()`` gives
    its result or raises its error). A second stop signal kills the work and raises
    KeyboardInterrupt."""
    out = Gathered()
    # the workers hear of a stop at once (an event: safe in a signal handler), not at the
    # driver's next look
    tell = ex.stop_after_work_in_hand if isinstance(ex, LocalPool) else None
    with interrupt.graceful_interrupt(what, tell) as stop:
        futures = {ex.submit(_guarded, fn, *args): i for i, (fn, args) in enumerate(calls)}
        pending = set(futures)
        try:
            while pending:
                finished, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=futures.__getitem__):
                    i = futures[fut]
                    if fut.cancelled() or _not_started(fut):
                        out.not_started.append(i)
                        continue
                    out.done[i] = fut
                    if on_done is not None:
                        on_done(i, fut)
                if stop.requested and not out.stopped:
                    out.stopped = True
                    for fut in pending:
                        fut.cancel()
        except KeyboardInterrupt:
            _drop(ex)
            raise
    out.not_started.sort()
    out.stopped = out.stopped or bool(out.not_started)  # only a stop keeps a call from starting
    return out


def _not_started(fut: Future) -> bool:
    return fut.exception() is None and isinstance(fut.result(), NotStarted)
