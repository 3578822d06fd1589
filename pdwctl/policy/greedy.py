"""The trained fuzzy policy: U = Σ α p*, every rule's best local action weighted by its truth
value at the event that starts a phase, added to the target gait's action (eq. 15)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..walker.engine import Policy, section_of
from .kernel import N_RULES, apply_offsets_into, greedy_u, truth_values_into
from .target import TargetGait


def greedy_fis(
    target: TargetGait,
    best: Sequence[np.ndarray],
    centres: np.ndarray,
    block: Callable[[int, int], int] | None = None,
    per_step: bool = False,
) -> Policy:
    """The greedy policy of the rule tables ``best`` (one per output: φ̄3, k3, φ̄4 offsets;
    N_RULES rows per rule base) as a simulator controller. ``block(step, phase)`` picks the
    rule base (None: the one shared base); with ``per_step`` the offsets are decided at the
    step's first event (phase 1) and held through its phases. The arithmetic is
    ``kernel``'s, the one the learners' compiled trials walk (1 µs an event where NumPy's
    outer products took 32 µs, which an evaluation pays at every event)."""
    tables = tuple(np.ascontiguousarray(b, dtype=np.float64) for b in best)
    if len(tables) != 3 or any(t.shape != tables[0].shape for t in tables):
        raise ValueError("greedy_fis: three rule tables of one shape (φ̄3, k3, φ̄4 offsets)")
    c = np.ascontiguousarray(centres, dtype=np.float64)
    states = np.ascontiguousarray(target.state, dtype=np.float64)
    actions = np.ascontiguousarray(target.actions, dtype=np.float64)
    alpha = np.zeros(tables[0].size)  # every rule base's rows; the acting one set each event
    u = np.zeros(3)

    def policy(step: int, phase: int, y: np.ndarray, ground: np.ndarray) -> np.ndarray:
        if phase == 1 or not per_step:
            b = 0 if block is None else block(step, phase)
            if not 0 <= b < alpha.size // N_RULES:
                raise IndexError(f"rule base {b} of {alpha.size // N_RULES}")
            truth_values_into(states[phase - 1] - section_of(y), c, b, alpha)
            greedy_u(tables, alpha, b, u)
        a = np.empty(6)
        apply_offsets_into(actions[phase - 1], u, a)
        return a

    return policy
