"""Fuzzy advantage learning (paper sec. III.B, docs/learning.md): eqs. 11–14 and 17.

Three independent learners, one per output (swing-hip φ̄ offset, swing-hip stiffness offset,
swing-knee φ̄ offset), share the rules' truth values and the reward; each has its own
advantage table w (81 × n), eligibility traces and TD error. Each rule picks one local action
per output, ε-greedy on w; then U = Σ α_i p_i (eq. 11), V = Σ α_i w_i(p_i) (eq. 12) and
V* = Σ α_i max_j w_i(j). Eq. 13 with Baird's advantage learning (the printed W* is γ V*):
e = Γ [r + γ V*(s')] − (Γ − 1) V*(s) − V(s, U); Γ = 1 is fuzzy Q-learning. Eq. 14: w += β e Φ,
the traces Φ decaying by γλ and gaining α_i at each rule's chosen action.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..policy.fis import N_RULES
from .qlambda import TemporalDifference


class OutputLearner:
    """One output's advantage table over the rules' local actions."""

    def __init__(self, values: np.ndarray, n_rules: int = N_RULES) -> None:
        self.values = np.asarray(values, dtype=float)
        self.w_ = np.zeros((n_rules, self.values.size))
        self.trace_ = np.zeros_like(self.w_)
        self.chosen_ = np.zeros(n_rules, dtype=np.int64)

    def choose(self, alpha: np.ndarray, epsilon: float, rng: np.random.Generator) -> float:
        """Pick a local action in every active rule (ε-greedy); returns U (eq. 11)."""
        for i in np.flatnonzero(alpha):
            row = self.w_[i]
            if rng.random() < epsilon:
                self.chosen_[i] = rng.integers(row.size)
            else:
                best = np.flatnonzero(row == row.max())
                self.chosen_[i] = best[0] if best.size == 1 else rng.choice(best)
        return float(alpha @ self.values[self.chosen_])

    def v(self, alpha: np.ndarray) -> float:
        """V(s, U) of the chosen actions (eq. 12)."""
        return float(alpha @ self.w_[np.arange(self.w_.shape[0]), self.chosen_])

    def v_star(self, alpha: np.ndarray) -> float:
        """V*(s) = Σ α_i max_j w_i(j)."""
        return float(alpha @ self.w_.max(axis=1))


class FAL(TemporalDifference):
    """The three output learners and their shared update (eqs. 13–14)."""

    def __init__(
        self,
        outputs: list[np.ndarray],
        beta: float = 0.2,
        gamma: float = 0.95,
        lam: float = 0.5,
        big_gamma: float = 3.0,
        epsilon: float = 0.1,
        rng: np.random.Generator | None = None,
        n_rules: int = N_RULES,
    ) -> None:
        super().__init__(beta, gamma, lam, epsilon, rng)
        self.learners = [OutputLearner(v, n_rules) for v in outputs]
        self.big_gamma = big_gamma
        self._alpha: np.ndarray | None = None

    def reset(self) -> None:
        for lr in self.learners:
            lr.trace_[...] = 0.0
        self._alpha = None

    def act(self, alpha: np.ndarray) -> np.ndarray:
        """Choose every output's action for the state with truth values α; mark the traces."""
        u = np.array([lr.choose(alpha, self.epsilon, self.rng) for lr in self.learners])
        for lr in self.learners:
            lr.trace_ *= self.gamma * self.lam
            rows = np.arange(alpha.size)
            lr.trace_[rows, lr.chosen_] += alpha
        self._alpha = alpha
        return u

    def update(self, r: float, alpha_next: np.ndarray | None) -> np.ndarray:
        """The TD errors (eq. 13) of the last action given reward r and the next state's α
        (None: terminal, V*(s') = 0), applied to every w along its traces (eq. 14)."""
        alpha = self._alpha
        g = self.big_gamma
        errors = np.zeros(len(self.learners))
        for k, lr in enumerate(self.learners):
            v_next = 0.0 if alpha_next is None else lr.v_star(alpha_next)
            e = g * (r + self.gamma * v_next) - (g - 1.0) * lr.v_star(alpha) - lr.v(alpha)
            lr.w_ += self.beta * e * lr.trace_
            errors[k] = e
        return errors


def init_advantages(
    errors: Callable[[int, int, int], float],
    learners: list[OutputLearner],
) -> None:
    """Eq. 17: w_ij = −e_ij / Σ_k e_ik, e_ij the state error after one phase with local
    action j of rule i (every other output at its zero action), a zero sum leaving w at 0.

    ``errors(rule, output, j)`` runs that short simulation.
    """
    for k, lr in enumerate(learners):
        for i in range(lr.w_.shape[0]):
            e = np.array([errors(i, k, j) for j in range(lr.values.size)])
            total = e.sum()
            lr.w_[i] = -e / total if total > 0 else 0.0
