"""Stage 1 (paper sec. III.A, docs/learning.md): Q(λ) over (phase, binned K) finds the target gait.

A trial walks from the configured initial state on flat floor. At the event that starts each
phase the learner picks that phase's action; a failure gives −1 and ends the trial, each
completed step +1, and a fixed point +100: consecutive post-heel-strike states within the
tolerances with the same per-phase actions in both steps, confirmed by refining s* with the
root solver.

Learning stops when the greedy policy itself settles onto a certified stable gait: its
episode from the initial state (the paper's Fig. 8) ends within ``fixed_point.settled_tol``
of that gait's s*. A trial's fixed point alone is not enough: it may come from exploratory
actions the greedy policy does not take (seen: a gait found after 387 trials while the
greedy episode settled into a period-4 cycle). The settled check runs after every trial that
reached a fixed point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis import Gait, find_gait
from ..config import Experiment, FixedPointConfig, LearnGaitConfig
from ..errors import NoGaitError
from ..walker import hybrid as hy
from ..walker import model as m
from ..walker.engine import Engine, Policy, Walk, section_of, simulate
from ..walker.params import SimSettings
from ..walker.terrain import Terrain
from . import gait_kernel
from .gait_kernel import REWARD_GAIT
from .qlambda import QLambda
from .train import OnTrial, run_trials


def refine_engine(exp: Experiment) -> Engine:
    """The engine a detected fixed point is refined with (``fixed_point.refine_rtol``)."""
    rtol = exp.learn_gait.fixed_point.refine_rtol
    settings = SimSettings(**{**exp.to_settings().__dict__, "rtol": rtol, "atol": rtol / 10})
    return Engine(exp.to_walker(), settings)


def detect_gait(
    post_heel: list[np.ndarray],
    same_actions: bool,
    actions: np.ndarray,
    fp: FixedPointConfig,
    engine: Engine,
) -> Gait | None:
    """docs/learning.md's fixed point: the last two post-heel-strike sections within the tolerances
    under the same per-phase actions, refined by the root solver; None if the refinement fails
    or (``fp.require_stable``) the gait is unstable. Shared by every path that learns gaits."""
    if len(post_heel) < 3 or not same_actions:
        return None
    d = np.abs(post_heel[-1] - post_heel[-2])
    if d[0] > fp.angle_tol or d[1] > fp.angle_tol or d[2] > fp.rate_tol or d[3] > fp.rate_tol:
        return None
    try:
        gait = find_gait(engine, actions, post_heel[-1])
    except NoGaitError:
        return None
    if fp.require_stable and not gait.stable:
        return None
    return gait


def settled_gait(walk: Walk, n_steps: int, fp: FixedPointConfig, engine: Engine) -> Gait | None:
    """The certified stable gait a walk settles onto, or None.

    Settled: the walk completed ``n_steps`` steps, its last two steps used the same per-phase
    actions with sections within the detection tolerances, the root solver refines a stable
    s* from the last section (``detect_gait``), and that last section lies within
    ``fp.settled_tol`` of s* (∞-norm over θ1, θ3, θ̇1, θ̇3).
    """
    if walk.failure or walk.steps < n_steps or len(walk.step_actions) < 2:
        return None
    same = bool(np.array_equal(walk.step_actions[-1], walk.step_actions[-2]))
    gait = detect_gait(list(walk.post_heel), same, walk.step_actions[-1], fp, engine)
    if gait is None:
        return None
    if np.max(np.abs(walk.post_heel[-1] - gait.fixed_point)) > fp.settled_tol:
        return None
    return gait


@dataclass
class GaitLearning:
    """What a learn-gait run produced (picklable, for the process pool)."""

    seed: int
    q: np.ndarray  # (3 · bins, n_actions) Q-table over (phase, bin)
    valid: np.ndarray
    returns: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    success: list[bool] = field(default_factory=list)
    gait: Gait | None = None
    action_index: tuple[int, int, int] | None = None
    trials_to_gait: int | None = None
    settled_distance: float | None = None  # the greedy episode's last section from s*, ∞-norm
    interrupted: bool = False
    rng_state: dict[str, Any] | None = None

    @property
    def trials(self) -> int:
        return len(self.returns)


def q_learner(cfg: LearnGaitConfig, rng: np.random.Generator) -> QLambda:
    """learn-gait's Q(λ): states (phase, bin of K), each phase's own action set valid."""
    sets, bins = cfg.actions.arrays(), cfg.energy_bins.count
    valid = np.zeros((3 * bins, max(len(a) for a in sets)), dtype=bool)
    for p, acts in enumerate(sets):
        valid[p * bins : (p + 1) * bins, : len(acts)] = True
    rates = cfg.model_dump(include={"beta", "gamma", "lam", "epsilon"})
    return QLambda(valid, replacing=cfg.traces == "replacing", rng=rng, **rates)


class GaitLearner:
    """The walker as Q(λ)'s environment: states (phase, bin of K), per-phase action sets."""

    def __init__(self, exp: Experiment, seed: int) -> None:
        cfg = exp.learn_gait
        self.cfg = cfg
        self.exp = exp
        self.engine = exp.engine()
        self.refine_engine = refine_engine(exp)
        self.sets = cfg.actions.arrays()
        self.bins = cfg.energy_bins.count
        self.rng = np.random.default_rng(seed)
        self.q = q_learner(cfg, self.rng)
        self.s0 = exp.initial.section()
        self.heights = np.zeros(cfg.steps_per_trial + 2)
        self.width = cfg.energy_bins.width
        sets = np.zeros((3, self.q.valid.shape[1], 6))
        for p, acts in enumerate(self.sets):
            sets[p, : len(acts)] = acts
        fp, q = cfg.fixed_point, self.q
        k = gait_kernel
        self._kernel = k.Inputs(  # the arrays as they are: the trial learns into them
            self.engine.physics(),
            k.Task(
                self.heights,
                sets,
                self.bins,
                self.width,
                np.array([fp.angle_tol, fp.rate_tol]),
                cfg.steps_per_trial,
                bool(self.engine.walker.knee_locked),
            ),
            k.Learner(
                q.q_, q.e_, q.valid, np.array([q.beta, q.gamma, q.lam]), q.epsilon, q.replacing
            ),
        )

    def state(self, phase: int, y: np.ndarray) -> int:
        """(phase, bin of K = ½ m |v_com|²) as one index (K needs the walker's masses and
        lengths, never the contact: the engine's frozen parameters)."""
        k = m.com_kinetic_energy(y, self.engine.base)
        b = min(int(k / self.cfg.energy_bins.width), self.bins - 1)
        return (phase - 1) * self.bins + b

    def trial(self) -> tuple[float, int, Gait | None, tuple[int, int, int] | None]:
        """One episode from the initial state; returns (return, steps, gait, its actions).

        The phases run in compiled code (``gait_kernel.run_trial``), one call per trial (and
        one more per fixed-point candidate the root solver rejects); tests/oracles.py has the
        same trial phase by phase, the oracle the tests hold it to bit for bit."""
        k = gait_kernel
        y, par = self.engine.start(self.s0, self.heights[1])
        fs = np.array([0.0, 0.0, self.engine.fopt[hy.O_H0], 0.0])
        ints = np.zeros(7, dtype=np.int64)
        ints[k.I_PHASE], ints[k.I_KNEE], ints[k.I_NPOST] = 1, m.KNEE_LOCKED, 1
        used = np.full((2, 3), -1, dtype=np.int64)
        post = np.zeros((3, 4))
        post[2] = section_of(y)
        q = self.q
        q.reset()
        k.first_action(ints, y, par, q.q_, q.valid, q.epsilon, self.rng, self.bins, self.width)
        resume = False
        while True:
            out = k.run_trial(fs, ints, y, par, used, post, resume, self._kernel, self.rng)
            if out != k.CANDIDATE:
                return float(fs[k.F_TOTAL]), int(ints[k.I_STEP]), None, None
            index = tuple(int(i) for i in used[1])
            gait = detect_gait(
                list(post), True, self.actions_of(index), self.cfg.fixed_point, self.refine_engine
            )
            if gait is not None:
                q.update(int(ints[k.I_S]), int(ints[k.I_A]), REWARD_GAIT, None, None)
                return float(fs[k.F_TOTAL]) + REWARD_GAIT, int(ints[k.I_STEP]), gait, index
            resume = True

    def restore(self, saved: tuple[np.ndarray, dict]) -> None:
        """Back to a (Q-table, generator state) taken before a trial."""
        self.q.q_[...] = saved[0]
        self.rng.bit_generator.state = saved[1]

    def actions_of(self, index: tuple[int, ...]) -> np.ndarray:
        """The per-phase actions of action indices; −1 (a phase never run: phase 2 of a
        walker whose knees are locked) is no action, zeros."""
        return np.array([self.sets[p][i] if i >= 0 else np.zeros(6) for p, i in enumerate(index)])

    def index_of(self, actions: np.ndarray) -> tuple[int, int, int]:
        """The action indices of per-phase actions (−1 for a phase never run)."""
        skipped = 1 if self.engine.walker.knee_locked else -1
        return tuple(  # type: ignore[return-value]
            -1 if p == skipped else int(np.flatnonzero((self.sets[p] == actions[p]).all(axis=1))[0])
            for p in range(3)
        )

    def greedy_policy(self) -> Policy:
        """The learned policy with ε = 0 (ties broken by the lowest index)."""

        def policy(step: int, phase: int, y: np.ndarray, ground: np.ndarray) -> np.ndarray:
            s = self.state(phase, y)
            return self.sets[phase - 1][int(self.q.greedy(s)[0])]

        return policy

    def episode(self, steps: int, record: bool = True) -> Walk:
        """The paper's episode: the greedy policy from the predefined initial state, recorded."""
        return simulate(self.engine, self.greedy_policy(), self.s0, Terrain(), steps, record=record)

    def settled(self) -> tuple[Gait, tuple[int, int, int], float] | None:
        """The gait the greedy episode settles onto (``settled_gait``), its action indices and
        the distance of the episode's last section from s*."""
        n = self.cfg.episode_steps
        walk = self.episode(n, record=False)
        gait = settled_gait(walk, n, self.cfg.fixed_point, self.refine_engine)
        if gait is None:
            return None
        index = self.index_of(gait.actions)
        distance = float(np.max(np.abs(walk.post_heel[-1] - gait.fixed_point)))
        return gait, index, distance  # type: ignore[return-value]


