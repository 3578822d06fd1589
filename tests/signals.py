"""Real processes and real signals: start a pdwctl command with its stderr on a pseudo-
terminal (so its progress bar draws), wait until the bar shows the work itself has begun,
then signal it. No sleeps: the marker is the synchronisation."""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def child_defaults() -> None:
    """A preexec_fn: the stop signals at their defaults in the child (a test run under nohup
    or xdist must not pass its ignored ones on)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def signal_when(
    args: list[str],
    marker: bytes,
    signals: list[int],
    then: tuple[bytes, list[int]] | None = None,
    cwd: Path = ROOT,
    limit: float = 600,
) -> tuple[int, str, str]:
    """Run ``pdwctl args``; once ``marker`` shows on its stderr, send ``signals``, and once
    ``then``'s marker shows after that, its signals (two Ctrl-C sent back to back would
    arrive as one). Returns (exit code, stdout, stderr as the terminal got it). ``limit``
    only ends a hung child; nothing depends on how fast it runs."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pdwctl", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=slave,
        env={**os.environ, "COLUMNS": "120", "TERM": "xterm"},
        preexec_fn=child_defaults,
    )
    os.close(slave)
    seen, mark = b"", 0
    steps = [(marker, signals)] + ([then] if then else [])
    out_chunks = []
    try:
        while True:
            ready, _, _ = select.select([master, proc.stdout], [], [], limit)
            if not ready:
                raise TimeoutError(f"pdwctl {' '.join(args)}: no output for {limit} s")
            if proc.stdout in ready:
                chunk = os.read(proc.stdout.fileno(), 65536)
                out_chunks.append(chunk)
            if master in ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the child closed the terminal: it has ended
                    chunk = b""
                seen += chunk
                if steps and steps[0][0] in seen[mark:]:
                    mark = seen.index(steps[0][0], mark) + len(steps[0][0])
                    for sig in steps.pop(0)[1]:
                        proc.send_signal(sig)
                if not chunk:
                    break
        rest = proc.stdout.read()
        out_chunks.append(rest)
        proc.wait(timeout=limit)
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return (
        proc.returncode,
        b"".join(out_chunks).decode(errors="replace"),
        seen.decode(errors="replace"),
    )


SIGINT = signal.SIGINT
