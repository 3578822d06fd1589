"""Watkins's Q(λ), tabular, as docs/learning.md settles eq. 9 (Sutton & Barto, sec. 12.10).

After choosing a' ε-greedily in s', a* = argmax Q(s', ·), with a* = a' when a' ties for the
max; δ = r + γ Q(s', a*) − Q(s, a); e(s, a) += 1 (or = 1, replacing traces); Q += β δ e for
all pairs; then e ← γλ e if a' = a*, else e ← 0 (the trace is cut after an exploratory
action). At a terminal transition δ = r − Q(s, a).
"""

from __future__ import annotations

import numpy as np

from ..walker import compiled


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
        return greedy(self.q_, self.valid, s)

    def act(self, s: int) -> int:
        """ε-greedy: a random valid action with probability ε, else a greedy one (random ties)."""
        return act(self.q_, self.valid, s, self.epsilon, self.rng)

    def update(self, s: int, a: int, r: float, s2: int | None, a2: int | None) -> float:
        """One Watkins update for (s, a, r, s', a'); s2 None is a terminal transition.

        Returns δ.
        """
        rates = np.array([self.beta, self.gamma, self.lam])
        s2, a2 = (-1, -1) if s2 is None else (s2, a2 if a2 is not None else -1)
        return float(update(self.q_, self.e_, self.valid, s, a, r, s2, a2, rates, self.replacing))


# The compiled Q(λ): QLambda above and learn-gait's compiled trial (gait_kernel) both run it.
@compiled
def greedy(q: np.ndarray, valid: np.ndarray, s: int) -> np.ndarray:
    """The valid actions of s that tie for the largest Q."""
    n = q.shape[1]
    best = -np.inf
    for j in range(n):
        if valid[s, j] and q[s, j] > best:
            best = q[s, j]
    out = np.empty(n, dtype=np.int64)
    c = 0
    for j in range(n):
        if valid[s, j] and q[s, j] == best:
            out[c] = j
            c += 1
    return out[:c]


@compiled
def act(q: np.ndarray, valid: np.ndarray, s: int, epsilon: float, rng: np.random.Generator) -> int:
    """ε-greedy: a uniform choice among the valid actions with probability ε, else among the
    tied-greedy ones. numba's ``Generator`` shares NumPy's bit generator and algorithms, so
    ``random()`` and ``integers(0, n)`` draw as NumPy does (``choice`` over n items is
    ``integers(0, n)``)."""
    if rng.random() < epsilon:
        idx = np.flatnonzero(valid[s])
        return int(idx[rng.integers(0, idx.size)])
    best = greedy(q, valid, s)
    return int(best[rng.integers(0, best.size)])


@compiled
def update(
    q: np.ndarray,
    e: np.ndarray,
    valid: np.ndarray,
    s: int,
    a: int,
    r: float,
    s2: int,
    a2: int,
    rates: np.ndarray,
    replacing: bool,
) -> float:
    """One Watkins update, s2 < 0 for a terminal transition; ``rates`` = (β, γ, λ).
    Returns δ."""
    beta, gamma, lam = rates[0], rates[1], rates[2]
    if s2 < 0:
        delta = r - q[s, a]
        keep = False
    else:
        best = greedy(q, valid, s2)
        a_star = int(best[0])
        for b in best:
            if b == a2:
                a_star = a2
        delta = r + gamma * q[s2, a_star] - q[s, a]
        keep = a2 == a_star
    if replacing:
        e[s, a] = 1.0
    else:
        e[s, a] += 1.0
    step = beta * delta
    for i in range(q.shape[0]):
        for j in range(q.shape[1]):
            q[i, j] += step * e[i, j]
    if keep:
        decay = gamma * lam
        for i in range(e.shape[0]):
            for j in range(e.shape[1]):
                e[i, j] *= decay
    else:
        e[...] = 0.0
    return delta
