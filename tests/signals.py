"""Real processes and real signals: start a pdwctl command with its stderr on a pseudo-
terminal (so its progress bar draws), wait until the bar shows the work itself has begun,
then signal it. No sleeps: the marker is the synchronisation."""

from __future__ import annotations

import os
import pty
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ANSI = re.compile(rb"\x1b\[[0-9;?]*[A-Za-z]")  # colour and cursor codes of the progress bars


def child_defaults() -> None:
    """A preexec_fn: the stop signals at their defaults in the child (a test run under nohup
    or xdist must not pass its ignored ones on)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def signal_when(
    args: list[str],
    marker: bytes | re.Pattern[bytes],
    signals: list[int],
    then: tuple[bytes | re.Pattern[bytes], list[int]] | None = None,
    cwd: Path = ROOT,
    limit: float = 600,
    group: bool = False,
    timings: dict[str, float] | None = None,
) -> tuple[int, str, str]:
    """Run ``pdwctl args``; once ``marker`` shows on its stderr, send ``signals``, and once
    ``then``'s marker shows after that, its signals (two Ctrl-C sent back to back would
    arrive as one). Returns (exit code, stdout, stderr as the terminal got it). ``limit``
    only ends a hung child; nothing depends on how fast it runs.

    With ``group`` the child leads its own process group and the signals go to the whole
    group, as a terminal's Ctrl-C reaches a command and its pool workers. ``timings``, if
    given, gets ``signalled`` (monotonic time of the last signal sent) and ``ended``."""
    master, slave = pty.openpty()
    tty = os.ttyname(slave)
    proc = subprocess.Popen(
        [sys.executable, "-m", "pdwctl", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=slave,
        env={**os.environ, "COLUMNS": "120", "TERM": "xterm"},
        preexec_fn=child_defaults,
        start_new_session=group,
    )
    clock = timings if timings is not None else {}
    clock["pid"] = proc.pid
    os.close(slave)
    seen, mark = b"", 0
    steps = [(marker, signals)] + ([then] if then else [])
    out_chunks = []
    try:
        while True:
            ready, _, _ = select.select([master, proc.stdout], [], [], limit)
            if not ready:
                import subprocess as sp

                ps = ["ps", "-o", "pid,stat,wchan:24,cmd", "-g", str(proc.pid)]
                left = sp.run(ps, capture_output=True, text=True).stdout if group else ""
                left += f"; holding {tty}: {_holders(tty)}"
                tail = ANSI.sub(b"", seen)[-600:].decode(errors="replace")
                raise TimeoutError(
                    f"pdwctl {' '.join(args)}: no output for {limit} s; it said {tail!r}; {left}"
                )
            if proc.stdout in ready:
                chunk = os.read(proc.stdout.fileno(), 65536)
                out_chunks.append(chunk)
            if master in ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the child closed the terminal: it has ended
                    chunk = b""
                seen += chunk
                text = ANSI.sub(b"", seen)  # markers match the text as a person reads it
                found = steps and _find(steps[0][0], text, mark)
                if found:
                    mark = found
                    for sig in steps.pop(0)[1]:
                        if group:
                            os.killpg(proc.pid, sig)
                        else:
                            proc.send_signal(sig)
                        clock["signalled"] = time.monotonic()
                if not chunk:
                    break
        rest = proc.stdout.read()
        out_chunks.append(rest)
        proc.wait(timeout=limit)
        clock["ended"] = time.monotonic()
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


def group_gone(pgid: int, within: float = 30.0) -> bool:
    """Whether the group ``pgid`` (a ``group`` child's) is gone, waiting up to ``within`` s:
    a killed worker takes a moment to die and be reaped, one left behind stays."""
    end = time.monotonic() + within
    while group_alive(pgid):
        if time.monotonic() > end:
            return False
        time.sleep(0.05)
    return True


def group_alive(pgid: int) -> bool:
    """Whether any process of the group ``pgid`` (a ``group`` child's) is still there."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process there, not ours to signal
        return True
    return True


def _find(marker: bytes | re.Pattern[bytes], text: bytes, start: int) -> int:
    """Where ``marker`` (bytes, or a pattern: a progress bar may skip a count) ends in
    ``text`` after ``start``; 0 if it is not there."""
    if isinstance(marker, re.Pattern):
        m = marker.search(text, start)
        return m.end() if m else 0
    at = text.find(marker, start)
    return at + len(marker) if at >= 0 else 0


def _holders(tty: str) -> list[str]:
    """The processes that hold ``tty`` open, with their command lines (a hang's witness)."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if any(os.readlink(fd) == tty for fd in (proc / "fd").iterdir()):
                cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
                found.append(f"{proc.name} {cmd}")
        except OSError:
            continue
    return found
