"""The controller image (.pdwc) of docs/protocol.md: encode, decode, check.

Little-endian throughout. Physical quantities are signed 16-bit Q10 (value = raw / 1024),
rounded to nearest with halves away from zero; a value outside [−32, 32) is an encoding
error naming the quantity, never clamped. CRC-16 is CRC-16/CCITT-FALSE over the header's
first 28 bytes; the trailer is zlib's CRC-32 of everything before it.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..errors import ImageError

MAGIC = b"PDWC"
FORMAT_MAJOR = 1
FORMAT_MINOR = 0
HEADER_SIZE = 32
Q = 1024
DIMENSIONS = (3, 4, 3, 81, 7, 7, 3, 0)  # phases, inputs, mf, rules, φ̄ hip, k hip, φ̄ knee, 0
REC_GAIT, REC_PARTITION, REC_ACTIONS, REC_RULES, REC_CALIBRATION = 1, 2, 3, 4, 5
JOINTS = ("hip 0", "hip 1", "knee 0", "knee 1")


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def crc32(data: bytes) -> int:
    return zlib.crc32(data) & 0xFFFFFFFF


def q10(value: float, what: str) -> int:
    """Q10 of a value, or ImageError naming ``what``."""
    if not math.isfinite(value):
        raise ImageError(f"cannot encode {what} = {value}: not a finite number")
    raw = int(math.copysign(math.floor(abs(value) * Q + 0.5), value))
    if not -32768 <= raw <= 32767:
        raise ImageError(f"cannot encode {what} = {value:g}: outside Q10's range [-32, 32)")
    return raw


@dataclass(frozen=True)
class Joint:
    """MACCEPA calibration of one joint (docs/protocol.md record 5), in the record's units."""

    lever_b_um: int
    lever_c_um: int
    spring_n_per_m: int
    drum_radius_um: int
    equilibrium_offset_us: int
    equilibrium_gain_us_per_rad: int
    pretension_offset_us: int
    pretension_gain_us_per_mm: int
    pulse_min_us: int
    pulse_max_us: int

    def pack(self, name: str) -> bytes:
        fields = (
            ("H", self.lever_b_um, "lever B"),
            ("H", self.lever_c_um, "lever C"),
            ("H", self.spring_n_per_m, "spring constant"),
            ("H", self.drum_radius_um, "drum radius"),
            ("h", self.equilibrium_offset_us, "equilibrium servo offset"),
            ("h", self.equilibrium_gain_us_per_rad, "equilibrium servo gain"),
            ("h", self.pretension_offset_us, "pretension servo offset"),
            ("h", self.pretension_gain_us_per_mm, "pretension servo gain"),
            ("H", self.pulse_min_us, "pulse minimum"),
            ("H", self.pulse_max_us, "pulse maximum"),
        )
        out = b""
        for fmt, value, what in fields:
            lo, hi = (0, 65535) if fmt == "H" else (-32768, 32767)
            if not lo <= int(value) <= hi:
                raise ImageError(f"cannot encode {name} {what} = {value}: outside [{lo}, {hi}]")
            out += struct.pack("<" + fmt, int(value))
        return out


@dataclass(frozen=True)
class Controller:
    """Everything an image holds, in physical units."""

    gait_state: np.ndarray  # (3, 4) θ_p^d
    gait_actions: np.ndarray  # (3, 6) A_p^d
    centres: np.ndarray  # (4, 3)
    phi_hip: np.ndarray  # (7,)
    k_hip: np.ndarray  # (7,)
    phi_knee: np.ndarray  # (3,)
    rules: np.ndarray  # (81, 3) greedy local action index per output
    joints: tuple[Joint, ...] = field(default=())


def _record(kind: int, payload: bytes) -> bytes:
    if len(payload) % 2:
        payload += b"\0"
    return struct.pack("<BBH", kind, 0, len(payload)) + payload


def _q10s(values: np.ndarray, names: list[str]) -> bytes:
    return b"".join(struct.pack("<h", q10(float(v), n)) for v, n in zip(values, names, strict=True))


