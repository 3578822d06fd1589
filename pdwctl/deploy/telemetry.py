"""TELEMETRY: the emulated robot walking with the active image's policy in Q10, as frames.

Payload (docs/protocol.md): time ms u32, phase u8, stance leg u8, φ1 φ3 φ4 (Q10), foot switches
u8 (bit 0 leg 0, bit 1 leg 1), then k and φ̄ applied to the 3 actuators as 6 × Q10 in the
action vector's order [k1, k3, k4, φ̄1, φ̄3, φ̄4].
"""

from __future__ import annotations

import struct
from typing import Literal

import numpy as np

from ..config import Experiment
from ..walker import hybrid as hy
from ..walker.simulate import Engine, expand, simulate
from ..walker.terrain import Terrain
from .fixed import ONE, FixedPointController, _sensor, float_policy
from .image import controller_of, decode


def walk_samples(
    exp: Experiment,
    image: bytes,
    steps: int = 40,
    terrain: Terrain | None = None,
    arithmetic: Literal["device", "float"] = "device",
) -> dict[str, np.ndarray]:
    """The robot's walk with the image's controller, at the record rate, on ``terrain`` (the
    experiment's floor by default): in the device's integers, or (``"float"``) the same tables
    in double precision — the simulation a telemetry record is drawn beside."""
    ctrl = controller_of(decode(image))
    policy = FixedPointController(ctrl).policy() if arithmetic == "device" else float_policy(ctrl)
    engine = Engine(exp.to_walker(), exp.to_settings())
    start = np.asarray(ctrl.gait_state[0], dtype=float)
    floor = terrain if terrain is not None else exp.terrain.to_terrain()
    walk = simulate(engine, policy, start, floor, steps)
    ex = expand(walk)
    q = ex.q
    phi = np.c_[q[:, 5] - q[:, 2], q[:, 5] - q[:, 3], q[:, 4] - q[:, 3]]
    switches = np.where(ex.stance_leg == 0, 1, 2).astype(np.uint8)
    return {
        "t": ex.t,
        "phase": ex.phase,
        "stance_leg": ex.stance_leg,
        "phi": phi,
        "switches": switches,
        "actuators": ex.actuators,
        "heel_strikes": walk.ev_t[walk.ev_kind == hy.EV_C],
    }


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
    vals = [_sensor(float(v)) for v in samples["phi"][i]]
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