def learn_gait(
    exp: Experiment,
    seed: int,
    on_trial: OnTrial | None = None,
    resume: GaitLearning | None = None,
) -> GaitLearning:
    """Trials until the greedy policy settles onto a stable gait (``GaitLearner.settled``),
    or the trial cap, or Ctrl-C (then ``interrupted``).

    A KeyboardInterrupt raised by ``on_trial`` also stops it cleanly (as Ctrl-C does).
    """
    learner = GaitLearner(exp, seed)
    out = GaitLearning(seed=seed, q=learner.q.q_, valid=learner.q.valid)
    if resume is not None:
        learner.q.q_[...] = resume.q
        out.returns, out.steps, out.success = resume.returns, resume.steps, resume.success
        if resume.rng_state:
            learner.rng.bit_generator.state = resume.rng_state

    def trial(_i: int) -> tuple[float, int, bool]:
        ret, steps, gait, _ = learner.trial()
        out.returns.append(ret)
        out.steps.append(steps)
        out.success.append(gait is not None)
        return ret, steps, gait is not None

    def after(_i: int) -> bool:
        settled = learner.settled() if out.success[-1] else None
        if settled is not None:
            out.gait, out.action_index, out.settled_distance = settled
            out.trials_to_gait = out.trials
        return settled is not None

    out.interrupted = run_trials(
        out.trials,
        exp.learn_gait.trials,
        trial,
        lambda: (learner.q.q_.copy(), learner.rng.bit_generator.state),
        learner.restore,
        after,
        on_trial,
    )
    out.q = learner.q.q_.copy()
    out.rng_state = learner.rng.bit_generator.state
    return out
