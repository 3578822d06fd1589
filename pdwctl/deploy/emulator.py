"""``pdwctl emulate``: the device on a pseudo-terminal whose slave is symlinked at a path."""

from __future__ import annotations

import contextlib
import fcntl
import functools
import os
import select
import signal
import sys
import threading
import time
import tty
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import frames as fr
from .device import Device, Faults
from .host import TELEMETRY_PAYLOAD

if TYPE_CHECKING:  # the experiment's models are read when a robot is, not at start-up
    from ..config import Experiment


def serve(
    link: Path,
    faults: Faults,
    device: Device | None = None,
    stop_after: float | None = None,
    experiment: Any = None,
    speed: float = 1.0,
    stop: threading.Event | None = None,
) -> Device:
    """Answer requests on a pty until killed (or ``stop_after`` seconds, or ``stop`` is set).

    With TELEMETRY on, the robot of ``experiment`` (default: the bundled paper-flat) walks
    with the active image's policy in Q10 and its state streams as frames 0x90, paced in
    real time. The device clock of a stream starts when its first frame is ready: the walk is
    simulated once per image (cached), and the simulator loads at the first TELEMETRY, so the
    link appears at once (0.4 s rather than 0.8 s: a flash needs none of the physics).
    SIGTERM stops it like the end of ``stop_after``: the link is removed.
    """
    device = device or Device()
    if device.on_flash_error is None:  # the device answers FLASH_ERR; its operator hears why
        device.on_flash_error = lambda why: print(f"emulate: FLASH_ERR: {why}", file=sys.stderr)
    walks: dict[bytes, dict[str, Any]] = {}
    reader = fr.FrameReader()
    received = 0
    requests = 0
    t0 = time.monotonic()
    stream: dict[str, Any] | None = None
    with _pty_at(link) as master:
        while (stop_after is None or time.monotonic() - t0 < stop_after) and not (
            stop is not None and stop.is_set()
        ):
            stream = _telemetry(device, master, stream, experiment, speed, walks)
            ready, _, _ = select.select([master], [], [], 0.002 if stream else 0.2)
            if not ready:
                continue
            try:
                data = os.read(master, 4096)
            except OSError:  # no host attached yet
                time.sleep(0.05)
                continue
            data = faults.carried(data, received)  # nothing past a cut arrives
            received += len(data)
            for frame in reader.feed(data, time.monotonic_ns() // 1_000_000):
                requests += 1
                reply = faults.reply(requests, device.handle(frame))
                if reply is not None:
                    os.write(master, reply)
    return device


def check_link(link: Path) -> None:
    """OutputPathError unless ``link`` can be the pty's symlink: a new path in a folder that
    exists and can be written, or an old symlink (a killed emulator's), which is replaced. A
    file or a folder there is the user's, never removed, and a live emulator's link (its pty
    locked, ``_pty_at``) is never taken over."""
    from ..errors import OutputPathError

    if link.is_symlink():
        if _served(link):
            raise OutputPathError(
                f"--link {link}: a running emulator serves it (its pty {os.readlink(link)} is "
                "locked): stop that emulator, or give another path"
            )
        return
    if link.exists():
        what = "is a folder" if link.is_dir() else "is a file, not a link"
        raise OutputPathError(
            f"--link {link}: {what}; it wants a new path (an old link is replaced)"
        )
    if not link.parent.is_dir():
        raise OutputPathError(f"--link {link}: no such folder: {link.parent}")
    if not os.access(link.parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"--link {link}: cannot make a link in {link.parent} (read-only)")


def _served(link: Path) -> bool:
    """Whether the pty that ``link`` points at is held by a live emulator: each holds an
    exclusive lock on its pty's slave while it serves (a host's port takes none). A dangling
    link, or a pty number since given to someone else, is not served."""
    try:
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)
    return False


@contextlib.contextmanager
def _pty_at(link: Path) -> Iterator[int]:
    """A raw pty whose slave is symlinked at ``link``; the link goes at the end, SIGTERM
    included (in the main thread). The one ``finally`` that closes the pty removes the link
    whenever it is this pty's: a SIGTERM just after the link was made (a test that waits for
    the link and terminates at once, on a loaded machine) left it behind when only the
    ``yield``'s own ``finally`` removed it."""
    from ..errors import OutputPathError

    main = threading.current_thread() is threading.main_thread()
    master, slave = os.openpty()
    name = os.ttyname(slave)
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm) if main else None
    try:
        tty.setraw(slave)
        fcntl.flock(slave, fcntl.LOCK_EX | fcntl.LOCK_NB)  # served: no second emulator takes it
        try:
            with contextlib.suppress(FileNotFoundError):
                link.unlink()
            link.symlink_to(name)
        except OSError as exc:  # a folder made read-only since check_link, say
            raise OutputPathError(f"--link {link}: cannot make the link ({exc.strerror})") from None
        yield master
    finally:
        with contextlib.suppress(OSError):  # only our own link: never another emulator's
            if link.is_symlink() and os.readlink(link) == name:
                link.unlink()
        if main:
            signal.signal(signal.SIGTERM, previous)
        os.close(master)
        os.close(slave)


