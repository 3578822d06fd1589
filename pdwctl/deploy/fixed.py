"""The policy as the DSP evaluates it: integers only (no FPU on the TMS320LF2407A).

docs/protocol.md fixes the image's tables in Q10; how the firmware reads its sensors and
evaluates the rules is the firmware's own business, and this module is its reference (the C
in ``firmware/pdw_fis.c`` is the same arithmetic, tested bit for bit against it):

- The measured section state is kept at a finer scale than the tables, in 32-bit Q16 words
  (TI's IQmath habit: the 2407A's accumulator and product register are 32 bits). Table II's
  triangles are 0.08 rad and 0.24 rad/s wide and Table III moves the swing hip by up to
  1.2 rad across one of them, so the FIS multiplies an input error by ~15: read in Q10, one
  input LSB moves the command by ~15 LSB (measured: commands up to 10 LSB off the float
  policy's, against ≤ 0.67 LSB in Q16; tests/deploy/test_fixed_point.py).
- The error θe = θ_p^d − θ is formed in Q16 (the target and the centres shifted up by 6).
  Memberships are Q14 (16384 = 1, fits a 16-bit word), rounded, the two of a strong partition
  summing to exactly 16384. A rule's truth value is the product of its four memberships,
  rounded back to Q14 after each multiplication; U = Σ α_i p_i (Q14 × Q10 in the 32-bit
  accumulator, at most 16 rules active) rounded to Q10.
- A = A_p^d + U in Q10, the swing-hip stiffness kept ≥ 0, every setting saturated to 16 bits.

Rounding is "add half, shift right arithmetically" throughout, as the C2xx does with sign
extension on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .image import Controller, q10

ONE = 1024  # Q10: the tables and the actuator settings
MU_BITS = 14
MU_ONE = 1 << MU_BITS  # Q14: memberships and truth values
INPUT_BITS = 16  # the measured state, 32-bit words
INPUT_SHIFT = INPUT_BITS - 10


def _q(values: np.ndarray, what: str) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    return np.array([q10(float(x), what) for x in v.ravel()], dtype=np.int64).reshape(v.shape)


def _sensor(x: float, bits: int = 10, word: int = 16) -> int:
    """A measured quantity in Q``bits``, rounded to nearest, saturated to a ``word``-bit
    register."""
    raw = int(np.floor(abs(x) * (1 << bits) + 0.5)) * (1 if x >= 0 else -1)
    top = 1 << (word - 1)
    return max(-top, min(top - 1, raw))


def _rshift_round(x: int, bits: int) -> int:
    return (x + (1 << (bits - 1))) >> bits


def _sat16(x: int) -> int:
    return max(-32768, min(32767, x))


def memberships(e: int, c0: int, c1: int, c2: int) -> tuple[int, int, int]:
    """Q14 degrees (low, zero, high) of an error e in a strong partition (same scale as e)."""
    e = min(max(e, c0), c2)
    if e <= c1:
        d = c1 - c0
        low = ((c1 - e) * MU_ONE + d // 2) // d
        return low, MU_ONE - low, 0
    d = c2 - c1
    high = ((e - c1) * MU_ONE + d // 2) // d
    return 0, MU_ONE - high, high


class FixedPointController:
    """The image's tables in Q10 and the integer arithmetic of the device."""

    def __init__(self, ctrl: Controller) -> None:
        self.state = _q(ctrl.gait_state, "gait state")
        self.actions = _q(ctrl.gait_actions, "gait action")
        self.centres = _q(ctrl.centres, "partition centre")
        self.values = [
            _q(ctrl.phi_hip, "phi_hip"),
            _q(ctrl.k_hip, "k_hip"),
            _q(ctrl.phi_knee, "phi_knee"),
        ]
        self.rules = np.asarray(ctrl.rules, dtype=np.int64)

    def read(self, theta: np.ndarray) -> list[int]:
        """The sensors: the section state (θ1, θ3, θ̇1, θ̇3) in 32-bit Q16."""
        return [_sensor(float(theta[i]), INPUT_BITS, 32) for i in range(4)]

    def offsets_raw(self, phase: int, measured: list[int]) -> np.ndarray:
        """U in Q10 from the sensor readings in Q16 (what the C evaluates)."""
        mu = []
        for i in range(4):
            s = INPUT_SHIFT
            e = (int(self.state[phase - 1, i]) << s) - measured[i]
            c0, c1, c2 = (int(x) << s for x in self.centres[i])
            mu.append(memberships(e, c0, c1, c2))
        acc = [0, 0, 0]
        for m0 in range(3):
            for m1 in range(3):
                a01 = _rshift_round(mu[0][m0] * mu[1][m1], MU_BITS)
                if not a01:
                    continue
                for m2 in range(3):
                    a012 = _rshift_round(a01 * mu[2][m2], MU_BITS)
                    if not a012:
                        continue
                    for m3 in range(3):
                        alpha = _rshift_round(a012 * mu[3][m3], MU_BITS)
                        if not alpha:
                            continue
                        rule = m0 * 27 + m1 * 9 + m2 * 3 + m3
                        for k in range(3):
                            acc[k] += alpha * int(self.values[k][self.rules[rule, k]])
        return np.array([_sat16(_rshift_round(a, MU_BITS)) for a in acc], dtype=np.int64)

    def offsets(self, phase: int, theta: np.ndarray) -> np.ndarray:
        """U in Q10 for the section state θ measured at the event that starts ``phase``."""
        return self.offsets_raw(phase, self.read(theta))

    def action_raw(self, phase: int, measured: list[int]) -> np.ndarray:
        """A = A_p^d + U in Q10 ([k1, k3, k4, φ̄1, φ̄3, φ̄4]) from Q16 sensor readings."""
        u = self.offsets_raw(phase, measured)
        a = self.actions[phase - 1].copy()
        a[4] = _sat16(int(a[4] + u[0]))
        a[1] = _sat16(max(0, int(a[1] + u[1])))
        a[5] = _sat16(int(a[5] + u[2]))
        return a

    def action_q(self, phase: int, theta: np.ndarray) -> np.ndarray:
        """A = A_p^d + U in Q10 for the section state θ measured at the event that starts
        ``phase``."""
        return self.action_raw(phase, self.read(theta))

    def policy(
        self, readings: list[tuple[int, list[int]]] | None = None
    ) -> Callable[[int, int, np.ndarray, np.ndarray], np.ndarray]:
        """The controller as a simulator policy: the device's arithmetic, actions in floats;
        each (phase, sensor readings) it is asked with is appended to ``readings``."""
        from ..walker.engine import section_of

        def act(step: int, phase: int, y: np.ndarray, ground: np.ndarray) -> np.ndarray:
            measured = self.read(section_of(y))
            if readings is not None:
                readings.append((phase, measured))
            return self.action_raw(phase, measured) / ONE

        return act


def float_policy(ctrl: Controller) -> Callable[[int, int, np.ndarray, np.ndarray], np.ndarray]:
    """The same tables in double precision: the policy the device's integers approximate."""
    from ..policy.greedy import greedy_fis
    from ..policy.target import TargetGait

    rules = np.asarray(ctrl.rules)
    best = [
        np.asarray(v)[rules[:, k]] for k, v in enumerate((ctrl.phi_hip, ctrl.k_hip, ctrl.phi_knee))
    ]
    state, actions, centres = (
        np.asarray(a, dtype=float) for a in (ctrl.gait_state, ctrl.gait_actions, ctrl.centres)
    )
    return greedy_fis(TargetGait(state, actions, np.zeros(4)), best, centres)
