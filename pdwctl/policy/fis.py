"""The fuzzy inference system of FAL: strong triangular partitions and product rules.

Each input has three triangles with centres (c0, c1, c2) (Table II); it is clamped to the
outer centres, so the shoulders saturate. Membership degrees of one input always sum to 1,
and the truth value of rule (m0, m1, m2, m3) is their product, so the 81 truth values sum to
1 too. Rule index = Σ m_i 3^(3−i), m_i ∈ {0 low, 1 zero, 2 high} (docs/protocol.md's order).
"""

from __future__ import annotations

import numpy as np

N_INPUTS = 4
N_MF = 3
N_RULES = N_MF**N_INPUTS


def memberships(x: float, centres: np.ndarray) -> np.ndarray:
    """Degrees of one input in a strong triangular partition with these centres (increasing;
    Table II's three, low, zero, high, or the perceptive option's rise sets), clamped to the
    outer centres: at most two are non-zero, and they sum to 1."""
    c = np.asarray(centres, dtype=float)
    v = min(max(x, c[0]), c[-1])
    j = min(int(np.searchsorted(c, v, side="right")) - 1, c.size - 2)
    t = (v - c[j]) / (c[j + 1] - c[j])
    mu = np.zeros(c.size)
    mu[j], mu[j + 1] = 1.0 - t, t
    return mu


def truth_values(x: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """α (81,): the truth value of every rule for the input vector x (4,)."""
    alpha = np.ones(1)
    for i in range(N_INPUTS):
        alpha = np.outer(alpha, memberships(float(x[i]), centres[i])).ravel()
    return alpha


def rule_centre(rule: int, centres: np.ndarray) -> np.ndarray:
    """The input that activates ``rule`` alone: its triangles' centres."""
    idx = [(rule // N_MF ** (N_INPUTS - 1 - i)) % N_MF for i in range(N_INPUTS)]
    return np.array([centres[i][idx[i]] for i in range(N_INPUTS)])
