"""Watkins's Q(λ), tabular, as docs/learning.md settles eq. 9 (Sutton & Barto, sec. 12.10).

After choosing a' ε-greedily in s', a* = argmax Q(s', ·), with a* = a' when a' ties for the
max; δ = r + γ Q(s', a*) − Q(s, a); e(s, a) += 1 (or = 1, replacing traces); Q += β δ e for
all pairs; then e ← γλ e if a' = a*, else e ← 0 (the trace is cut after an exploratory
action). At a terminal transition δ = r − Q(s, a).
"""

from __future__ import annotations

import numpy as np


class TemporalDifference:
    """What both learners share: step size β, discount γ, trace decay λ, ε-greedy
    exploration, and the generator it draws from (seeded by the caller)."""

    def __init__(
        self, beta: float, gamma: float, lam: float, epsilon: float, rng: np.random.Generator | None
    ) -> None:
        self.beta = beta
        self.gamma = gamma
        self.lam = lam
        self.epsilon = epsilon
        self.rng = rng if rng is not None else np.random.default_rng(0)


class QLambda(TemporalDifference):
    """Tabular Watkins Q(λ) over states × actions, with a mask of the actions valid in each state.

    The constructor only stores; ``reset`` starts an episode. Learned state ends in ``_``.
    """

    def __init__(
        self,
        valid: np.ndarray,
        beta: float = 0.2,
        gamma: float = 0.95,
        lam: float = 0.5,
        epsilon: float = 0.1,
        replacing: bool = False,
        rng: np.random.Generator | None = None,
    ) -> None:
        super().__init__(beta, gamma, lam, epsilon, rng)
        self.valid = np.asarray(valid, dtype=bool)
        self.replacing = replacing
        self.q_ = np.zeros(self.valid.shape)
        self.e_ = np.zeros(self.valid.shape)

    def reset(self) -> None:
        """Start an episode: no eligibility carried over."""
        self.e_[...] = 0.0

    def greedy(self, s: int) -> np.ndarray:
        """The valid actions of s that tie for the largest Q."""
        q = np.where(self.valid[s], self.q_[s], -np.inf)
        return np.flatnonzero(q == q.max())

    def act(self, s: int) -> int:
        """ε-greedy: a random valid action with probability ε, else a greedy one (random ties)."""
        if self.rng.random() < self.epsilon:
            return int(self.rng.choice(np.flatnonzero(self.valid[s])))
        return int(self.rng.choice(self.greedy(s)))

    def update(self, s: int, a: int, r: float, s2: int | None, a2: int | None) -> float:
        """One Watkins update for (s, a, r, s', a'); s2 None is a terminal transition.

        Returns δ.
        """
        if s2 is None:
            delta = r - self.q_[s, a]
            keep = False
        else:
            best = self.greedy(s2)
            a_star = a2 if a2 in best else int(best[0])
            delta = r + self.gamma * self.q_[s2, a_star] - self.q_[s, a]
            keep = a2 == a_star  # decided before the update, as Watkins's algorithm does
        if self.replacing:
            self.e_[s, a] = 1.0
        else:
            self.e_[s, a] += 1.0
        self.q_ += self.beta * delta * self.e_
        if keep:
            self.e_ *= self.gamma * self.lam
        else:
            self.e_[...] = 0.0
        return float(delta)
