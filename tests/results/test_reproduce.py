"""`pdwctl reproduce --quick`: the pipeline through the sweep runner, REPORT.md filled, run as a
user runs it: from a regular install of the wheel, outside the source tree."""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import h5py
from conftest import ROOT

from pdwctl.reproduce import report_is_filled


def test_quick_reproduction_from_an_installed_wheel_fills_every_row(tmp_path):
    """Build the wheel, install it (without -e) into a fresh venv that borrows this one's
    dependencies, and run the quick reproduction from a folder outside the tree. (One run
    serves both: the report's rows and the installed copy finding its bundled experiments.)"""
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path), str(ROOT)],
        check=True,
    )
    (wheel,) = tmp_path.glob("pdwctl-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run(
        [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # dependencies from this environment; pdwctl itself only from the wheel
    Path(site, "_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([py, "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    pdwctl = str(venv / "bin" / "pdwctl")

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [pdwctl, *args], cwd=work, env=env, capture_output=True, text=True, timeout=1800
        )

    where = subprocess.run(
        [py, "-c", "import pdwctl; print(pdwctl.__file__)"],
        cwd=work,
        env=env,
        text=True,
        capture_output=True,
        check=True,
    ).stdout
    assert where.startswith(site)
    sim = run("simulate", "paper-flat")
    assert sim.returncode == 0, sim.stderr
    assert sim.stdout.startswith("15 steps")
    with h5py.File(work / "results" / "paper-flat-simulation.h5") as f:
        assert "source_commit" not in f.attrs  # an installed copy is no checkout
    # the installed copy shares this checkout's compile cache: its folders are named after
    # their paths in the package, not on disk
    from pdwctl.walker import numba  # the numba whose cache directory pdwctl.walker set

    cache = Path(numba.config.CACHE_DIR)
    own = "walker_" + hashlib.sha1(str(Path(site, "pdwctl", "walker")).encode()).hexdigest()
    assert (cache / ("walker_" + hashlib.sha1(b"pdwctl/walker").hexdigest())).is_dir()
    assert not (cache / own).exists()

    # one pool worker: two would each compile at once whatever the cache lacks
    rep = run("reproduce", "--quick", "--workers", "1", "-o", "repro")
    assert rep.returncode == 0, rep.stderr
    out = work / "repro"
    text = (out / "REPORT.md").read_text()
    assert report_is_filled(text)
    for claim in (
        "Q(λ) finds a stable gait",
        "FAL learns to walk",
        "−4/+2 cm floor",
        "FAL where it can",
    ):
        assert claim in text
    for line in text.splitlines():
        if line.startswith("!["):
            target = line[line.index("(") + 1 : line.index(")")]
            assert (out / target).exists(), target
    assert "nan" not in text.split("## Figures")[0]
    # it is not silent while it works: each stage says it starts and counts its runs
    for stage in ("learn-gait: ", "train-fal: ", "evaluate: ", "search bounds: "):
        assert stage in rep.stderr, stage
    assert "learn-gait: 3/3 runs" in rep.stderr  # QUICK: three learn-gait seeds
    # and says how long a stage has left at its pace (it gave no ETA over minutes)
    assert re.search(r"learn-gait: [12]/3 runs, about \d+ (min \d\d )?s left", rep.stderr)


def test_a_stage_says_how_long_it_has_left_at_its_pace():
    from pdwctl.reproduce import time_left

    assert time_left(30.0, 3, 10) == ", about 1 min 10 s left"
    assert time_left(9.6, 2, 5) == ", about 14 s left"
    assert time_left(5.0, 5, 5) == "" and time_left(0.0, 0, 5) == ""


def test_report_check_spots_an_empty_row():
    text = "| claim | the paper | pdwctl |\n| --- | --- | --- |\n" + "| a | b | c |\n" * 3
    assert not report_is_filled(text + "| d | e |  |\n")
    assert report_is_filled(text + "| d | e | f |\n")


def test_reproduce_writes_into_no_tracked_file_unless_asked():
    """A plain `pdwctl reproduce` in a checkout must not rewrite the committed report: its
    default folders hold no file git tracks (results/reproduction/ is written only with
    `-o results/reproduction`)."""
    import pytest

    from pdwctl.app.flows import reproduction_folder

    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    for quick in (False, True):
        folder = reproduction_folder(quick)
        tracked = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "--", str(folder)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        assert tracked == "", f"{folder} holds tracked files"
    committed = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "--", "results/reproduction/REPORT.md"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert committed.strip() == "results/reproduction/REPORT.md"  # the check can fail
