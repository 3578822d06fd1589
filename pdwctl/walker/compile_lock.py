"""Each kernel compiled once across processes, not once in each.

On a cold cache, processes that start together (a sweep's workers, the test suite's
workers and the pdwctl processes its tests start) would each compile the same kernels at
the same time: numba looks in the disk cache, misses, and compiles, so that every process
pays the whole compile and they share the cores while they do. Here a miss takes a lock
named after the function's cache index (``<index>.lock``, ``flock``) and looks again once it
holds it: a process that waited for another's compile loads the result. A hit takes no lock,
so a process that only loads never waits behind a compile, and a compile of one function
never waits behind another's. The lock is held from the miss until the compiled code is
saved, or the compile fails.

Nested compiles (a caller's type inference compiles its callees) take their callees' locks
inside the caller's. Call graphs have no cycles, so neither do the waits: a process that
holds a callee's lock only ever waits for that callee's own callees. Within a process each
lock counts how often it is held. Where ``flock`` is missing (Windows) or the lock file
cannot be made, compiles go on without it, as numba's do.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from numba.core.caching import FunctionCache
from numba.core.dispatcher import Dispatcher

try:
    import fcntl
except ImportError:  # not POSIX: no lock, numba's own behaviour
    fcntl = None  # type: ignore[assignment]

# lock file -> [times held by this process, its descriptor]
_held: dict[str, list[int]] = {}


def _acquire(path: str) -> bool:
    """Hold ``path``'s lock (again, if this process holds it); False if it cannot be made."""
    if path in _held:
        _held[path][0] += 1
        return True
    if fcntl is None:
        return False
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        return False
    fcntl.flock(fd, fcntl.LOCK_EX)  # waits while another process compiles this function
    _held[path] = [1, fd]
    return True


def _release(path: str) -> None:
    entry = _held.get(path)
    if entry is None:
        return
    entry[0] -= 1
    if entry[0] == 0:
        del _held[path]
        fcntl.flock(entry[1], fcntl.LOCK_UN)
        os.close(entry[1])


def held() -> dict[str, int]:
    """The locks this process holds, and how many times each."""
    return {path: entry[0] for path, entry in _held.items()}


class SharedCompileCache(FunctionCache):
    """numba's disk cache of one function, whose miss waits for another process compiling
    the same function and then looks again (the module's docstring)."""

    def _lock_path(self) -> str:
        return self._cache_file._index_path + ".lock"

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        data = super().load_overload(sig, target_context)
        if data is not None or not self._enabled:
            return data
        try:
            self._impl.locator.ensure_cache_path()
        except OSError:
            return None
        if not _acquire(self._lock_path()):
            return None
        data = super().load_overload(sig, target_context)  # saved while this one waited?
        if data is not None:
            _release(self._lock_path())
        return data  # None: this process compiles, holding the lock until save_overload

    def save_overload(self, sig: Any, data: Any) -> None:
        try:
            super().save_overload(sig, data)
        finally:
            _release(self._lock_path())


def share_compiles(dispatcher: Any) -> Any:
    """``dispatcher`` (a numba ``njit(cache=True)`` function) with a ``SharedCompileCache``;
    anything else (a plain function, with NUMBA_DISABLE_JIT) as it is."""
    if not isinstance(dispatcher, Dispatcher) or not isinstance(dispatcher._cache, FunctionCache):
        return dispatcher
    dispatcher._cache = SharedCompileCache(dispatcher.py_func)
    dispatcher.compile = _releasing_on_error(dispatcher.compile)
    return dispatcher


def _releasing_on_error(compile: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """``compile``, letting go of the locks it took if it raises: a compile that fails (a
    typing error, or numba asking for literal arguments and compiling again) saves nothing,
    and its lock would otherwise be held until the process ends."""

    def locked_compile(sig: Any) -> Any:
        before = held()
        try:
            return compile(sig)
        except BaseException:
            for path, times in held().items():
                for _ in range(times - before.get(path, 0)):
                    _release(path)
            raise

    return locked_compile
