"""The host side of docs/protocol.md: requests with timeouts, retries and the resend-the-same-seq
rule, and the flash sequence HELLO, BEGIN, DATA…, END, full READ-back, COMMIT."""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from typing import Any

from ..errors import (
    DeviceRefusedError,
    LinkError,
    NoAnswerError,
    NoTelemetryError,
    PortError,
    ProtocolError,
    VerifyMismatchError,
    VersionRefusedError,
)
from . import frames as fr
from .image import crc32, decode, stamp

PROTOCOL_MAJOR = 1
TELEMETRY_PAYLOAD = struct.calcsize(
    "<IBB3hB6h"
)  # time, phase, stance, φ1 φ3 φ4, switches, settings
DATA_CHUNK = 124
READ_CHUNK = 120
FLASH_BYTES = 65536  # the 2407A's 32K words: no image is larger
FIRST_FRAME_WAIT = 30.0  # s: the longest wait for a stream's first frame


class Host:
    """One serial link to the device."""

    def __init__(
        self,
        port: Any,
        baud: int = 115200,
        timeout: float = 1.0,
        retries: int = 5,
        trace: Callable[[str], None] | None = None,
    ) -> None:
        self.port = port
        self.baud = baud
        self.timeout = timeout
        self.retries = retries
        self.trace = trace
        self.seq = 0
        self.reader = fr.FrameReader()
        self.resends = 0

    def request(
        self,
        cmd: int,
        payload: bytes = b"",
        timeout: float | None = None,
        expect: int | None = None,
        done: str = "",
    ) -> bytes:
        """Send a request and return the reply's payload after the status byte: of exactly
        ``expect`` bytes when given (docs/protocol.md's length for the command), else
        ProtocolError, whose message adds ``done``, what the request may have done."""
        out = self._request(cmd, payload, timeout)
        if expect is not None and len(out) != expect:
            raise ProtocolError(
                f"the device's {fr.NAMES.get(cmd, cmd)} reply has {len(out)} bytes after its "
                f"status, docs/protocol.md's has {expect}"
                + (f"; {done}" if done else "")
                + ": is it a pdwctl controller of this protocol?"
            )
        return out

    def _request(self, cmd: int, payload: bytes, timeout: float | None) -> bytes:
        self.seq = (self.seq + 1) & 0xFF
        frame = fr.encode_frame(cmd, self.seq, payload)
        wait = self.timeout if timeout is None else timeout
        for attempt in range(self.retries + 1):
            if attempt:
                self.resends += 1
                time.sleep(0.05)
                self.port.reset_input_buffer()
                self.reader.reset()
            if self.trace:
                self.trace(fr.hexdump(">", frame))
            try:
                self.port.write(frame)
            except OSError as exc:  # serial.SerialException is an OSError: the line dropped
                raise NoAnswerError(
                    f"the line dropped ({exc}): is the cable on the SCI port and the robot on?"
                ) from None
            reply = self._reply(cmd, wait)
            if reply is None or reply.cmd == fr.BAD_CRC_REPLY or not reply.crc_ok:
                continue
            status = reply.payload[0] if reply.payload else fr.BAD_LEN
            if status == fr.OK:
                return reply.payload[1:]
            name = fr.STATUS.get(status, str(status))
            if status == fr.VERSION_ERR:
                raise VersionRefusedError(
                    "the device refused the image format version: update the firmware or "
                    "export for its format"
                )
            raise DeviceRefusedError(f"the device answered {name} to {fr.NAMES.get(cmd, cmd)}")
        raise NoAnswerError(
            f"no answer to {fr.NAMES.get(cmd, cmd)} at {self.baud} baud within {wait:g} s, "
            f"{self.retries} retries: is the robot powered and the cable on the SCI port?"
        )

    def _reply(self, cmd: int, wait: float) -> fr.Frame | None:
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            try:
                data = self.port.read(max(1, self.port.in_waiting or 1))
            except OSError as exc:  # serial.SerialException is an OSError: the line dropped
                raise NoAnswerError(
                    f"the line dropped ({exc}): is the cable on the SCI port and the robot on?"
                ) from None
            if not data:
                continue
            for frame in self.reader.feed(data):
                if self.trace:
                    self.trace(
                        fr.hexdump("<", fr.encode_frame(frame.cmd, frame.seq, frame.payload))
                    )
                if frame.cmd == fr.BAD_CRC_REPLY:
                    return frame
                if frame.cmd == cmd | fr.REPLY and frame.seq == self.seq:
                    return frame
        return None

    def hello(self) -> dict[str, Any]:
        """The device's HELLO, checked: a reply too short for docs/protocol.md's fields, or of
        another protocol major, is refused."""
        p = self.request(fr.HELLO)
        if len(p) < 22:
            raise DeviceRefusedError(
                f"the device's HELLO reply has {len(p)} bytes, docs/protocol.md's has at least 22: "
                "is it a pdwctl controller, and at this baud rate?"
            )
        major, minor, max_payload, active = struct.unpack_from("<BBBB", p)
        if major != PROTOCOL_MAJOR:
            raise VersionRefusedError(
                f"the device speaks protocol {major}.{minor}; this pdwctl speaks "
                f"{PROTOCOL_MAJOR}.x: update pdwctl or the firmware"
            )
        if max_payload < 8:
            raise DeviceRefusedError(f"the device's max payload {max_payload} is too small")
        slots = [
            dict(
                zip(
                    ("generation", "crc32", "committed"),
                    struct.unpack_from("<IIB", p, 4 + 9 * i),
                    strict=True,
                )
            )
            for i in range(2)
        ]
        return {
            "proto": (major, minor),
            "max_payload": max_payload,
            "active": active,
            "slots": slots,
            "firmware": p[22:].decode(errors="replace"),
        }

    def read_slot(self, slot: int) -> bytes:
        """The image in a slot, as long as its header says (READ, 120 bytes at a time)."""
        header = self.request(fr.READ, struct.pack("<BIB", slot, 0, 32), expect=32)
        (size,) = struct.unpack_from("<I", header, 8)
        if header[:4] != b"PDWC" or not 32 <= size <= FLASH_BYTES:
            raise DeviceRefusedError(f"slot {slot} holds no image (its header is not PDWC's)")
        data = header
        while len(data) < size:
            n = min(READ_CHUNK, size - len(data))
            data += self.request(fr.READ, struct.pack("<BIB", slot, len(data), n), expect=n)
        return data

    def active_image(self) -> bytes | None:
        """The image the device runs, or None when no slot is active."""
        active = self.hello()["active"]
        return None if active == 0xFF else self.read_slot(active)

    def flash(
        self,
        image: bytes,
        commit: bool = True,
        progress: Callable[[int, int], None] | None = None,
        check: bool = True,
    ) -> dict[str, Any]:
        """Upload, verify and (unless told not to) commit an image; returns what happened.

        ``check=False`` skips the local format check, leaving refusal to the device.
        """
        if check:
            decode(image)
        info = self.hello()
        # erased flash reads 0xFFFFFFFF: only the generations of committed slots count
        generation = max([s["generation"] for s in info["slots"] if s["committed"]] or [0]) + 1
        if generation > 0xFFFFFFFF:
            raise DeviceRefusedError(
                "the device's slots hold generation 0xFFFFFFFF: no newer one fits in 32 bits"
            )
        chunk = min(DATA_CHUNK, info["max_payload"] - 4)  # DATA carries its offset, u32
        image = stamp(image, generation)
        crc = crc32(image)  # of the whole file, trailer included: what END answers
        (trailer,) = struct.unpack_from("<I", image, len(image) - 4)  # "the image CRC-32"
        slot = self.request(
            fr.BEGIN, struct.pack("<II", len(image), trailer), timeout=5.0, expect=1
        )[0]
        for offset in range(0, len(image), chunk):
            self.request(fr.DATA, struct.pack("<I", offset) + image[offset : offset + chunk])
            if progress:
                progress(min(offset + chunk, len(image)), len(image))
        (device_crc,) = struct.unpack("<I", self.request(fr.END, expect=4))
        if device_crc != crc:
            raise VerifyMismatchError(
                f"CRC mismatch after upload: device {device_crc:08x}, file {crc:08x}: "
                "check the cable and the baud rate, then flash again"
            )
        back = b""
        read_chunk = min(READ_CHUNK, info["max_payload"] - 1)  # the reply's status byte
        for offset in range(0, len(image), read_chunk):
            n = min(read_chunk, len(image) - offset)
            back += self.request(fr.READ, struct.pack("<BIB", slot, offset, n), expect=n)
        if back != image:
            raise VerifyMismatchError("read-back differs from the image: the flash did not take it")
        active = None
        if commit:
            active = self.request(
                fr.COMMIT,
                struct.pack("<BI", slot, generation),
                expect=1,
                done=f"the image may be committed to slot {slot} (HELLO shows the active slot)",
            )[0]
        return {
            "slot": slot,
            "generation": generation,
            "crc32": trailer,  # the image's own CRC-32 (its trailer), as docs/protocol.md names it
            "active": active,
            "resends": self.resends,
            "bytes": len(image),
        }


