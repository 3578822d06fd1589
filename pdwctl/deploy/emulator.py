"""``pdwctl emulate``: the device on a pseudo-terminal whose slave is symlinked at a path."""

from __future__ import annotations

import contextlib
import os
import select
import signal
import threading
import time
import tty
from pathlib import Path
from typing import Any

from . import frames as fr
from .device import Device, Faults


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
    simulated once per image (cached), and the link appears only once the simulator is loaded.
    SIGTERM stops it like the end of ``stop_after``: the link is removed.
    """
    from ..config import bundled_experiment, load_experiment
    from . import telemetry  # noqa: F401  (loads the simulator now, not at the first TELEMETRY)

    device = device or Device()
    experiment = experiment or load_experiment(bundled_experiment("paper-flat"))
    walks: dict[bytes, dict[str, Any]] = {}
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm) if main else None
    master, slave = os.openpty()
    tty.setraw(slave)
    name = os.ttyname(slave)
    with contextlib.suppress(FileNotFoundError):
        link.unlink()
    link.symlink_to(name)
    reader = fr.FrameReader()
    received = 0
    requests = 0
    t0 = time.monotonic()
    stream: dict[str, Any] | None = None
    try:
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
            if faults.cut_after is not None:
                room = faults.cut_after - received
                if room <= 0:
                    continue  # the line is cut: nothing more arrives
                data = data[:room]
            received += len(data)
            for frame in reader.feed(data):
                requests += 1
                reply = device.handle(frame)
                if faults.silent or requests in faults.drop:
                    continue
                if requests in faults.corrupt:
                    reply = reply[:-1] + bytes([reply[-1] ^ 0xFF])
                if faults.delay:
                    time.sleep(faults.delay)
                os.write(master, reply)
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)
        with contextlib.suppress(FileNotFoundError):
            link.unlink()
        os.close(master)
        os.close(slave)
    return device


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
    from .telemetry import payload, walk_samples

    if not device.telemetry_ms:
        return None
    if stream is None:
        image = device.active_image()
        if image not in walks:
            walks[image] = walk_samples(experiment, image)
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
