"""Stage 2 on the walker: FAL corrects the target gait's actions at every event.

At the event that starts phase p the inputs are θe = θ_p^d − θ (θ = (θ1, θ3, θ̇1, θ̇3)),
the outputs offset the swing hip's equilibrium and stiffness and the swing knee's
equilibrium: A = A_p^d + U (eq. 15). A trial walks a freshly drawn uneven floor from the
target gait's fixed point; a failure gives −1 and ends it, every other event
exp(−(E − E_last)) − 1 with E the norm of θe over the partition widths (eq. 16).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from ..config import Experiment
from ..policy.fis import N_RULES, rule_centre
from ..policy.greedy import greedy_fis
from ..policy.kernel import truth_values_into
from ..policy.target import TargetGait, apply_offsets
from ..walker import hybrid as hy
from ..walker.engine import Stepper, section_of
from ..walker.terrain import Terrain
from . import fal_kernel
from .fal import FAL, init_advantages
from .fal_kernel import eq16_reward
from .train import OnTrial, run_trials

FLOOR_SEED_BASE = 1_000_000  # training floors: FLOOR_SEED_BASE · (seed + 1) + trial
# validation floors of fal.keep 'best': VALIDATION_FLOOR_BASE + k, the same for every seed,
# apart from training floors, evaluate's held-out floors (1e9 on) and the examples' (2e9 on)
VALIDATION_FLOOR_BASE = 3_000_000_000


def training_seed(seed: int, trial: int) -> int:
    """The terrain seed of a training trial's fresh floor (seed < 999, trial < 10⁶ keep it
    below every held-out floor's seed)."""
    return FLOOR_SEED_BASE * (seed + 1) + trial


def validation_seed(k: int) -> int:
    """The terrain seed of fal.keep 'best''s validation floor k (the same for every seed)."""
    return VALIDATION_FLOOR_BASE + k


def trial_floor(cfg: Any, seed: int, trial: int) -> Terrain:
    """The floor of training trial ``trial`` of seed ``seed`` (an ``exp.fal``'s): a fresh one
    per trial, or the one fixed floor."""
    floor_seed = cfg.fixed_floor_seed if cfg.floors == "fixed" else training_seed(seed, trial)
    return Terrain(kind=cfg.kind, low=cfg.low, high=cfg.high, seed=floor_seed)


@dataclass
class FALRun:
    seed: int
    w: list[np.ndarray]
    returns: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    success: list[bool] = field(default_factory=list)
    learned_at: int | None = None
    interrupted: bool = False
    # fal.keep 'best': (trial, greedy mean steps on the validation floors); 0 is eq. 17's start
    validation: list[tuple[int, float]] = field(default_factory=list)
    kept_at: int | None = None  # the trial whose advantages w holds (None: the last)
    policy: Any = None  # fal.variant 'focused': its FocusedPolicy (w is [policy.w])
    # what a resumed run continues from: the advantages after the last whole trial (w is
    # the kept ones with fal.keep 'best') and the exploration generator's state then
    w_last: list[np.ndarray] | None = None
    rng_state: dict[str, Any] | None = None

    @property
    def trials(self) -> int:
        return len(self.returns)

    def record(self, i: int, ret: float, steps: int, cfg: Any) -> bool:
        """Keep trial i's outcome; ``learned_at`` is the first trial that completes a window
        of ``cfg.learned_window`` trials with ``cfg.learned_success`` of them walking the
        step cap. Returns whether trial i walked it."""
        self.returns.append(ret)
        self.steps.append(steps)
        self.success.append(steps >= cfg.steps_per_trial)
        window = self.success[-cfg.learned_window :]
        if (
            self.learned_at is None
            and len(window) == cfg.learned_window
            and np.mean(window) >= cfg.learned_success
        ):
            self.learned_at = i + 1
        return self.success[-1]