def encode(ctrl: Controller, created: int) -> bytes:
    """The image bytes (generation 0, as exported)."""
    state_names = ("θ1", "θ3", "θ̇1", "θ̇3")
    action_names = ("k1", "k3", "k4", "φ̄1", "φ̄3", "φ̄4")
    gait = b""
    for p in range(3):
        gait += _q10s(ctrl.gait_state[p], [f"gait phase {p + 1} {n}" for n in state_names])
        gait += _q10s(ctrl.gait_actions[p], [f"gait phase {p + 1} {n}" for n in action_names])
    part = _q10s(
        np.ravel(ctrl.centres),
        [f"partition input {i} centre {j}" for i in range(4) for j in range(3)],
    )
    acts = b"".join(
        _q10s(np.asarray(v), [f"action {name} {j}" for j in range(len(v))])
        for name, v in (
            ("phi_hip", ctrl.phi_hip),
            ("k_hip", ctrl.k_hip),
            ("phi_knee", ctrl.phi_knee),
        )
    )
    if (np.diff(np.asarray(ctrl.centres, dtype=float), axis=1) <= 0).any():
        raise ImageError("partition: every input's three centres must increase")
    limits = (len(ctrl.phi_hip), len(ctrl.k_hip), len(ctrl.phi_knee))
    rules = np.asarray(ctrl.rules, dtype=np.int64)
    if rules.shape != (81, 3) or (rules < 0).any() or (rules >= np.array(limits)).any():
        raise ImageError("rule table must be 81 × 3 indices into the local action sets")
    body = (
        _record(REC_GAIT, gait)
        + _record(REC_PARTITION, part)
        + _record(REC_ACTIONS, acts)
        + _record(REC_RULES, bytes(rules.astype(np.uint8).ravel()))
    )
    if ctrl.joints:
        if len(ctrl.joints) != 4:
            raise ImageError("calibration needs 4 joints: hip 0, hip 1, knee 0, knee 1")
        body += _record(
            REC_CALIBRATION, b"".join(j.pack(n) for j, n in zip(ctrl.joints, JOINTS, strict=True))
        )
    size = HEADER_SIZE + len(body) + 4
    if max(limits) > 255:
        raise ImageError("an action set of more than 255 values does not fit the dimensions")
    head = (
        MAGIC
        + struct.pack("<BBHIII", FORMAT_MAJOR, FORMAT_MINOR, HEADER_SIZE, size, 0, created)
        + bytes((*DIMENSIONS[:4], *limits, 0))  # the policy's own action-set sizes
    )
    head += struct.pack("<HH", crc16_ccitt_false(head), 0)
    image = head + body
    return image + struct.pack("<I", crc32(image))


def stamp(image: bytes, generation: int) -> bytes:
    """The image with a generation (the host does this at flash time) and both CRCs renewed."""
    head = bytearray(image[:HEADER_SIZE])
    struct.pack_into("<I", head, 12, generation)
    struct.pack_into("<H", head, 28, crc16_ccitt_false(bytes(head[:28])))
    body = bytes(head) + image[HEADER_SIZE:-4]
    return body + struct.pack("<I", crc32(body))


@dataclass(frozen=True)
class Decoded:
    major: int
    minor: int
    size: int
    generation: int
    created: int
    dimensions: tuple[int, ...]
    records: dict[int, bytes]


def decode(image: bytes) -> Decoded:
    """Parse and check an image; ImageError says what is wrong."""
    if image[:4] != MAGIC:
        raise ImageError("not a pdwctl controller image (no PDWC magic)")
    if len(image) < HEADER_SIZE + 4:
        raise ImageError(
            f"truncated: {len(image)} bytes, where an image has at least {HEADER_SIZE + 4}"
        )
    major, minor, hsize, size, gen, created = struct.unpack_from("<BBHIII", image, 4)
    if major != FORMAT_MAJOR:
        raise ImageError(f"image format {major}.{minor}; this pdwctl writes {FORMAT_MAJOR}.x")
    if struct.unpack_from("<H", image, 28)[0] != crc16_ccitt_false(image[:28]):
        raise ImageError("header CRC-16 mismatch")
    if size != len(image):
        raise ImageError(f"image size field {size} but {len(image)} bytes")
    if struct.unpack_from("<I", image, size - 4)[0] != crc32(image[:-4]):
        raise ImageError("image CRC-32 mismatch")
    if hsize != HEADER_SIZE:
        raise ImageError(f"header size {hsize}, docs/protocol.md's is {HEADER_SIZE}")
    dims = tuple(image[20:28])
    if dims[:4] != DIMENSIONS[:4] or dims[7] != 0 or min(dims[4:7]) < 1:
        raise ImageError(
            f"dimensions {list(dims)}: expected 3 phases, 4 inputs, 3 memberships, 81 rules, "
            "at least one value per action set, reserved 0"
        )
    records: dict[int, bytes] = {}
    at = hsize
    end = size - 4
    while at < end:
        if at + 4 > end:
            raise ImageError(f"a record header at byte {at} runs into the CRC-32 trailer")
        kind, zero, length = struct.unpack_from("<BBH", image, at)
        if zero != 0 or length % 2:
            raise ImageError(
                f"record at byte {at}: malformed header (type {kind}, length {length})"
            )
        if at + 4 + length > end:
            raise ImageError(
                f"record type {kind} at byte {at}: length {length} runs past the image's end"
            )
        if kind in records:
            raise ImageError(f"record type {kind} appears twice")
        records[kind] = image[at + 4 : at + 4 + length]
        at += 4 + length
    d = Decoded(major, minor, size, gen, created, dims, records)
    _check_records(d)
    return d


