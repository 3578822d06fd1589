"""The physics: parameters, kinematics, eq. 5 dynamics, eq. 6 impacts, terrain, the hybrid step.

The compiled functions are cached on disk by numba. Numba keys a cache entry on its own
source file only, so a caller cached before a callee in another module changed would keep
the old callee compiled in. The cache directory is therefore named after a hash of every
source in the folders that hold compiled code (walker/, learning/, policy/): any edit there compiles
afresh. Inside it, each source folder's entries are
filed under the folder's path in the package, not on disk, so that a checkout and an
installed copy of the same sources share them.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba.core.caching import UserProvidedCacheLocator

from .runtime import settings

_HERE = Path(__file__).resolve().parent
# the folders that hold compiled code (tests/cli/test_layout.py checks that no other does):
# numba stamps a cached function by its own file only, so a caller cached before a callee
# in another file changed would keep the old callee compiled in; every source in these
# folders goes into the cache's name, and any edit there compiles afresh
COMPILED_FOLDERS = ("walker", "learning", "policy")


def _sources() -> list[Path]:
    return sorted(p for d in COMPILED_FOLDERS for p in (_HERE.parent / d).rglob("*.py"))


def _cache_dir() -> Path:
    h = hashlib.sha256(numba.__version__.encode())
    for path in _sources():
        h.update(path.relative_to(_HERE.parent).as_posix().encode())
        h.update(path.read_bytes())
    return settings().cache_root / f"numba-{h.hexdigest()[:16]}"


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(_cache_dir())


class _PackageCacheLocator(UserProvidedCacheLocator):
    """numba's locator for a CACHE_DIR, with each source folder's cache named after its path
    inside the package (``walker_<sha1 of "pdwctl/walker">``) instead of its absolute path:
    a checkout and an installed copy of the same sources then share one compile cache. numba
    stamps every entry with its source file's content hash, and the cache directory is named
    after a hash of the physics sources (above), so a shared entry is never stale."""

    @classmethod
    def get_suitable_cache_subpath(cls, py_file: str) -> str:
        return _cache_subpath(Path(py_file)) or super().get_suitable_cache_subpath(py_file)


def _cache_subpath(py_file: Path) -> str | None:
    try:
        inside = py_file.resolve().parent.relative_to(_HERE.parent.parent)
    except ValueError:  # not one of pdwctl's files (a test's or a benchmark's)
        return None
    return f"{inside.name}_{hashlib.sha1(inside.as_posix().encode()).hexdigest()}"


if not os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
    numba.config.CACHE_LOCATOR_CLASSES = f"{__name__}._PackageCacheLocator"

# How every compiled function here is compiled: cached on disk (above), and with NumPy's
# error model, so a division by zero gives inf or nan, as in NumPy, where Python's model
# would raise. The integrator meets a non-finite error estimate by shrinking the step, and
# fails the phase if that does not help; the checks Python's model puts on every division
# cost 8 % of the step (benchmarks/bench_step.py, the paper's robot).
compiled = numba.njit(cache=True, error_model="numpy")
# the same, releasing the GIL while it runs: for kernels that Python runs in two threads at
# once on the two halves of their rows (``simulate.Expansion``)
compiled_nogil = numba.njit(cache=True, error_model="numpy", nogil=True)


# a cold cache's first run, 2 cores (README, Speed; measured 2026-12-21: 30, 43 and 44 s)
COMPILE_SECONDS = {"simulate": 30, "learn-gait": 40, "train-fal": 40}


def cache_is_cold() -> bool:
    """Nothing compiled yet for these sources and this numba: the next run compiles first.
    Each source folder's cache is ``<folder name>_<sha1 of its path in the package>``
    (``_PackageCacheLocator``), shared by a checkout and an installed copy."""
    sub = _cache_subpath(_HERE / "model.py") or ""
    return not any((Path(numba.config.CACHE_DIR) / sub).glob("*.nbi"))
