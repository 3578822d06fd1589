"""The device side of docs/protocol.md, as the firmware behaves: an emulator for tests and benches.

Two slots in separate 4 KiB flash sectors. Erase sets bytes to 0xFF, a write can only clear
bits, and a slot's commit mark (its last 4 bytes) is written last. At boot the device runs
the committed slot with the highest generation whose CRC-32 checks out, so an upload cut off
at any byte leaves the previous policy active.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import WriteError
from ..files import atomic_write
from . import frames as fr
from .image import FORMAT_MAJOR, HEADER_SIZE, ImageError, crc32, decode

SECTOR = 4096
MARK = SECTOR - 4  # the commit mark: 0xFFFFFFFF until committed, then 0
MAX_IMAGE = MARK
FIRMWARE_ID = b"pdwctl-emulator 0.1"
PROTO_MAJOR, PROTO_MINOR = 1, 0


class FlashFailedError(Exception):
    """The flash could not be erased or programmed: the device answers FLASH_ERR."""


class Flash:
    """NOR-flash semantics: erase to 0xFF, writes AND into what is there.

    With a path, the sectors persist in that file across emulator runs (a power cycle),
    written whole or not at all (``files.replacing``). When the file cannot be written (a
    full disk), the sector keeps what it held and FlashFailedError is raised, as a real device's
    flash routine reports a failed erase or program.
    """

    def __init__(self, sectors: int = 2, path: Path | None = None) -> None:
        self.path = path
        self.mem = [bytearray(b"\xff" * SECTOR) for _ in range(sectors)]
        if path is not None and path.exists():
            raw = path.read_bytes()
            for i in range(sectors):
                self.mem[i][:] = raw[i * SECTOR : (i + 1) * SECTOR]

    def save(self) -> None:
        if self.path is not None:
            atomic_write(self.path, b"".join(self.mem))

    def _change(self, slot: int, sector: bytearray) -> None:
        """``slot`` becomes ``sector``, in memory and in the file, or neither."""
        before = self.mem[slot]
        self.mem[slot] = sector
        try:
            self.save()
        except WriteError as exc:  # the file keeps the old flash, and so does memory
            self.mem[slot] = before
            raise FlashFailedError(str(exc)) from None

    def erase(self, slot: int) -> None:
        self._change(slot, bytearray(b"\xff" * SECTOR))

    def write(self, slot: int, offset: int, data: bytes) -> None:
        sector = bytearray(self.mem[slot])
        for i, b in enumerate(data):
            sector[offset + i] &= b
        self._change(slot, sector)


def check_flash_file(path: Path, sectors: int = 2) -> None:
    """OutputPathError unless ``path`` can hold an emulator's flash: a file of exactly
    ``sectors`` sectors (one an emulator wrote), or a new file in a folder that exists. Checked
    before the link appears, not at the first erase of an upload."""
    from ..errors import OutputPathError

    want = sectors * SECTOR
    if path.is_dir():
        raise OutputPathError(f"--flash {path}: is a folder; it wants a file")
    if path.exists():
        size = path.stat().st_size
        if size != want:
            raise OutputPathError(
                f"--flash {path}: {size} bytes, not an emulator's flash ({sectors} sectors, "
                f"{want} bytes); give a new file or one an emulator wrote"
            )
    elif not path.parent.is_dir():
        raise OutputPathError(f"--flash {path}: no such folder: {path.parent}")


@dataclass
class Faults:
    """Fault injection: drop or corrupt the reply to request k (1-based), delay replies, cut
    the line after N received bytes, or never answer."""

    drop: set[int] = field(default_factory=set)
    corrupt: set[int] = field(default_factory=set)
    delay: float = 0.0
    cut_after: int | None = None
    silent: bool = False

    def carried(self, data: bytes, received: int) -> bytes:
        """What of ``data`` reaches the device when ``received`` bytes came before it."""
        if self.cut_after is None:
            return data
        return data[: max(0, self.cut_after - received)]

    def reply(self, k: int, reply: bytes) -> bytes | None:
        """The reply to request k as the line delivers it (after the delay): None when it is
        lost, its last byte flipped when corrupted."""
        if self.silent or k in self.drop:
            return None
        if k in self.corrupt:
            reply = reply[:-1] + bytes([reply[-1] ^ 0xFF])
        if self.delay:
            time.sleep(self.delay)
        return reply


class Device:
    def __init__(self, flash: Flash | None = None) -> None:
        self.flash = flash or Flash()
        self.active = 0xFF
        self.upload: dict[str, int] | None = None
        self.last: tuple[int, int, bytes] | None = None  # (seq, cmd, reply)
        self.executed = 0  # requests actually executed (a cached reply does not count)
        self.telemetry_ms = 0  # period of the TELEMETRY stream, 0: off
        self.on_flash_error: Callable[[str], None] | None = None  # told why, at FLASH_ERR
        self.boot()

    def active_image(self) -> bytes | None:
        """The image the device runs, or None."""
        if self.active == 0xFF:
            return None
        mem = bytes(self.flash.mem[self.active])
        return mem[: struct.unpack_from("<I", mem, 8)[0]]

    # --- slots
    def slot_info(self, slot: int) -> tuple[int, int, bool, bool]:
        """(generation, image CRC-32, committed, valid) of a slot."""
        mem = bytes(self.flash.mem[slot])
        committed = mem[MARK:] == b"\0\0\0\0"
        try:
            size = struct.unpack_from("<I", mem, 8)[0]
            if not HEADER_SIZE + 4 <= size <= MAX_IMAGE:
                return 0, 0, committed, False
            d = decode(mem[:size])
            return d.generation, struct.unpack_from("<I", mem, size - 4)[0], committed, True
        except (ImageError, struct.error):
            return 0, 0, committed, False

    def boot(self) -> None:
        """Select the committed, valid slot with the highest generation."""
        best = None
        for slot in (0, 1):
            gen, _, committed, valid = self.slot_info(slot)
            if committed and valid and (best is None or gen > best[0]):
                best = (gen, slot)
        self.active = 0xFF if best is None else best[1]
        self.upload = None

    # --- requests
    def handle(self, frame: fr.Frame) -> bytes:
        """The reply bytes to one request frame."""
        if not frame.crc_ok:
            return fr.encode_frame(fr.BAD_CRC_REPLY, 0, bytes([fr.BAD_CRC]))
        if self.last and self.last[0] == frame.seq and self.last[1] == frame.cmd:
            return self.last[2]
        self.executed += 1
        try:
            status, data = self._execute(frame.cmd, frame.payload)
        except FlashFailedError as exc:
            if self.on_flash_error is not None:
                self.on_flash_error(str(exc))
            status, data = fr.FLASH_ERR, b""
        reply = fr.encode_frame(frame.cmd | fr.REPLY, frame.seq, bytes([status]) + data)
        self.last = (frame.seq, frame.cmd, reply)
        return reply

    def _execute(self, cmd: int, p: bytes) -> tuple[int, bytes]:
        if cmd == fr.HELLO:
            out = struct.pack("<BBBB", PROTO_MAJOR, PROTO_MINOR, fr.MAX_PAYLOAD, self.active)
            for slot in (0, 1):
                gen, crc, committed, _ = self.slot_info(slot)
                out += struct.pack("<IIB", gen, crc, committed)
            return fr.OK, out + FIRMWARE_ID
        if cmd == fr.BEGIN:
            if len(p) != 8:
                return fr.BAD_LEN, b""
            size, crc = struct.unpack("<II", p)
            if not HEADER_SIZE + 4 <= size <= MAX_IMAGE:
                return fr.RANGE, b""
            slot = 1 if self.active == 0 else 0
            self.upload = None  # forgotten first, as the firmware does, even if the erase fails
            self.flash.erase(slot)
            self.upload = {"slot": slot, "size": size, "crc": crc, "next": 0, "ended": 0}
            return fr.OK, bytes([slot])
        if cmd == fr.DATA:
            u = self.upload
            if u is None or u["ended"]:
                return fr.BAD_STATE, b""
            if len(p) < 4:
                return fr.BAD_LEN, b""
            offset = struct.unpack_from("<I", p)[0]
            chunk = p[4:]
            if offset != u["next"]:
                return fr.BAD_STATE, b""
            if offset + len(chunk) > u["size"]:
                return fr.RANGE, b""
            self.flash.write(u["slot"], offset, chunk)
            u["next"] = offset + len(chunk)
            return fr.OK, b""
        if cmd == fr.END:
            u = self.upload
            if u is None or u["next"] != u["size"]:
                return fr.BAD_STATE, b""
            u["ended"] = 1
            written = bytes(self.flash.mem[u["slot"]][: u["size"]])
            return fr.OK, struct.pack("<I", crc32(written))
        if cmd == fr.READ:
            if len(p) != 6:
                return fr.BAD_LEN, b""
            slot, offset, count = struct.unpack("<BIB", p)
            if slot > 1 or count > 120 or offset + count > SECTOR:
                return fr.RANGE, b""
            return fr.OK, bytes(self.flash.mem[slot][offset : offset + count])
        if cmd == fr.COMMIT:
            if len(p) != 5:
                return fr.BAD_LEN, b""
            slot, generation = struct.unpack("<BI", p)
            u = self.upload
            if u is None or not u["ended"] or u["slot"] != slot:
                return fr.BAD_STATE, b""
            image = bytes(self.flash.mem[slot][: u["size"]])
            try:
                d = decode(image)
            except ImageError as exc:
                return (fr.VERSION_ERR if "format" in str(exc) else fr.BAD_IMAGE), b""
            trailer = struct.unpack_from("<I", image, len(image) - 4)[0]
            if d.major != FORMAT_MAJOR or d.generation != generation or trailer != u["crc"]:
                return fr.BAD_IMAGE, b""
            self.flash.write(slot, MARK, b"\0\0\0\0")  # the commit mark, last
            self.upload = None
            self.boot()
            return fr.OK, bytes([self.active])
        if cmd == fr.ABORT:
            self.upload = None
            return fr.OK, b""
        if cmd == fr.RESET:
            self.boot()
            return fr.OK, b""
        if cmd == fr.TELEMETRY:
            if len(p) != 2:
                return fr.BAD_LEN, b""
            period = struct.unpack("<H", p)[0]
            if period and self.active == 0xFF:
                return fr.BAD_STATE, b""
            self.telemetry_ms = period
            return fr.OK, b""
        return fr.UNKNOWN, b""
