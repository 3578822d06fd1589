"""Frames of docs/protocol.md: A5 5A | ver | cmd | seq | len | payload | CRC-16 over
ver..payload."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from .image import crc16_ccitt_false

SYNC = b"\xa5\x5a"
VERSION = 1
MAX_PAYLOAD = 128
GAP_MS = 100  # the longest pause inside a frame (the firmware's PDW_GAP_MS)

HELLO, BEGIN, DATA, END, READ, COMMIT, ABORT, RESET, TELEMETRY = (
    0x01,
    0x02,
    0x03,
    0x04,
    0x05,
    0x06,
    0x07,
    0x08,
    0x10,
)
REPLY = 0x80
BAD_CRC_REPLY = 0xFF
STATUS = {
    0: "OK",
    1: "BAD_CRC",
    2: "BAD_LEN",
    3: "BAD_STATE",
    4: "FLASH_ERR",
    5: "BAD_IMAGE",
    6: "VERSION",
    7: "BUSY",
    8: "UNKNOWN_CMD",
    9: "OUT_OF_RANGE",
}
OK, BAD_CRC, BAD_LEN, BAD_STATE, FLASH_ERR, BAD_IMAGE, VERSION_ERR, BUSY, UNKNOWN, RANGE = range(10)
NAMES = {
    HELLO: "HELLO",
    BEGIN: "BEGIN",
    DATA: "DATA",
    END: "END",
    READ: "READ",
    COMMIT: "COMMIT",
    ABORT: "ABORT",
    RESET: "RESET",
    TELEMETRY: "TELEMETRY",
}


@dataclass(frozen=True)
class Frame:
    cmd: int
    seq: int
    payload: bytes
    crc_ok: bool = True


def encode_frame(cmd: int, seq: int, payload: bytes = b"") -> bytes:
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = struct.pack("<BBBB", VERSION, cmd, seq & 0xFF, len(payload)) + payload
    return SYNC + body + struct.pack("<H", crc16_ccitt_false(body))


class FrameReader:
    """Incremental parser: feed bytes, take complete frames (bad-CRC ones flagged).

    It hunts for A5 5A after garbage (a length over 128 is not a frame). Given the time
    bytes came (``now_ms``, the line's clock in ms, any origin), it also drops a partial
    frame when the next bytes come more than GAP_MS later, as the firmware does: a frame cut
    off by a host that went away never swallows the next host's requests.
    """

    def __init__(self) -> None:
        self.buf = bytearray()
        self.last_ms: int | None = None

    def feed(self, data: bytes, now_ms: int | None = None) -> list[Frame]:
        if now_ms is not None and data:
            paused = self.last_ms is not None and (now_ms - self.last_ms) & 0xFFFFFFFF > GAP_MS
            if self.buf and paused:
                self.buf.clear()
            self.last_ms = now_ms
        self.buf += data
        out = []
        while True:
            at = self.buf.find(SYNC)
            if at < 0:
                del self.buf[:-1]
                return out
            del self.buf[:at]
            if len(self.buf) < 6:
                return out
            length = self.buf[5]
            if length > MAX_PAYLOAD:
                del self.buf[:2]  # not a frame: resynchronise
                continue
            end = 6 + length + 2
            if len(self.buf) < end:
                return out
            body = bytes(self.buf[2 : 6 + length])
            crc = struct.unpack_from("<H", self.buf, 6 + length)[0]
            out.append(Frame(body[1], body[2], body[4:], crc == crc16_ccitt_false(body)))
            del self.buf[:end]

    def reset(self) -> None:
        self.buf.clear()
        self.last_ms = None


def hexdump(direction: str, frame: bytes) -> str:
    return f"{direction} {frame.hex(' ')}"
