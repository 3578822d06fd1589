"""The trained fuzzy policy: U = Σ α p*, every rule's best local action weighted by its truth
value at the event that starts a phase, added to the target gait's action (eq. 15)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..walker.engine import Policy, section_of
from .fis import N_RULES, truth_values
from .target import TargetGait, apply_offsets


def greedy_fis(
    target: TargetGait,
    best: Sequence[np.ndarray],
    centres: np.ndarray,
    block: Callable[[int, int], int] | None = None,
    per_step: bool = False,
    truth: Callable[[np.ndarray, np.ndarray], np.ndarray] = truth_values,
) -> Policy:
    """The greedy policy of the rule tables ``best`` (one per output: φ̄3, k3, φ̄4 offsets;
    N_RULES rows per rule base) as a simulator controller. ``block(step, phase)`` picks the
    rule base (None: the one shared base); with ``per_step`` the offsets are decided at the
    step's first event (phase 1) and held through its phases. ``truth``: the truth values'
    implementation, fis.truth_values or the learners' compiled one (the same numbers, bit
    for bit; 1 µs against 32 µs an event, which an evaluation pays at every event)."""
    tables = [np.asarray(b, dtype=float) for b in best]
    c = np.ascontiguousarray(centres, dtype=np.float64)
    held = {"u": np.zeros(3)}

    def policy(step: int, phase: int, y: np.ndarray, ground: np.ndarray) -> np.ndarray:
        if phase == 1 or not per_step:
            rows = slice(0, N_RULES)
            if block is not None:
                b = block(step, phase)
                rows = slice(b * N_RULES, (b + 1) * N_RULES)
            alpha = truth(target.state[phase - 1] - section_of(y), c)
            held["u"] = np.array([alpha @ t[rows] for t in tables])
        return apply_offsets(target.actions[phase - 1], held["u"])

    return policy