class FALWalker:
    """The walker as FAL's environment."""

    def __init__(self, exp: Experiment, target: TargetGait, seed: int) -> None:
        cfg = exp.fal
        self.cfg = cfg
        self.exp = exp
        self.target = target
        self.engine = exp.engine()
        self.centres = np.array(cfg.centres, dtype=float)
        self.widths = cfg.widths()
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.blocks = rule_blocks(cfg)
        rates = cfg.model_dump(include={"beta", "gamma", "lam", "big_gamma", "epsilon"})
        self.fal = FAL(cfg.output_values(), n_rules=N_RULES * self.blocks, rng=self.rng, **rates)
        self._kernel = fal_kernel.inputs(self.engine, target, cfg, self.fal.learners)

    def alpha(self, step: int, phase: int, err: np.ndarray) -> np.ndarray:
        """The rules' truth values for a state error at the event starting ``phase``."""
        return block_truth_values(err, self.centres, block_of(self.cfg, step, phase), self.blocks)

    def error(self, phase: int, y: np.ndarray) -> np.ndarray:
        return self.target.state[phase - 1] - section_of(y)

    def norm(self, e: np.ndarray) -> float:
        return fal_kernel.error_norm(np.ascontiguousarray(e, dtype=np.float64), self.widths)

    def reward(self, e_now: float, e_last: float) -> float:
        """Eq. 16 for a step that did not fail: exp(−(E − E_last)) − 1, capped."""
        return eq16_reward(e_now, e_last, self.cfg.reward_cap)

    def initialise(self) -> None:
        """Eq. 17 by 81 × (7 + 7 + 3) one-phase simulations from the rules' centres."""
        if self.cfg.init == "zero":
            return
        zero_u = [
            lr.values.tolist().index(0.0) if 0.0 in lr.values else 0 for lr in self.fal.learners
        ]

        def errors(rule: int, k: int, j: int) -> float:
            block, local = divmod(rule, N_RULES)
            phase = block % 3 + 1 if self.cfg.rule_bases != "shared" else 1
            e0 = rule_centre(local, self.centres)
            u = np.array([self.fal.learners[i].values[zero_u[i]] for i in range(3)])
            u[k] = self.fal.learners[k].values[j]
            st = self._at_event(phase, self.target.state[phase - 1] - e0)
            if st is None or st.advance(apply_offsets(self.target.actions[phase - 1], u)) != hy.OK:
                return self.cfg.fail_error
            return self.norm(self.error(st.phase, st.y))

        init_advantages(errors, self.fal.learners)

    def _at_event(self, phase: int, section: np.ndarray) -> Stepper | None:
        """A stepper at the event that starts ``phase`` with the section state ``section``, on
        flat floor: walk the target gait up to that event, then set the section state (the
        contact of the gait; the swing knee as the gait has it there)."""
        st = Stepper(self.engine, self.target.fixed_point, np.zeros(3))
        while st.phase != phase:
            if st.advance(self.target.actions[st.phase - 1]) != hy.OK:
                return None
        if phase == 1:
            return Stepper(self.engine, section, np.zeros(3))
        st.y = st.y.copy()
        st.y[0], st.y[1], st.y[3], st.y[4] = section
        return st

    def floor(self, trial: int) -> Terrain:
        """The floor of a training trial: fresh per trial, or the one fixed floor."""
        return trial_floor(self.cfg, self.seed, trial)

    def validation_floors(self) -> list[Terrain]:
        """The floors fal.keep 'best' judges on: the fixed floor itself, or fresh ones of the
        training kind and range from their own seed stream."""
        cfg = self.cfg
        if cfg.floors == "fixed":
            return [self.floor(0)]
        return [
            Terrain(kind=cfg.kind, low=cfg.low, high=cfg.high, seed=validation_seed(k))
            for k in range(cfg.validation_floors)
        ]

    def validate(self, floors: list[Terrain]) -> float:
        """The greedy policy's mean steps over ``floors`` (each capped at steps_per_trial),
        each walk one compiled call (tests/oracles.py has the oracle)."""
        best = tuple(lr.values[np.argmax(lr.w_, axis=1)] for lr in self.fal.learners)
        steps = [self._run(t.footholds(self.cfg.steps_per_trial), best, False)[1] for t in floors]
        return float(np.mean(steps))

    def _run(self, heights: np.ndarray, best: tuple, learn: bool) -> tuple[float, int]:
        """One compiled trial (``learn``) or greedy walk over ``heights``."""
        y, par = self.engine.start(self.target.fixed_point, heights[1])
        return fal_kernel.run_trial(y, par, heights, self._kernel, best, self.rng, learn)

    def trial(self, terrain: Terrain) -> tuple[float, int]:
        """One learning walk over ``terrain``; returns (return, steps). The phases and FAL's
        updates run in compiled code (``fal_kernel.run_trial``), one call per trial."""
        for lr in self.fal.learners:
            lr.trace_[...] = 0.0
        best = self._kernel.learner.values  # unused while learning; arrays of the right type
        ret, steps = self._run(terrain.footholds(self.cfg.steps_per_trial), best, True)
        return float(ret), int(steps)


