"""Each kernel compiled once across processes (``pdwctl.walker.compile_lock``): processes
that miss the disk cache together compile it once, a process that finds it cached never
waits for a lock, and a failed compile lets go of its lock."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import pytest

from pdwctl.walker import compile_lock

KERNELS = '''
import sys
import time
from pathlib import Path

import numpy as np

from pdwctl.walker import compiled


@compiled
def helper(x):
    s = 0.0
    for i in range(x.size):
        s += x[i] * x[i]
    return s


@compiled
def work(x):
    return helper(x) + 1.0


@compiled
def broken(x):
    return x.no_such_attribute


def main(folder, me, together):
    """Wait until ``together`` processes are ready, then call ``work`` at once."""
    folder = Path(folder)
    (folder / f"ready-{me}").touch()
    while len(list(folder.glob("ready-*"))) < together:
        time.sleep(0.001)
    value = work(np.arange(3.0))
    misses = [sum(f.stats.cache_misses.values()) for f in (work, helper)]
    print(value, *misses)
'''


@pytest.fixture
def kernels(tmp_path):
    """A module of kernels in a folder of its own, and a cold compile cache for it."""
    (tmp_path / "kernels.py").write_text(textwrap.dedent(KERNELS))
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
        "PDWCTL_CACHE_DIR": str(tmp_path / "cache"),
    }
    return tmp_path, env


def start(folder: Path, env: dict[str, str], me: int, together: int) -> subprocess.Popen:
    code = f"import kernels; kernels.main({str(folder)!r}, {me}, {together})"
    return subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True
    )


def output(run: subprocess.Popen) -> list[str]:
    """What ``run`` printed, split; killed if it has not ended in 300 s (waiting for a lock)."""
    try:
        return run.communicate(timeout=300)[0].split()
    except subprocess.TimeoutExpired:
        run.kill()
        run.communicate()
        raise


def test_processes_that_miss_the_cache_together_compile_each_kernel_once(kernels):
    """Three processes call the same uncompiled kernel at the same moment (a barrier of
    files): one compiles it and its callee, the others wait and load what it saved."""
    folder, env = kernels
    runs = [start(folder, env, me, 3) for me in range(3)]
    said = [output(run) for run in runs]
    assert all(run.returncode == 0 for run in runs)
    assert {s[0] for s in said} == {"6.0"}
    assert sum(int(s[1]) for s in said) == 1, said  # work compiled once
    assert sum(int(s[2]) for s in said) == 1, said  # and helper, inside it


def test_a_process_that_finds_a_kernel_cached_takes_no_lock(kernels):
    """Another process holding the kernel's lock (compiling it, say) does not hold up one
    that can load it: the cache is looked in before the lock is taken."""
    folder, env = kernels
    first = start(folder, env, 0, 1)
    assert output(first)[1:] == ["1", "1"]
    (index,) = (folder / "cache").rglob("kernels.work-*.nbi")
    with open(f"{index}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        (folder / "ready-0").unlink()
        second = start(folder, env, 0, 1)
        said = output(second)  # a hang here: it waited
    assert said == ["6.0", "0", "0"]


def test_a_failed_compile_lets_go_of_its_lock(kernels, monkeypatch):
    """A typing error saves nothing; the lock its miss took is given back."""
    folder, _ = kernels
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(folder / "cache"))
    monkeypatch.syspath_prepend(str(folder))
    try:
        import kernels

        with pytest.raises(numba.core.errors.TypingError):
            kernels.broken(1.0)
    finally:
        sys.modules.pop("kernels", None)
    assert compile_lock.held() == {}
    assert list((folder / "cache").rglob("kernels.broken-*.lock"))  # the lock was taken
