"""Every writer meets a full disk at one boundary (``files.replacing``): a one-line error
naming the file, exit 8, the old file kept, no temporary left.

The disk is made "full" by the operating system, not by patching pdwctl: the command runs
under RLIMIT_FSIZE, so a write past the limit fails with EFBIG as a write to a full disk fails
with ENOSPC (SIGXFSZ ignored, as a shell's ``ulimit -f`` user would meet it). Before, export,
``show --config``, plot and sweep ended in exit 70, and ``emulate --flash`` died at the first
erase and left a ``.part``.
"""

from __future__ import annotations

import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import EXPERIMENTS, ROOT
from signals import child_defaults
from typer.testing import CliRunner

from pdwctl.cli import app

PAPER = str(EXPERIMENTS / "paper-flat.yaml")


def limited(limit: int):
    """A preexec_fn: files may not grow past ``limit`` bytes in the child."""

    def apply() -> None:
        child_defaults()
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def pdwctl(*args: str, limit: int) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdwctl", "-q", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        preexec_fn=limited(limit),
        timeout=600,
    )


@pytest.fixture(scope="module")
def gait(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("gait") / "gait.h5"
    assert CliRunner().invoke(app, ["find-gait", PAPER, "-o", str(out)]).exit_code == 0
    return out


def _one_line_naming(proc: subprocess.CompletedProcess, target: Path) -> None:
    assert proc.returncode == 8, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(str(target)), proc.stderr
    assert "File too large" in lines[0] and "Traceback" not in proc.stderr


@pytest.mark.parametrize("command", ["export", "show --config", "plot", "simulate"])
def test_a_write_that_meets_a_full_disk_keeps_the_old_file(tmp_path, gait, command):
    out = tmp_path / {"export": "a.pdwc", "show --config": "a.yaml", "plot": "figs"}.get(
        command, "a.h5"
    )
    args = {
        "export": ["export", str(gait), "-o", str(out)],
        "show --config": ["show", str(gait), "--config", str(out)],
        "plot": ["plot", str(gait), "-o", str(out)],
        "simulate": ["simulate", PAPER, "--steps", "3", "-o", str(out)],
    }[command]
    target = out / "limit_cycle.png" if command == "plot" else out
    if command == "plot":
        out.mkdir()
    else:
        out.write_bytes(b"the old file")
    proc = pdwctl(*args, limit=200)
    _one_line_naming(proc, target)
    if command == "plot":
        assert list(out.iterdir()) == []
    else:
        assert out.read_bytes() == b"the old file"
        assert list(tmp_path.iterdir()) == [out]  # no temporary left


def test_a_sweep_on_a_full_disk_says_so_for_each_run_and_its_summary(tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"name: s\nexperiment: {PAPER}\ncommand: simulate\naxes:\n  seed: [0, 1]\n")
    out = tmp_path / "out"
    proc = pdwctl("sweep", str(sweep), "-o", str(out), "--workers", "1", limit=200)
    assert proc.returncode == 8, proc.stderr  # the runs failed, and so did the summary
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith(f"{out / 'summary.csv'}: could not write it (File too large)")
    runs = [line for line in lines if line.startswith("run ")]
    assert len(runs) == 2 and all("failed: " + str(out / "runs") in line for line in runs)
    assert not [p for p in out.rglob("*") if ".part" in p.name]


def test_an_emulators_flash_on_a_full_disk_answers_flash_err(tmp_path, gait):
    """The device answers FLASH_ERR (status 4), as a flash routine that fails; the host says
    so (exit 13); the flash file keeps what it held, and no .part is left."""
    from pdwctl.deploy.host import Host, open_port

    image = tmp_path / "a.pdwc"
    assert CliRunner().invoke(app, ["export", str(gait), "-o", str(image)]).exit_code == 0
    link, flash = tmp_path / "tty", tmp_path / "flash.bin"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pdwctl", "emulate", "--link", str(link), "--flash", str(flash)],
        cwd=ROOT,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=limited(4096),  # less than the two sectors the file holds
    )
    try:
        while not link.exists() and proc.poll() is None:
            time.sleep(0.05)
        port = open_port(str(link), 115200, 1.0)
        try:
            with pytest.raises(Exception, match="FLASH_ERR to BEGIN") as refused:
                Host(port).flash(image.read_bytes())
            assert refused.value.exit_code == 13
            assert Host(port).hello()["active"] == 0xFF  # still answering
        finally:
            port.close()
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "FLASH_ERR" in err and "Traceback" not in err
    assert not flash.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["a.pdwc"]
