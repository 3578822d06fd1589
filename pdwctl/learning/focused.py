"""``fal.variant: focused``: a fuzzy advantage learner that spends its trials where walks fall.

Beyond the paper. FAL's frame is kept: fuzzy rules over the state error (Table II's
partitions, 81 product rules), Table III's offsets, an advantage critic, and eq. 17's kind
of model prior. What changes is how trials are spent, taken from the ideal model-free
learner that bounds them (``StepSearch.trial_bound``):

- **Joint whole-step offsets.** At each heel strike the learner chooses one of the
  7 × 7 × 3 = 147 offset vectors U (swing-hip φ̄, swing-hip k, swing-knee φ̄) and holds it for
  the step, where FAL combines three outputs chosen on their own. Each rule i has an
  advantage w_i(a) for every offset; Q(s, a) = Σ_i α_i(s) w_i(a), and the walk takes
  argmax_a Q: every walk is greedy and deterministic.
- **The prior at the state reached** (eq. 17's kind of knowledge). When a state activates a
  rule that has no values yet, the learner simulates one step from that very state with each
  offset, on a floor assumed level ahead, and ranks the offsets by the distance to the
  target gait's section state (scaled by the partition widths). The rule's values are that
  ranking: the best ``fal.branch`` (B) offsets get −(r + 1)/(B + 1) for rank r, the rest
  less than a fall's −1. Rows of rules no state has reached stay empty (``known``).
- **Credit where the walk fell, and before it.** A fall at step k sets Q(s_k, a_k) to −2,
  below every offset not yet tried (a normalised update of the active rules' values for
  that offset), so the next walk takes the next offset there: it explores only where the
  last walk fell. When no offset better than a fall (−1) is left at s_k, s_k is as bad as a
  fall: max_a Q(s_k, a) is backed up to the offset taken at step k − 1, and so on back, so
  the steps that made the fall inevitable are blamed (the ideal learner's backtracking, as
  an undiscounted Bellman backup of the critic: the fall is the task's only cost).
- With ``fal.rule_bases: per_phase_and_step`` each step of a trial has its own 81 rules
  (a step counter, for one fixed floor learned over and over); a base's values are forgotten
  when an earlier step's offset changes, since the states it was ranked at are no longer
  reached. With ``shared`` one base serves every step and every floor.

The learner has no random draws: the seed picks only the training floors (fresh floors).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..policy.fis import N_RULES, memberships, truth_values
from ..policy.target import apply_offsets
from ..walker import hybrid as hy
from ..walker.engine import Engine, section_of
from ..walker.terrain import Terrain
from .train_fal import FALRun, trial_floor

FALL = -1.0  # a fall's value: an offset at or below it is not worth trying
FALLEN = -2.0  # an offset that fell where it was taken: below every offset not yet tried
LEVEL = np.zeros(3)  # footholds (k − 1, k, k + 1) of the prior's step: level ahead


def joint_offsets(cfg: Any) -> np.ndarray:
    """Every offset vector U = (φ̄ hip, k hip, φ̄ knee) of Table III, (147, 3) by default."""
    return np.array(list(itertools.product(cfg.phi_hip, cfg.k_hip, cfg.phi_knee)), dtype=float)


def prior_values(distances: np.ndarray, branch: int) -> np.ndarray:
    """The prior's values of the offsets from their one-step distances (∞: the step fell):
    the best ``branch`` by rank in (−1, 0), the others below a fall's −1, in rank order."""
    n = distances.size
    order = np.argsort(distances, kind="stable")
    values = np.empty(n)
    ranks = np.arange(n)
    values[order] = np.where(
        ranks < branch, -(ranks + 1) / (branch + 1), FALL - (ranks + 1) / (n + 1)
    )
    return values


