"""A test bench for the serial protocol: the emulated device in a thread, on a real pty."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import ClassVar

from pdwctl.deploy.device import Device, Faults, Flash
from pdwctl.deploy.emulator import serve
from pdwctl.deploy.host import Host, open_port


class Bench:
    """An in-process emulator thread on a real pty, for the many-run tests; it serves until
    the test ends (a fixed lifetime in seconds would fail a test on a slow machine)."""

    count = 0
    running: ClassVar[list[Bench]] = []

    def __init__(self, tmp: Path, faults: Faults, flash: Flash) -> None:
        Bench.count += 1
        self.link = tmp / f"tty{Bench.count}"
        self.device = Device(flash)
        self.stop = threading.Event()
        self.thread = threading.Thread(
            target=serve,
            args=(self.link, faults, self.device),
            kwargs={"stop": self.stop},
            daemon=True,
        )
        self.thread.start()
        Bench.running.append(self)
        while not self.link.exists():
            time.sleep(0.01)

    def host(self, **kw) -> Host:
        return Host(open_port(str(self.link), 115200, 0.2), **kw)
