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

``trial_bound`` is the ideal model-free learner of one fixed floor, the bound on what any
trial learner over these offsets needs: every trial walks the real floor from the fixed
point, replaying the offsets chosen so far; beyond them it takes, step by step, the best
untried offset by a one-step model prior (the distance to the target after one simulated
step from the state reached, on a floor assumed flat ahead: the kind of knowledge eq. 17
uses). A fall teaches it only where it fell: the next trial takes the next offset there, and
after ``branch`` offsets have fallen at a step it backtracks one step. Prior simulations are
model knowledge and are not counted; trials on the real floor are.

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
from .policy.target import TargetGait, apply_offsets
from .walker import hybrid as hy
from .walker.engine import Stepper


@dataclass(frozen=True)
class SearchResult:
    walked: bool  # reached the step count
    deepest: int  # most steps any branch reached


@dataclass(frozen=True)
class TrialResult:
    walked: bool  # a trial walked the step count within the trial budget
    trials: int  # trials used: the one that walked, or every trial of the budget
    deepest: int  # most steps any trial reached


class StepSearch:
    """Whole-step offsets over FAL's action set on known footholds."""

    def __init__(self, exp: Experiment, target: TargetGait) -> None:
        cfg = exp.fal
        self.engine = exp.engine()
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
        kids = [s for s in (self.step(section, heights, u) for u in self.offsets) if s is not None]
        return sorted(kids, key=self.distance)

    def distance(self, s: np.ndarray | None) -> float:
        """Squared distance of a section to the target's, scaled by the partition widths."""
        if s is None:
            return np.inf
        return float(np.sum(((s - self.target.fixed_point) / self.widths) ** 2))

    def prior(self, section: np.ndarray, heights: np.ndarray) -> list[int]:
        """The offsets' indices by the one-step prior from ``section`` with footholds (k−1, k)
        ``heights`` known and the next assumed level with k: nearest the target first."""
        flat_ahead = np.r_[heights[:2], heights[1]]
        d = [self.distance(self.step(section, flat_ahead, u)) for u in self.offsets]
        return sorted(range(len(self.offsets)), key=lambda j: d[j])

    def trial_bound(
        self, heights: np.ndarray, steps: int, trials: int = 100, branch: int = 12
    ) -> TrialResult:
        """The ideal model-free learner on the fixed floor ``heights``: trials to walk it."""
        goal = self.target.fixed_point
        plan: list[int] = []  # the offset chosen at each step so far
        ranking: list[list[int]] = []  # per step: the prior's order, for the plan before it
        fallen: list[set[int]] = []  # per step: offsets that fell there after that plan
        deepest = 0
        for trial in range(1, trials + 1):
            s, k = goal, 0
            while k < steps:
                if k == len(plan):
                    if k == len(ranking):
                        ranking.append(self.prior(s, heights[k : k + 2]))
                        fallen.append(set())
                    plan.append(next(j for j in ranking[k] if j not in fallen[k]))
                s1 = self.step(s, heights[k : k + 3], self.offsets[plan[k]])
                if s1 is None:
                    break
                s, k = s1, k + 1
            deepest = max(deepest, k)
            if k >= steps:
                return TrialResult(True, trial, deepest)
            fallen[k].add(plan[k])
            del plan[k:], ranking[k + 1 :], fallen[k + 1 :]
            while len(fallen[k]) >= min(branch, len(self.offsets)):  # backtrack a step
                del ranking[k:], fallen[k:]
                k -= 1
                if k < 0:
                    return TrialResult(False, trial, deepest)  # every choice tried
                fallen[k].add(plan[k])
                del plan[k:]
        return TrialResult(False, trials, deepest)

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
