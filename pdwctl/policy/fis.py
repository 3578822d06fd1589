"""The fuzzy inference system of FAL: strong triangular partitions and product rules.

Each input has three triangles with centres (c0, c1, c2) (Table II); it is clamped to the
outer centres, so the shoulders saturate. Membership degrees of one input always sum to 1,
and the truth value of rule (m0, m1, m2, m3) is their product, so the 81 truth values sum to
1 too. Rule index = Σ m_i 3^(3−i), m_i ∈ {0 low, 1 zero, 2 high} (docs/protocol.md's order).
The arithmetic is ``kernel``'s: ``truth_values(err (4,), centres (4, 3))`` is α (81,).
"""

from __future__ import annotations

import numpy as np

from .kernel import N_INPUTS, N_MF, N_RULES, memberships_into, truth_values

__all__ = ["N_INPUTS", "N_MF", "N_RULES", "memberships", "rule_centre", "truth_values"]


def memberships(x: float, centres: np.ndarray) -> np.ndarray:
    """Degrees of one input in a strong triangular partition with these centres (increasing;
    Table II's three, low, zero, high, or the perceptive option's rise sets), clamped to the
    outer centres: at most two are non-zero, and they sum to 1 (``kernel.memberships_into``)."""
    c = np.ascontiguousarray(centres, dtype=np.float64)
    mu = np.empty(c.size)
    memberships_into(float(x), c, mu)
    return mu


def rule_centre(rule: int, centres: np.ndarray) -> np.ndarray:
    """The input that activates ``rule`` alone: its triangles' centres."""
    idx = [(rule // N_MF ** (N_INPUTS - 1 - i)) % N_MF for i in range(N_INPUTS)]
    return np.array([centres[i][idx[i]] for i in range(N_INPUTS)])