# Deliberately serve's options: the C firmware is served behind the same line and faults
# (duplicates lists the pair).
def serve_firmware(
    link: Path,
    faults: Faults,
    flash: Path | None = None,
    stop_after: float | None = None,
    experiment: Any = None,
    speed: float = 1.0,
) -> None:
    """``serve`` with the C firmware as the device: its host build (``native.host_firmware``)
    runs behind a proxy on the line that applies the same faults, counting requests and
    replies as ``serve`` does. For TELEMETRY the proxy simulates the robot walking the
    device's active image (read from the shared flash file with the boot rule both devices
    follow) and hands the walk to the firmware as its sensors (``telemetry.robot_table``);
    the firmware evaluates the policy itself."""
    import subprocess
    import tempfile

    from .native import host_firmware

    binary = host_firmware()
    with tempfile.TemporaryDirectory(prefix="pdwctl-firmware-") as tmp:
        flash_file = flash if flash is not None else Path(tmp) / "flash.bin"
        cmd = [str(binary), "--flash", str(flash_file), "--robot", tmp, "--speed", repr(speed)]
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0)
        to_device, from_device = proc.stdin.fileno(), proc.stdout.fileno()  # type: ignore[union-attr]
        walked: set[int] = set()
        requests, replies, received, answered = fr.FrameReader(), fr.FrameReader(), 0, 0
        t0 = time.monotonic()
        try:
            with _pty_at(link) as master:
                while stop_after is None or time.monotonic() - t0 < stop_after:
                    ready, _, _ = select.select([master, from_device], [], [], 0.2)
                    if master in ready:
                        data = faults.carried(_read_host(master), received)
                        received += len(data)
                        os.write(to_device, data)
                        if any(_starts_telemetry(f) for f in requests.feed(data)):
                            args = (flash_file, Path(tmp), experiment, walked)
                            threading.Thread(target=_record_walk, args=args, daemon=True).start()
                    if from_device in ready:
                        data = os.read(from_device, 4096)
                        if not data:
                            raise RuntimeError(f"the C firmware stopped (exit {proc.wait()})")
                        answered = _to_host(replies.feed(data), faults, answered, master)
        finally:
            proc.terminate()
            proc.wait()


def _read_host(master: int) -> bytes:
    try:
        return os.read(master, 4096)
    except OSError:  # no host attached yet
        time.sleep(0.05)
        return b""


def _starts_telemetry(frame: fr.Frame) -> bool:
    return frame.cmd == fr.TELEMETRY and frame.payload not in (b"", b"\0\0")


def _to_host(frames: list[fr.Frame], faults: Faults, answered: int, master: int) -> int:
    """The firmware's frames onto the host's line: each reply through the faults (the k-th
    reply answers the k-th request, as ``serve`` counts), the TELEMETRY stream as it is.
    Returns the replies counted so far."""
    for frame in frames:
        out = fr.encode_frame(frame.cmd, frame.seq, frame.payload)
        streamed = frame.cmd == fr.TELEMETRY | fr.REPLY and len(frame.payload) == TELEMETRY_PAYLOAD
        if not streamed:
            answered += 1
            faulted = faults.reply(answered, out)
            if faulted is None:
                continue
            out = faulted
        os.write(master, out)
    return answered


def _record_walk(flash: Path, folder: Path, experiment: Any, walked: set[int]) -> None:
    """The walk of the image the firmware boots (read from its flash file with the boot rule
    both devices follow), as its sensors read it (``telemetry.robot_table``), into
    ``folder/robot-<crc>.bin`` unless written already. The simulator loads here, in this
    thread, at the first TELEMETRY: the firmware is up at once, and its stream starts when
    the walk is there (by the device's clock)."""
    from . import telemetry
    from .device import Flash

    image = Device(Flash(path=flash)).active_image()
    crc = int.from_bytes(image[-4:], "little") if image else None  # the trailer
    if crc is None or crc in walked:
        return
    walked.add(crc)
    try:
        walk = telemetry.walk_samples(experiment or default_robot(), image)
        table = telemetry.robot_table(walk, crc)
    except Exception as exc:  # the firmware keeps waiting; say why once, not a trace
        print(f"emulate: no TELEMETRY walk for image {crc:08x}: {exc}", file=sys.stderr)
        return
    part = folder / f".robot-{crc:08x}.part"
    part.write_bytes(table)
    part.replace(folder / f"robot-{crc:08x}.bin")


def load_robot(path: Path | None) -> Experiment | None:
    """The experiment at ``path`` (validated now, so a bad file fails before the link appears),
    or None for the default robot, which ``default_robot`` reads at the first stream."""
    if path is None:
        return None
    from ..config import load_experiment

    return load_experiment(path)


@functools.cache
def default_robot() -> Experiment:
    """The robot TELEMETRY walks when no experiment was given: the bundled paper-flat, read at
    the first stream (an emulator that only takes uploads never builds the experiment)."""
    from ..config import bundled_experiment, load_experiment

    return load_experiment(bundled_experiment("paper-flat"))


def _exit_on_sigterm(signum: int, frame: Any) -> None:
    raise SystemExit(0)


def _telemetry(
    device: Device,
    master: int,
    stream: dict[str, Any] | None,
    experiment: Any,
    speed: float,
    walks: dict[bytes, dict[str, Any]],
) -> dict[str, Any] | None:
    """Send the telemetry frames that are due; start or stop the stream as the device says."""
    if not device.telemetry_ms:
        return None
    from .telemetry import payload, walk_samples  # the simulator, at the first stream

    if stream is None:
        image = device.active_image()
        if image not in walks:
            walks[image] = walk_samples(experiment or default_robot(), image)
        stream = {"samples": walks[image], "start": time.monotonic(), "tick": 0}
    now = (time.monotonic() - stream["start"]) * speed
    period = device.telemetry_ms
    while stream["tick"] * period / 1000.0 <= now:
        t = stream["tick"] * period / 1000.0  # exact multiples: no drift off the sample grid
        frame = fr.encode_frame(
            fr.TELEMETRY | fr.REPLY, stream["tick"] & 0xFF, payload(stream["samples"], t)
        )
        os.write(master, frame)
        stream["tick"] += 1
    return stream
