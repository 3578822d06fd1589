"""A search bound: how well could any controller over FAL's action set walk a floor?

FAL chooses, at every event, offsets U (swing-hip φ̄ from Table III's 7, swing-hip k from 7,
swing-knee φ̄ from 3) around the target gait. The search is given far more than FAL has: it
knows the floor ahead and tries every one of the 147 offsets for the next step (the same U in
all three phases of it). ``greedy`` keeps the child that lands nearest the target's section
state (distance scaled by the partition widths); ``depth_first`` backtracks over the best
``branch`` children per step within ``budget`` step simulations. A floor the search cannot
walk is beyond FAL's action set around that gait, whatever it learns.

``greedy_per_output`` knows the floor too, but chooses each output on its own with the other
two at zero, as FAL's three independent learners and eq. 17 see the offsets.

``without_foresight`` is the reactive counterpart: it knows the robot's whole state and the
floor's distribution but not the floor ahead; at each step it takes the offset whose step
succeeds on most of ``samples`` next footholds drawn from that distribution (ties: nearest
the target), then walks the real floor with it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .config import Experiment
from .learning.train_fal import TargetGait, apply_offsets
from .walker import hybrid as hy
from .walker.simulate import Engine, Stepper


@dataclass(frozen=True)
class SearchResult:
    walked: bool  # reached the step count
    deepest: int  # most steps any branch reached


class StepSearch:
    """Whole-step offsets over FAL's action set on known footholds."""

    def __init__(self, exp: Experiment, target: TargetGait) -> None:
        cfg = exp.fal
        self.engine = Engine(exp.to_walker(), exp.to_settings())
        self.target = target
        self.offsets = [
            np.array(u) for u in itertools.product(cfg.phi_hip, cfg.k_hip, cfg.phi_knee)
        ]
        self.widths = cfg.widths()
        self.values = cfg.output_values()

    def step(self, section: np.ndarray, heights: np.ndarray, u: np.ndarray) -> np.ndarray | None:
        """The section after one step with offsets u on footholds ``heights`` (k−1, k, k+1)."""
        st = Stepper(self.engine, section, np.r_[heights, 0.0])
        for p in range(3):
            if st.advance(apply_offsets(self.target.actions[p], u)) != hy.OK:
                return None
        return st.post_heel[-1]

    def children(self, section: np.ndarray, heights: np.ndarray) -> list[np.ndarray]:
        """Every offset's next section that did not fail, nearest the target's first."""
        goal = self.target.fixed_point
        kids = [s for s in (self.step(section, heights, u) for u in self.offsets) if s is not None]
        return sorted(kids, key=lambda s: float(np.sum(((s - goal) / self.widths) ** 2)))

    def greedy(self, heights: np.ndarray, steps: int) -> SearchResult:
        s, n = self.target.fixed_point.copy(), 0
        while n < steps:
            kids = self.children(s, heights[n : n + 3])
            if not kids:
                break
            s, n = kids[0], n + 1
        return SearchResult(n >= steps, n)

    def greedy_per_output(self, heights: np.ndarray, steps: int) -> SearchResult:
        """``greedy``, but each output chosen on its own, the other two at their zero offset,
        as FAL's three independent learners and eq. 17's initialisation see them."""
        goal = self.target.fixed_point
        zero = np.array([v[np.argmin(np.abs(v))] for v in self.values])
        s, n = goal.copy(), 0
        while n < steps:
            here = heights[n : n + 3]
            u = zero.copy()
            for k, values in enumerate(self.values):
                best, nearest = zero[k], np.inf
                for value in values:
                    trial = zero.copy()
                    trial[k] = value
                    s1 = self.step(s, here, trial)
                    d = np.inf if s1 is None else float(np.sum(((s1 - goal) / self.widths) ** 2))
                    if d < nearest:
                        best, nearest = value, d
                u[k] = best
            s1 = self.step(s, here, u)
            if s1 is None:
                break
            s, n = s1, n + 1
        return SearchResult(n >= steps, n)

    def depth_first(
        self, heights: np.ndarray, steps: int, branch: int = 4, budget: int = 15000
    ) -> SearchResult:
        evals, deepest = 0, 0

        def dfs(s: np.ndarray, n: int) -> bool:
            nonlocal evals, deepest
            deepest = max(deepest, n)
            if n == steps:
                return True
            if evals + len(self.offsets) > budget:
                return False
            evals += len(self.offsets)
            return any(dfs(c, n + 1) for c in self.children(s, heights[n : n + 3])[:branch])

        return SearchResult(dfs(self.target.fixed_point.copy(), 0), deepest)

    def without_foresight(
        self,
        heights: np.ndarray,
        steps: int,
        kind: str,
        low: float,
        high: float,
        rng: np.random.Generator,
        samples: int = 6,
    ) -> SearchResult:
        goal = self.target.fixed_point
        s, n = goal.copy(), 0
        while n < steps:
            here = heights[n : n + 2]
            draws = rng.uniform(low, high, size=samples)
            nexts = here[1] + draws if kind == "steps" else draws
            best, best_key = None, None
            for u in self.offsets:
                ok, near = 0, np.inf
                for h in nexts:
                    s1 = self.step(s, np.r_[here, h], u)
                    if s1 is not None:
                        ok += 1
                        near = min(near, float(np.sum(((s1 - goal) / self.widths) ** 2)))
                key = (-ok, near)
                if best_key is None or key < best_key:
                    best, best_key = u, key
            s1 = self.step(s, heights[n : n + 3], best)
            if s1 is None:
                break
            s, n = s1, n + 1
        return SearchResult(n >= steps, n)