def rule_blocks(cfg: Any) -> int:
    """How many bases of 81 rules ``fal.rule_bases`` gives: 1, 3, or 3 per step of a trial."""
    return {"shared": 1, "per_phase": 3, "per_phase_and_step": 3 * cfg.steps_per_trial}[
        cfg.rule_bases
    ]


def block_of(cfg: Any, step: int, phase: int) -> int:
    """The rule base acting at the event that starts ``phase`` of step ``step``."""
    return fal_kernel.rule_base(fal_kernel.BASES[cfg.rule_bases], step, phase, cfg.steps_per_trial)


def block_truth_values(
    err: np.ndarray, centres: np.ndarray, block: int, n_blocks: int
) -> np.ndarray:
    """α of every rule: the 81 truth values in the acting block, 0 in the others."""
    alpha = np.empty(n_blocks * N_RULES)
    truth_values_into(
        np.ascontiguousarray(err, dtype=np.float64),
        np.ascontiguousarray(centres, dtype=np.float64),
        block,
        alpha,
    )
    return alpha


def greedy_controller(
    w: list[np.ndarray],
    values: list[np.ndarray],
    centres: np.ndarray,
    target: TargetGait,
    cfg: Any = None,
) -> Callable[[int, int, np.ndarray, np.ndarray], np.ndarray]:
    """The trained policy (policy.greedy_fis): every rule's best local action, lowest index
    on ties, with the rule bases and decision points of ``cfg`` (an ``exp.fal``; None: the
    paper's, one shared base)."""
    best = [v[np.argmax(wk, axis=1)] for wk, v in zip(w, values, strict=True)]
    if cfg is None:
        return greedy_fis(target, best, centres)
    blocks, per_step = partial(block_of, cfg), cfg.decisions == "per_step"
    return greedy_fis(target, best, centres, blocks, per_step)


