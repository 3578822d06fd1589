"""TELEMETRY: the emulated robot walking with the active image's policy in Q10, as frames.

Payload (docs/protocol.md): time ms u32, phase u8, stance leg u8, φ1 φ3 φ4 (Q10), foot switches
u8 (bit 0 leg 0, bit 1 leg 1), then k and φ̄ applied to the 3 actuators as 6 × Q10 in the
action vector's order [k1, k3, k4, φ̄1, φ̄3, φ̄4].

The device reads its joints in Q16 and reports them in Q10, rounded as its policy rounds
(add half, shift). ``robot_table`` writes the same walk as the C device's host port reads
its sensors (firmware/hal_host.c), a row per millisecond of stream time, so that the C
firmware and this emulator stream the same frames.
"""

from __future__ import annotations

import struct
from typing import Literal

import numpy as np

from ..config import Experiment
from ..walker import hybrid as hy
from ..walker.engine import simulate
from ..walker.record import expand, joint_angle_rows, segments
from ..walker.terrain import Terrain
from .fixed import ONE, FixedPointController, _rshift_round, _sat16, _sensor, float_policy
from .image import controller_of, decode

# the device's clock: TELEMETRY stamps its frames in ms and the host port's table has a row a
# millisecond, so the walk a frame is drawn from is sampled on that grid
TELEMETRY_RATE = 1000.0  # Hz


def walk_samples(
    exp: Experiment,
    image: bytes,
    steps: int = 40,
    terrain: Terrain | None = None,
    arithmetic: Literal["device", "float"] = "device",
) -> dict[str, np.ndarray]:
    """The robot's walk with the image's controller, sampled on the device's 1 ms clock
    (``TELEMETRY_RATE``, whatever the experiment records at), on ``terrain`` (the
    experiment's floor by default): in the device's integers, or (``"float"``) the same tables
    in double precision — the simulation a telemetry record is drawn beside."""
    ctrl = controller_of(decode(image))
    events: list[tuple[int, list[int]]] = []  # (phase, section state in Q16) of each event
    if arithmetic == "device":
        policy = FixedPointController(ctrl).policy(events)
    else:
        policy = float_policy(ctrl)
    engine = exp.engine(record_rate=TELEMETRY_RATE)
    start = np.asarray(ctrl.gait_state[0], dtype=float)
    floor = terrain if terrain is not None else exp.terrain.to_terrain()
    walk = simulate(engine, policy, start, floor, steps)
    ex = expand(walk)
    q = ex.q
    phi = joint_angle_rows(q)
    switches = np.where(ex.stance_leg == 0, 1, 2).astype(np.uint8)
    return {
        "t": ex.t,
        "phase": ex.phase,
        "stance_leg": ex.stance_leg,
        "phi": phi,
        "switches": switches,
        "actuators": ex.actuators,
        "heel_strikes": walk.ev_t[walk.ev_kind == hy.EV_C],
        "event": segments(walk),  # the policy is asked once a segment, at its start
        "event_phase": np.array([e[0] for e in events], dtype=np.int64),
        "event_section": np.array([e[1] for e in events], dtype=np.int64).reshape(-1, 4),
    }


def _joints_q10(phi: np.ndarray) -> list[int]:
    """The joints as the device reports them: read in Q16, then Q10 rounded (add half, shift)."""
    return [_sat16(_rshift_round(_sensor(float(v), 16, 32), 6)) for v in phi]


def _index(samples: dict[str, np.ndarray], t: np.ndarray | float) -> np.ndarray:
    """The sample in force at each time t: the last at or before it."""
    return np.clip(np.searchsorted(samples["t"], t, side="right") - 1, 0, samples["t"].size - 1)


def at(samples: dict[str, np.ndarray], t: np.ndarray) -> dict[str, np.ndarray]:
    """The samples in force at times t, as the device sends them."""
    i = _index(samples, t)
    return {k: samples[k][i] for k in ("phase", "stance_leg", "phi", "actuators")}


def payload(samples: dict[str, np.ndarray], t: float) -> bytes:
    """The telemetry payload at time t (the last sample at or before it)."""
    i = int(_index(samples, t))
    vals = _joints_q10(samples["phi"][i])
    acts = [_sensor(float(v)) for v in samples["actuators"][i]]
    return struct.pack(
        "<IBB3hB6h",
        round(t * 1000),
        int(samples["phase"][i]),
        int(samples["stance_leg"][i]),
        *vals,
        int(samples["switches"][i]),
        *acts,
    )


def parse(data: bytes) -> dict[str, object]:
    v = struct.unpack("<IBB3hB6h", data)
    return {
        "time_ms": v[0],
        "phase": v[1],
        "stance_leg": v[2],
        "phi": np.array(v[3:6]) / ONE,
        "switches": v[6],
        "actuators": np.array(v[7:13]) / ONE,
    }


ROBOT_MAGIC = b"PDWR"
ROBOT_VERSION = 1
ROBOT_ROW = struct.Struct("<BBBBI3i4i")  # hal_host.c's row: 36 bytes


def robot_table(samples: dict[str, np.ndarray], image_crc: int) -> bytes:
    """The walk as the C device's host port reads its sensors (firmware/hal_host.c): a
    16-byte header (``PDWR``, version 1, the image's CRC-32, the row count), then one row
    per millisecond of stream time m, the sample in force at m / 1000 s as ``payload``
    takes it: phase, stance leg, switches, the phase its event started, the event's index,
    the joints in Q16 and the event's section state in Q16 (the policy's input)."""
    n = int(np.floor(samples["t"][-1] * 1000.0)) + 2  # the last row holds for ever after
    idx = _index(samples, np.arange(n) / 1000.0)
    rows = [struct.pack("<4sIII", ROBOT_MAGIC, ROBOT_VERSION, image_crc, n)]
    for i in idx:
        k = int(samples["event"][i])
        rows.append(
            ROBOT_ROW.pack(
                int(samples["phase"][i]),
                int(samples["stance_leg"][i]),
                int(samples["switches"][i]),
                int(samples["event_phase"][k]),
                k,
                *(_sensor(float(v), 16, 32) for v in samples["phi"][i]),
                *(int(v) for v in samples["event_section"][k]),
            )
        )
    return b"".join(rows)
