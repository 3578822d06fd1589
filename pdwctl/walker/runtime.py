"""The runtime knobs pdwctl reads from its environment, read in this one place:

- ``PDWCTL_CACHE_DIR``: where compiled code is cached (numba's cache, the C firmware's host
  build); else ``$XDG_CACHE_HOME/pdwctl``, else ``~/.cache/pdwctl``.
- ``PDWCTL_EXPAND_THREADS=1``: expand a walk's record in one thread (a pool's workers set it
  for themselves, ``keep_to_one_thread``: their siblings have the other cores).

It sits at the bottom of the package (walker/ reads it, and nothing here imports pdwctl).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

CACHE_DIR = "PDWCTL_CACHE_DIR"
EXPAND_THREADS = "PDWCTL_EXPAND_THREADS"


@dataclass(frozen=True)
class Runtime:
    cache_root: Path  # compiled code goes in folders below it
    one_thread: bool  # PDWCTL_EXPAND_THREADS=1

    @classmethod
    def from_environment(cls, env: Mapping[str, str] = os.environ) -> Runtime:
        given = env.get(CACHE_DIR)
        if given:
            root = Path(given)
        else:
            xdg = env.get("XDG_CACHE_HOME")
            root = (Path(xdg) if xdg else Path.home() / ".cache") / "pdwctl"
        return cls(root, env.get(EXPAND_THREADS) == "1")


def settings() -> Runtime:
    """The knobs as the environment says now (a worker sets one after its start)."""
    return Runtime.from_environment()


def keep_to_one_thread() -> None:
    """This process expands in one thread (unless the environment already says otherwise)."""
    os.environ.setdefault(EXPAND_THREADS, "1")