@dataclass
class FocusedPolicy:
    """The learned values: w (R, A) over R = 81 × blocks rules and A offsets, which rows are
    known, and what acting needs (target gait, centres, widths, offsets, B)."""

    w: np.ndarray
    known: np.ndarray
    offsets: np.ndarray
    centres: np.ndarray
    widths: np.ndarray
    target: Any
    branch: int
    per_step: bool
    rise_centres: np.ndarray | None = None  # fal.inputs 'state_and_foothold': the rise's sets

    @property
    def base_rules(self) -> int:
        """Rules of one base: 81 over the state errors, times the rise's sets if perceptive."""
        return N_RULES * (1 if self.rise_centres is None else self.rise_centres.size)

    @property
    def blocks(self) -> int:
        return self.w.shape[0] // self.base_rules

    def rows(self, step: int) -> slice:
        b = min(step, self.blocks - 1) if self.per_step else 0
        return slice(b * self.base_rules, (b + 1) * self.base_rules)

    def alpha(self, section: np.ndarray, heights: np.ndarray) -> np.ndarray:
        """The rules' truth values at a heel strike with footholds (k − 1, k, k + 1)."""
        alpha = truth_values(self.target.fixed_point - section, self.centres)
        if self.rise_centres is None:
            return alpha
        rise = memberships(float(heights[2] - heights[1]), self.rise_centres)
        return np.outer(rise, alpha).ravel()

    def values(
        self, engine: Engine, step: int, section: np.ndarray, heights: np.ndarray = LEVEL
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Q(s, ·), α, the prior's share of Q) at a heel strike on footholds ``heights``
        (k − 1, k, k + 1). Blind (``rise_centres`` None): active rules without values first
        get the prior, one step on a floor assumed level ahead, and Q = α·w. Perceptive: the
        prior is taken at every heel strike on the floor seen and the rules learn
        corrections to it, Q = prior + α·w."""
        rows = self.rows(step)
        alpha = self.alpha(section, heights)
        if self.rise_centres is not None:
            prior = prior_values(self.distances(engine, section, heights), self.branch)
            return prior + alpha @ self.w[rows], alpha, prior
        unknown = (alpha > 0.0) & ~self.known[rows]
        if unknown.any():
            self.w[rows][unknown] = prior_values(
                self.distances(engine, section, LEVEL), self.branch
            )
            self.known[rows][unknown] = True
        return alpha @ self.w[rows], alpha, np.zeros(len(self.offsets))  # all of it in w

    def distances(self, engine: Engine, section: np.ndarray, heights: np.ndarray) -> np.ndarray:
        """Every offset's one-step distance to the target from ``section`` (∞: it fell)."""
        return np.array(
            [
                self.distance(one_step(engine, self.target, section, u, heights))
                for u in self.offsets
            ]
        )

    def distance(self, s: np.ndarray | None) -> float:
        if s is None:
            return np.inf
        return float(np.sum(((s - self.target.fixed_point) / self.widths) ** 2))

    def controller(self, engine: Engine) -> Any:
        """The greedy policy as a walker.engine.Policy: U chosen at each
        heel strike and held for the step. Rules no trial reached get their prior when a
        walk first reaches them, in a working copy that every walk starts afresh from these
        values: a walk never depends on the walks before it, and the policy never changes."""
        held = {"u": np.zeros(3)}
        work = replace(self, w=self.w.copy(), known=self.known.copy())

        def policy(step: int, phase: int, y: np.ndarray, ground: np.ndarray) -> np.ndarray:
            if phase == 1:
                if step == 0:  # a new walk
                    work.w[...], work.known[...] = self.w, self.known
                q, _, _ = work.values(engine, step, section_of(y), ground)
                held["u"] = self.offsets[int(np.argmax(q))]
            return apply_offsets(self.target.actions[phase - 1], held["u"])

        return policy


def one_step(
    engine: Engine, target: Any, section: np.ndarray, u: np.ndarray, heights: np.ndarray = LEVEL
) -> np.ndarray | None:
    """The section after one compiled step from ``section`` with offsets u in all three
    phases on footholds ``heights`` (k − 1, k, k + 1), or None if it fails."""
    y, par = engine.start(section, heights[1])
    actions = np.array([apply_offsets(target.actions[p], u) for p in range(3)])
    res = engine.step(y, 0.0, par, actions, np.asarray(heights, dtype=float))
    return section_of(res.y) if res.code == hy.OK else None


@dataclass
class Walked:
    steps: int
    sections: list[np.ndarray] = field(default_factory=list)  # at each decision
    alphas: list[np.ndarray] = field(default_factory=list)  # the rules' truth values there
    priors: list[np.ndarray] = field(default_factory=list)  # the prior's share of Q there
    actions: list[int] = field(default_factory=list)  # the offset index taken
    fell: bool = False


class FocusedLearner:
    """``fal.variant: focused`` on one target gait (see the module docstring)."""

    def __init__(self, exp: Any, target: Any) -> None:
        cfg = exp.fal
        self.cfg = cfg
        self.engine = exp.engine()
        per_step = cfg.rule_bases == "per_phase_and_step"
        blocks = cfg.steps_per_trial if per_step else 1
        offsets = joint_offsets(cfg)
        rise = np.array(cfg.rise_centres) if cfg.inputs == "state_and_foothold" else None
        rules = blocks * N_RULES * (1 if rise is None else rise.size)
        self.policy = FocusedPolicy(
            w=np.zeros((rules, len(offsets))),
            known=np.zeros(rules, dtype=bool),
            offsets=offsets,
            centres=np.array(cfg.centres, dtype=float),
            widths=cfg.widths(),
            target=target,
            branch=cfg.branch,
            per_step=per_step,
            rise_centres=rise,
        )

    def walk(self, heights: np.ndarray) -> Walked:
        """One greedy walk over footholds ``heights`` (up to fal.steps_per_trial steps)."""
        pol, cap = self.policy, self.cfg.steps_per_trial
        s, out = pol.target.fixed_point.copy(), Walked(0)
        while out.steps < cap:
            k = out.steps
            q, alpha, prior = pol.values(self.engine, k, s, heights[k : k + 3])
            a = int(np.argmax(q))
            out.sections.append(s)
            out.alphas.append(alpha)
            out.priors.append(prior)
            out.actions.append(a)
            s1 = one_step(self.engine, pol.target, s, pol.offsets[a], heights[k : k + 3])
            if s1 is None:
                out.fell = True
                break
            s, out.steps = s1, k + 1
        return out

    def q(self, walked: Walked, j: int) -> np.ndarray:
        """Q(s_j, ·) of a walk's decision j with the values as they are now."""
        return walked.priors[j] + walked.alphas[j] @ self.policy.w[self.policy.rows(j)]

    def learn_td(self, walked: Walked) -> None:
        """Fresh floors: each step's offset moves by β toward what followed it, the best value
        at the next heel strike or a fall's −2; the walk's steps from last to first."""
        pol, beta = self.policy, self.cfg.beta
        n = len(walked.actions)
        for j in range(n - 1, -1, -1):
            a = walked.actions[j]
            if j == n - 1 and walked.fell:
                target = FALLEN
            elif j + 1 < n:
                target = float(np.max(self.q(walked, j + 1)))
            else:
                continue  # the cap: nothing known after it
            rows = pol.rows(j)
            alpha = walked.alphas[j]
            q = float(self.q(walked, j)[a])
            pol.w[rows, a] += beta * alpha * (target - q) / float(alpha @ alpha)

    def learn(self, walked: Walked) -> None:
        """After a fall: the fall's value at its step, backed up while a state has no offset
        left that is better than a fall; per-step bases after the earliest step changed are
        forgotten."""
        if not walked.fell:
            return
        pol = self.policy
        target, j = FALLEN, walked.steps
        while True:
            a, alpha = walked.actions[j], walked.alphas[j]
            rows = pol.rows(j)
            q = float(self.q(walked, j)[a])
            pol.w[rows, a] += alpha * (target - q) / float(alpha @ alpha)
            if j == 0:
                break
            v = float(np.max(self.q(walked, j)))
            if v > FALL:  # s_j still has an offset better than a fall
                break
            target, j = v, j - 1  # s_j is as bad as a fall: blame the step that led there
        if pol.per_step:
            later = slice((j + 1) * pol.base_rules, None)
            pol.known[later] = False
            pol.w[later] = 0.0

    def trial(self, terrain: Terrain) -> tuple[float, int]:
        """One learning walk over ``terrain`` and what it teaches (exact backups of a fall on
        the fixed floor, ``learn_td`` on fresh floors): (return, steps), the return +1 a
        step and −1 for a fall."""
        walked = self.walk(terrain.footholds(self.cfg.steps_per_trial))
        if self.cfg.floors == "fixed":
            self.learn(walked)
        else:
            self.learn_td(walked)
        return float(walked.steps - walked.fell), walked.steps


def train_focused(
    exp: Any, target: Any, seed: int, on_trial: Any = None, resume: Any = None
) -> Any:
    """train-fal with ``fal.variant: focused``: trials on the fixed floor (exact backups of
    each fall) or on fresh floors (each step's offset moved by β toward what followed it);
    ``learned_at`` by the same criterion as the paper's variant. ``resume``: a stopped run
    of the same experiment, target and seed, continued from its last whole trial: the
    learner draws nothing (its floors come from the seed and the trial's index, its walks
    are greedy), so its values, known rules and curves are all it needs."""
    from .train import run_trials

    cfg = exp.fal
    learner = FocusedLearner(exp, target)
    pol = learner.policy
    run = FALRun(seed=seed, w=[pol.w])
    if resume is not None:
        if resume.policy.w.shape != pol.w.shape or resume.policy.known.shape != pol.known.shape:
            raise ValueError("the resumed focused policy is not this experiment's shape")
        pol.w[...], pol.known[...] = resume.policy.w, resume.policy.known
        run.returns, run.steps = list(resume.returns), list(resume.steps)
        run.success, run.learned_at = list(resume.success), resume.learned_at
    run.policy = pol

    def trial(i: int) -> tuple[float, int, bool]:
        ret, steps = learner.trial(trial_floor(cfg, seed, i))
        return ret, steps, run.record(i, ret, steps, cfg)

    def snapshot() -> tuple[np.ndarray, np.ndarray]:
        return pol.w.copy(), pol.known.copy()

    def restore(saved: tuple[np.ndarray, np.ndarray]) -> None:
        pol.w[...], pol.known[...] = saved

    run.interrupted = run_trials(
        run.trials, cfg.trials, trial, snapshot, restore, lambda i: False, on_trial
    )
    return run


def policy_of(fal: dict[str, Any], target: Any, exp: Any) -> FocusedPolicy:
    """A stored focused policy (``results.read_fal``) ready to act."""
    cfg = exp.fal
    return FocusedPolicy(
        w=np.array(fal["w"][0], dtype=float),
        known=np.array(fal["known"], dtype=bool),
        offsets=np.asarray(fal["offsets"], dtype=float),
        centres=np.asarray(fal["centres"], dtype=float),
        widths=cfg.widths(),
        target=target,
        branch=int(fal["branch"]),
        per_step=bool(fal["per_step"]),
        rise_centres=None if fal.get("rise_centres") is None else np.asarray(fal["rise_centres"]),
    )