def train_fal(
    exp: Experiment,
    target: TargetGait,
    seed: int,
    on_trial: OnTrial | None = None,
    resume: FALRun | None = None,
) -> FALRun:
    """Eq. 17, then trials on fresh floors; ``learned_at`` by the configured criterion.
    ``resume``: a run of the same experiment, target and seed that stopped, continued from
    its last whole trial (the numbers of an unbroken run). ``fal.variant: focused`` is
    learning/focused.py's learner."""
    if exp.fal.variant == "focused":
        from .focused import train_focused

        return train_focused(exp, target, seed, on_trial, resume)
    walker = FALWalker(exp, target, seed)
    learners = walker.fal.learners
    cfg = exp.fal
    keep_best = cfg.keep == "best"
    floors = walker.validation_floors() if keep_best else []
    if resume is None:
        walker.initialise()
        run = FALRun(seed=seed, w=[lr.w_ for lr in learners])
        if keep_best:
            run.validation.append((0, walker.validate(floors)))
            best = (run.validation[0][1], 0, [lr.w_.copy() for lr in learners])
    else:
        run, best = _resumed(resume, walker, keep_best)

    def trial(i: int) -> tuple[float, int, bool]:
        ret, steps = walker.trial(walker.floor(i))
        return ret, steps, run.record(i, ret, steps, cfg)

    def after(i: int) -> bool:
        nonlocal best
        if keep_best and ((i + 1) % cfg.validate_every == 0 or i + 1 == cfg.trials):
            score = walker.validate(floors)
            run.validation.append((i + 1, score))
            if score > best[0]:  # strictly better: a tie keeps the earlier advantages
                best = (score, i + 1, [lr.w_.copy() for lr in learners])
        return False

    def snapshot() -> tuple[list[np.ndarray], dict[str, Any]]:
        return [lr.w_.copy() for lr in learners], walker.rng.bit_generator.state

    def restore(saved: tuple[list[np.ndarray], dict[str, Any]]) -> None:
        for lr, w in zip(learners, saved[0], strict=True):
            lr.w_[...] = w
        walker.rng.bit_generator.state = saved[1]  # as it was after the last whole trial

    run.interrupted = run_trials(run.trials, cfg.trials, trial, snapshot, restore, after, on_trial)
    run.w_last = [lr.w_.copy() for lr in learners]
    run.rng_state = walker.rng.bit_generator.state
    if keep_best:
        run.kept_at, run.w = best[1], best[2]
    else:
        run.w = [w.copy() for w in run.w_last]
    return run


def _resumed(
    previous: FALRun, walker: FALWalker, keep_best: bool
) -> tuple[FALRun, tuple[float, int, list[np.ndarray]] | None]:
    """A stopped run's state put back into ``walker``: its advantages after its last whole
    trial and its generator, and the run so far (with fal.keep 'best', the best validation
    and the advantages it kept)."""
    if previous.w_last is None or previous.rng_state is None:
        raise ValueError("the run holds no state to resume from (w_last, rng_state)")
    for lr, w in zip(walker.fal.learners, previous.w_last, strict=True):
        lr.w_[...] = w
    walker.rng.bit_generator.state = previous.rng_state
    run = FALRun(
        seed=previous.seed,
        w=[lr.w_ for lr in walker.fal.learners],
        returns=list(previous.returns),
        steps=list(previous.steps),
        success=list(previous.success),
        learned_at=previous.learned_at,
        validation=list(previous.validation),
    )
    best = None
    if keep_best:
        at = previous.kept_at or 0
        score = dict(previous.validation)[at]
        best = (score, at, [w.copy() for w in previous.w])
    return run, best


def greedy_walk(exp: Experiment, target: TargetGait, run: FALRun) -> Any:
    """The trained policy's walk over a training-distribution floor not used in training."""
    from ..walker.engine import simulate

    walker = FALWalker(exp, target, run.seed)
    if run.policy is not None:  # fal.variant 'focused'
        policy = run.policy.controller(walker.engine)
    else:
        values = [lr.values for lr in walker.fal.learners]
        policy = greedy_controller(run.w, values, walker.centres, target, exp.fal)
    return simulate(
        walker.engine,
        policy,
        target.fixed_point,
        walker.floor(exp.fal.trials),
        exp.fal.steps_per_trial,
    )


def flat_floor_check(
    exp: Experiment, target: TargetGait, w: list[np.ndarray], policy: Any = None
) -> Any:
    """The trained policy's walk on flat floor from the target gait, where the open-loop gait
    walks for ever: a policy that falls here has learned offsets that break the gait it was
    meant to correct (seen when every training trial ends in a fall within a step or two)."""
    from ..walker.engine import simulate

    cfg = exp.fal
    engine = exp.engine()
    if policy is not None:  # fal.variant 'focused': its FocusedPolicy
        controller = policy.controller(engine)
    else:
        values = cfg.output_values()
        centres = np.array(cfg.centres, dtype=float)
        controller = greedy_controller(w, values, centres, target, cfg)
    return simulate(
        engine, controller, target.fixed_point, Terrain(), cfg.steps_per_trial, record=False
    )