def _check_records(d: Decoded) -> None:
    """Every record a device needs present once with the length the dimensions give, and its
    contents usable: a device must never commit what it could not run."""
    n1, n2, n3 = d.dimensions[4:7]
    need = {
        REC_GAIT: ("GAIT", 3 * 10 * 2),
        REC_PARTITION: ("PARTITION", 4 * 3 * 2),
        REC_ACTIONS: ("ACTIONS", 2 * (n1 + n2 + n3)),
        REC_RULES: ("RULES", 81 * 3 + 1),
    }
    for kind, (name, length) in need.items():
        if kind not in d.records:
            raise ImageError(f"no {name} record: a device could not run this image")
        if len(d.records[kind]) != length:
            raise ImageError(
                f"{name} record of {len(d.records[kind])} bytes; the dimensions give {length}"
            )
    if REC_CALIBRATION in d.records and len(d.records[REC_CALIBRATION]) != 4 * 20:
        raise ImageError(f"CALIBRATION record of {len(d.records[REC_CALIBRATION])} bytes, not 80")
    centres = np.frombuffer(d.records[REC_PARTITION], dtype="<i2").astype(np.int32).reshape(4, 3)
    if (np.diff(centres, axis=1) <= 0).any():
        raise ImageError("PARTITION: every input's three centres must increase")
    rules = np.frombuffer(d.records[REC_RULES][:243], dtype=np.uint8).reshape(81, 3)
    if (rules >= np.array([n1, n2, n3])).any():
        raise ImageError("RULES: a local action index beyond its action set")


def controller_of(d: Decoded) -> Controller:
    """The physical content of a decoded image (Q10 back to floats)."""

    def q(b: bytes) -> np.ndarray:
        return np.frombuffer(b, dtype="<i2").astype(float) / Q

    gait = q(d.records[REC_GAIT]).reshape(3, 10)
    acts = q(d.records[REC_ACTIONS])
    n1, n2, n3 = d.dimensions[4:7]
    joints: tuple[Joint, ...] = ()
    if REC_CALIBRATION in d.records:
        raw = d.records[REC_CALIBRATION]
        joints = tuple(Joint(*struct.unpack_from("<HHHHhhhhHH", raw, 20 * i)) for i in range(4))
    return Controller(
        gait_state=gait[:, :4],
        gait_actions=gait[:, 4:],
        centres=q(d.records[REC_PARTITION]).reshape(4, 3),
        phi_hip=acts[:n1],
        k_hip=acts[n1 : n1 + n2],
        phi_knee=acts[n1 + n2 : n1 + n2 + n3],
        rules=np.frombuffer(d.records[REC_RULES][:243], dtype=np.uint8).reshape(81, 3),
        joints=joints,
    )


def c_header(ctrl: Controller, name: str = "pdwc") -> str:
    """The same tables as const arrays, for firmware built without the image loader."""

    def row(values: np.ndarray, per_line: int = 12) -> str:
        flat = [str(int(x)) for x in values]
        chunks = [", ".join(flat[i : i + per_line]) for i in range(0, len(flat), per_line)]
        return ",\n     ".join(chunks)

    def arr(ctype: str, ident: str, values: np.ndarray) -> str:
        values = np.asarray(values)
        dims = "".join(f"[{n}]" for n in values.shape)
        if values.ndim == 1:
            body = "    " + row(values)
        else:
            body = ",\n".join("    {" + row(r) + "}" for r in values)
        return f"static const {ctype} {name}_{ident}{dims} = {{\n{body}\n}};\n"

    def q10s(values: np.ndarray, what: str) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        return np.array([q10(float(x), what) for x in v.ravel()]).reshape(v.shape)

    gait = np.concatenate([ctrl.gait_state, ctrl.gait_actions], axis=1)
    guard = f"{name.upper()}_CONTROLLER_H"
    return "\n".join(
        [
            f"/* pdwctl controller tables (docs/protocol.md format {FORMAT_MAJOR}.{FORMAT_MINOR}).",
            " * Q10 fixed point: value = raw / 1024. Rule index = sum m_i 3^(3-i).",
            " * The policy's integer arithmetic: pdwctl/deploy/firmware/pdw_fis.{h,c}. */",
            f"#ifndef {guard}",
            f"#define {guard}",
            "",
            "#include <stdint.h>",
            "",
            f"#define {name.upper()}_Q 10",
            arr("int16_t", "gait", q10s(gait, "gait")),
            arr("int16_t", "partition", q10s(ctrl.centres, "partition centre")),
            arr("int16_t", "phi_hip", q10s(ctrl.phi_hip, "phi_hip")),
            arr("int16_t", "k_hip", q10s(ctrl.k_hip, "k_hip")),
            arr("int16_t", "phi_knee", q10s(ctrl.phi_knee, "phi_knee")),
            arr("uint8_t", "rules", np.asarray(ctrl.rules)),
            f"#endif /* {guard} */",
            "",
        ]
    )