def open_port(url: str, baud: int, timeout: float) -> Any:
    """A pyserial port from a device path or a URL (loop://, socket://, spy://)."""
    import os

    import serial

    if "://" not in url and os.path.islink(url) and not os.path.exists(url):
        raise PortError(
            f"cannot open {url}: it is a link to {os.readlink(url)}, which no longer exists "
            "(an emulator that was killed leaves its link behind): start `pdwctl emulate "
            f"--link {url}` again, or name another port (`pdwctl ports` lists them)"
        )
    if "://" not in url and not os.path.exists(url):
        raise PortError(
            f"cannot open {url}: no such device: check the port name (`pdwctl ports` lists them)"
        )
    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=min(timeout, 0.1))
    except (serial.SerialException, OSError, ValueError) as exc:
        raise PortError(f"cannot open {url}: {exc}: check the port name and permissions") from None


def monitor(
    host: Host,
    period_ms: int,
    duration: float,
    on_frames: Callable[[int, float], None] | None = None,
    wait: float = 5.0,
) -> tuple[list[bytes], list[str]]:
    """Start TELEMETRY and collect ``duration`` seconds of it, by the frames' own clock.

    The record spans the device times [t0, t0 + duration) of the first frame's t0, so a slow
    start (a device that takes a while to begin streaming) costs no recorded time. ``wait`` s
    is the longest silence tolerated between frames, and before the first at least
    FIRST_FRAME_WAIT (a device may prepare its stream first: the emulators simulate the walk,
    which on a loaded machine took longer than 5 s): after it the record ends with what
    arrived (NoTelemetryError if nothing did). ``on_frames(count,
    seconds)`` reports progress in recorded device seconds. Returns the payloads and what
    went wrong on the way (a record that ended early is kept, and says why).
    """
    host.request(fr.TELEMETRY, struct.pack("<H", period_ms))
    payloads: list[bytes] = []
    span_ms = round(duration * 1000)
    first: int | None = None
    recorded = 0.0
    heard = time.monotonic()
    done = span_ms <= 0
    problems: list[str] = []
    first_wait = max(wait, FIRST_FRAME_WAIT)
    try:
        while not done and time.monotonic() - heard < (first_wait if first is None else wait):
            try:
                data = host.port.read(max(1, host.port.in_waiting or 1))
            except OSError as exc:
                problems.append(f"the line dropped ({exc})")
                break
            for frame in host.reader.feed(data):
                if frame.cmd != fr.TELEMETRY | fr.REPLY or not frame.crc_ok:
                    continue
                if len(frame.payload) != TELEMETRY_PAYLOAD:
                    problems.append(
                        f"a frame of {len(frame.payload)} bytes, not {TELEMETRY_PAYLOAD}, skipped"
                    )
                    continue
                heard = time.monotonic()
                (t_ms,) = struct.unpack_from("<I", frame.payload)
                first = t_ms if first is None else first
                elapsed = (t_ms - first) & 0xFFFFFFFF  # the u32 ms clock may wrap
                if elapsed >= span_ms:
                    done = True
                    break
                payloads.append(frame.payload)
                recorded = elapsed / 1000.0
            if on_frames:
                on_frames(len(payloads), recorded)
    except KeyboardInterrupt:  # Ctrl-C (or SIGTERM, SIGHUP) ends the record, and keeps it
        problems.append("interrupted")
    try:
        host.request(fr.TELEMETRY, struct.pack("<H", 0))
    except LinkError as exc:
        problems.append(f"the stop request went unanswered ({exc})")
    if not payloads:
        raise NoTelemetryError(
            f"the device acknowledged TELEMETRY but sent no frame within {first_wait:g} s: "
            "does the firmware stream telemetry, and is an image active?"
            + (f" ({'; '.join(dict.fromkeys(problems))})" if problems else "")
        )
    return payloads, list(dict.fromkeys(problems))
