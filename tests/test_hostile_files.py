"""A corpus of hostile experiment files (tests/data/hostile): each gets one clean line on
stderr naming the file, exit 1, and stays within 5 s of CPU time and 200 MB of memory.

The limits are the kernel's (RLIMIT_CPU, and the child's own peak RSS from wait4), not wall
time, so a loaded machine does not fail the test.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

HOSTILE = Path(__file__).parent / "data" / "hostile"
FILES = sorted(HOSTILE.glob("*.yaml"))
SWEEPS = sorted((HOSTILE.parent / "hostile-sweeps").glob("*.yaml"))
CPU_SECONDS = 5
MAX_RSS_MB = 200


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS))


def run_limited(args: list[str], tmp_path: Path) -> tuple[int, str, float]:
    """Run ``pdwctl args`` in a child under RLIMIT_CPU; (exit code, stderr, peak RSS in MB)."""
    out, err = tmp_path / "stdout", tmp_path / "stderr"
    with out.open("wb") as o, err.open("wb") as e:
        proc = subprocess.Popen(
            [sys.executable, "-m", "pdwctl", *args],
            stdout=o,
            stderr=e,
            preexec_fn=_limited,
            cwd=tmp_path,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, err.read_text(errors="replace"), usage.ru_maxrss / 1024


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
