"""A corpus of hostile experiment files (tests/data/hostile): each gets one clean line on
stderr naming the file, exit 1, and stays within 5 s of CPU time and 200 MB of memory.

The limits are the kernel's (RLIMIT_CPU, and the child's own peak resident memory, VmHWM),
not wall time, so a loaded machine does not fail the test.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

HOSTILE = Path(__file__).resolve().parent.parent / "data" / "hostile"
FILES = sorted(HOSTILE.glob("*.yaml"))
SWEEPS = sorted((HOSTILE.parent / "hostile-sweeps").glob("*.yaml"))
CPU_SECONDS = 5
MAX_RSS_MB = 200


# The child sets its own CPU limit and, on its way out, reports its peak memory (VmHWM of
# its own address space). The rusage of wait4 will not do: Linux counts the parent's resident
# pages copied at fork into the child's ru_maxrss, so a child of a large pytest process
# "peaks" at the size of pytest.
LAUNCHER = """
import os, resource, runpy, sys
resource.setrlimit(resource.RLIMIT_CPU, ({cpu}, {cpu}))
sys.argv = ["pdwctl", *sys.argv[1:]]
try:
    runpy.run_module("pdwctl", run_name="__main__", alter_sys=True)
finally:
    with open("/proc/self/status") as src, open(os.environ["PDWCTL_TEST_HWM"], "w") as out:
        out.write(src.read())
"""


def run_limited(args: list[str], tmp_path: Path) -> tuple[int, str, float]:
    """Run ``pdwctl args`` in a child under RLIMIT_CPU; (exit code, stderr, peak RSS in MB)."""
    hwm = tmp_path / "status"
    proc = subprocess.run(
        [sys.executable, "-c", LAUNCHER.format(cpu=CPU_SECONDS), *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "PDWCTL_TEST_HWM": str(hwm)},
    )
    peak = next(
        int(line.split()[1]) for line in hwm.read_text().splitlines() if line.startswith("VmHWM")
    )
    return proc.returncode, proc.stderr, peak / 1024


def test_the_corpus_covers_what_the_issue_names():
    names = {p.stem for p in FILES}
    for needed in ("nan_gravity", "alias_bomb", "self_alias", "deep_brackets", "zero_masses"):
        assert needed in names


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_a_hostile_file_gets_one_clean_line(path, tmp_path):
    code, err, rss = run_limited(["validate", str(path)], tmp_path)
    assert code == 1, err  # killed by RLIMIT_CPU would be −9/−24, a traceback 1 with many lines
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(str(path)), lines[0]
    assert "Traceback" not in err
    assert rss < MAX_RSS_MB, f"{rss:.0f} MB"


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_a_hostile_sweep_file_gets_one_clean_line_and_runs_nothing(path, tmp_path):
    out = tmp_path / "out"
    code, err, rss = run_limited(["sweep", str(path), "-o", str(out)], tmp_path)
    assert code == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(str(path)), lines[0]  # the sweep file, with its place
    assert not (out / "runs").exists()
    assert rss < MAX_RSS_MB, f"{rss:.0f} MB"
