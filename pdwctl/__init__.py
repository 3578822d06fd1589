"""pdwctl: simulate, teach and deploy quasi-passive dynamic walking robots.

The names below are loaded on first use (PEP 562), so ``import pdwctl`` (and ``pdwctl
--help``) does not pay for numba, scipy and the physics.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "Gait": "analysis",
    "find_gait": "analysis",
    "step_map": "analysis",
    "Experiment": "config",
    "load_experiment": "config",
    "parse_experiment": "config",
    "ConfigError": "errors",
    "MissingExtraError": "errors",
    "NoGaitError": "errors",
    "PdwctlError": "errors",
    "ResultFileError": "errors",
    "Engine": "walker.engine",
    "Walk": "walker.engine",
    "expand": "walker.record",
    "simulate": "walker.engine",
}

__all__ = sorted([*_LAZY, "__version__"])


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
