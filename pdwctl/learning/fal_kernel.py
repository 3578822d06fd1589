"""train-fal's trial in compiled code: one Python call per trial, not one per phase.

The same trial as ``fal_trial`` of tests/oracles.py (the readable path, kept as the oracle
the tests compare with): the phases walked through ``hybrid.run_phase`` (``run_segment``
recording nothing) exactly as ``Stepper`` drives them; the policy's arithmetic (truth
values, the greedy U, eq. 15) by the very functions the Python policy calls
(``policy.kernel``), and eq. 16 by ``eq16_reward`` below, which the Python path calls too;
FAL's choice, traces and update (eqs. 11–14) as ``fal.FAL`` computes them; the generator
drawn in the same order (numba's ``Generator`` shares NumPy's algorithms: ``random()``, and
``integers(0, n)``, which is also what ``choice`` over n items draws). The dot products are
``np.dot`` over the same whole vectors, the BLAS ``ddot`` NumPy's ``@`` calls, so they sum in
the same order. The result is bit for bit the Python path's.

``run_trial`` with ``learn`` False walks the greedy policy instead (``greedy_controller``: each
rule's best local action, lowest index on ties), which is how ``fal.keep`` 'best' validates.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..policy.kernel import apply_offsets_into, greedy_u, truth_values_into
from ..walker import compiled
from ..walker import hybrid as hy
from ..walker import model as m
from ..walker.engine import Physics

# fal.rule_bases as run_trial's ``bases``
SHARED, PER_PHASE, PER_PHASE_AND_STEP = 0, 1, 2
BASES = {"shared": SHARED, "per_phase": PER_PHASE, "per_phase_and_step": PER_PHASE_AND_STEP}

# one array per output (φ̄3, k3, φ̄4 offsets): advantages, traces, choices, local actions
Tables = tuple[np.ndarray, np.ndarray, np.ndarray]

# rates: (β, γ, λ, Γ, ε, reward cap)
R_BETA, R_GAMMA, R_LAM, R_BIG_GAMMA, R_EPSILON, R_CAP = 0, 1, 2, 3, 4, 5


@compiled
def rule_base(bases: int, step: int, phase: int, steps_per_trial: int) -> int:
    """The rule base acting at the event that starts ``phase`` of step ``step``, for
    ``bases`` one of BASES's values (``train_fal.block_of`` asks it with a config's)."""
    if bases == SHARED:
        return 0
    if bases == PER_PHASE:
        return phase - 1
    return 3 * min(step, steps_per_trial - 1) + phase - 1


@compiled
def error_norm(err: np.ndarray, widths: np.ndarray) -> float:
    """E of eq. 16: the norm of the section-state error θe scaled by the partition widths
    (np.linalg.norm of a vector is sqrt(x · x), the same ddot)."""
    x = err / widths
    return math.sqrt(np.dot(x, x))


@compiled
def section_error(
    target_state: np.ndarray, phase: int, y: np.ndarray, widths: np.ndarray, err: np.ndarray
) -> float:
    """θe = θ_p^d − θ at the event that starts ``phase`` into err (4,); returns its E."""
    s = target_state[phase - 1]
    err[0] = s[0] - y[0]
    err[1] = s[1] - y[1]
    err[2] = s[2] - y[3]
    err[3] = s[3] - y[4]
    return error_norm(err, widths)


@compiled
def _row_max(w: np.ndarray, i: int) -> float:
    """max_j w[i, j], as NumPy's row max takes it."""
    best = w[i, 0]
    for j in range(1, w.shape[1]):
        best = max(best, w[i, j])
    return best


@compiled
def _choose(
    w: np.ndarray,
    values: np.ndarray,
    chosen: np.ndarray,
    alpha: np.ndarray,
    epsilon: float,
    rng: np.random.Generator,
) -> float:
    """OutputLearner.choose: a local action in every active rule, ε-greedy with random ties;
    returns U (eq. 11)."""
    n = values.size
    ties = np.empty(n, dtype=np.int64)
    for i in range(alpha.size):
        if alpha[i] == 0.0:
            continue
        if rng.random() < epsilon:
            chosen[i] = rng.integers(0, n)
            continue
        best = _row_max(w, i)
        c = 0
        for j in range(n):
            if w[i, j] == best:
                ties[c] = j
                c += 1
        chosen[i] = ties[0] if c == 1 else ties[rng.integers(0, c)]
    return np.dot(alpha, values[chosen])


@compiled
def _v_star(w: np.ndarray, alpha: np.ndarray) -> float:
    """OutputLearner.v_star: Σ α_i max_j w_ij."""
    rows = np.empty(w.shape[0])
    for i in range(w.shape[0]):
        rows[i] = _row_max(w, i)
    return np.dot(alpha, rows)


@compiled
def _v(w: np.ndarray, chosen: np.ndarray, alpha: np.ndarray) -> float:
    """OutputLearner.v: Σ α_i w_i(p_i) (eq. 12)."""
    picked = np.empty(w.shape[0])
    for i in range(w.shape[0]):
        picked[i] = w[i, chosen[i]]
    return np.dot(alpha, picked)


@compiled
def _act(
    ws: Tables,
    traces: Tables,
    chosens: Tables,
    values: Tables,
    alpha: np.ndarray,
    rates: np.ndarray,
    rng: np.random.Generator,
    u: np.ndarray,
) -> None:
    """FAL.act: every output's choice into u, then the traces decayed by γλ and marked."""
    for k in range(3):
        u[k] = _choose(ws[k], values[k], chosens[k], alpha, rates[R_EPSILON], rng)
    decay = rates[R_GAMMA] * rates[R_LAM]
    for k in range(3):
        tr, ch = traces[k], chosens[k]
        tr *= decay
        for i in range(alpha.size):
            tr[i, ch[i]] += alpha[i]


@compiled
def _update(
    ws: Tables,
    traces: Tables,
    chosens: Tables,
    alpha: np.ndarray,
    alpha_next: np.ndarray,
    terminal: bool,
    r: float,
    rates: np.ndarray,
) -> None:
    """FAL.update: eq. 13's TD error of every output, applied along its traces (eq. 14);
    ``terminal``: V*(s') = 0."""
    g, gamma = rates[R_BIG_GAMMA], rates[R_GAMMA]
    for k in range(3):
        w = ws[k]
        v_next = 0.0 if terminal else _v_star(w, alpha_next)
        e = g * (r + gamma * v_next) - (g - 1.0) * _v_star(w, alpha) - _v(w, chosens[k], alpha)
        w += rates[R_BETA] * e * traces[k]


@compiled
def eq16_reward(e_now: float, e_last: float, cap: float) -> float:
    """Eq. 16 for an event that did not fail: exp(−(E − E_last)) − 1, capped at ``cap``
    (taken literally it is unbounded when a large error shrinks).

    The exponential is the C library's (``math.exp``, what compiled code calls): NumPy's own
    ``np.exp`` differs from it in the last bit for about 1 argument in 20 on CPUs with
    AVX-512, so with it the same seed learned different numbers on different CPUs."""
    return min(math.exp(-(e_now - e_last)) - 1.0, cap)


class Task(NamedTuple):
    """Stage 2's task: the target gait, the partition, where the rule bases change, and how
    long a trial is."""

    target_state: np.ndarray  # (3, 4) θ_p^d
    target_actions: np.ndarray  # (3, 6) A_p^d
    centres: np.ndarray  # (4, 3)
    widths: np.ndarray  # (4,) eq. 16's normalisation
    bases: int  # fal.rule_bases as BASES
    steps_per_trial: int
    per_step: bool  # fal.decisions 'per_step'
    knee_locked: bool


class Learner(NamedTuple):
    """FAL's arrays, learned into in place, and its rates (R_*)."""

    ws: Tables
    traces: Tables
    chosens: Tables
    values: Tables
    rates: np.ndarray


class Inputs(NamedTuple):
    """Everything ``run_trial`` takes besides the floor and the generator: built once per
    walker by ``inputs``."""

    physics: Physics
    task: Task
    learner: Learner


def inputs(engine: Any, target: Any, cfg: Any, learners: list[Any]) -> Inputs:
    """``run_trial``'s inputs for FAL ``learners`` (their arrays as they are, so the trial
    learns into them) on ``engine``, correcting ``target`` under ``cfg`` (an ``exp.fal``)."""
    rates = np.array([cfg.beta, cfg.gamma, cfg.lam, cfg.big_gamma, cfg.epsilon, cfg.reward_cap])
    return Inputs(
        engine.physics(),
        Task(
            target.state,
            target.actions,
            np.array(cfg.centres, dtype=float),
            cfg.widths(),
            BASES[cfg.rule_bases],
            cfg.steps_per_trial,
            cfg.decisions == "per_step",
            bool(engine.walker.knee_locked),
        ),
        Learner(
            tuple(lr.w_ for lr in learners),
            tuple(lr.trace_ for lr in learners),
            tuple(lr.chosen_ for lr in learners),
            tuple(lr.values for lr in learners),
            rates,
        ),
    )


@compiled
def run_trial(
    y: np.ndarray,
    par: np.ndarray,
    heights: np.ndarray,
    given: Inputs,
    best: Tables,  # greedy: each rule's best local action's value
    rng: np.random.Generator,
    learn: bool,
) -> tuple[float, int]:
    """A trial from the post-heel-strike state (y, par) over ``heights`` until a phase fails
    or ``steps_per_trial`` steps; returns (return, steps). ``learn`` False: the greedy
    policy, nothing learned, no draws (the return is then 0)."""
    limits, iopt, fopt = given.physics
    target_state, target_actions, centres, widths = given.task[:4]
    bases, steps_per_trial, per_step, knee_locked = given.task[4:]
    ws, traces, chosens, values, rates = given.learner
    n_alpha = ws[0].shape[0]
    alpha = np.zeros(n_alpha)
    alpha_next = np.zeros(n_alpha)
    err = np.empty(4)
    u = np.zeros(3)
    action = np.empty(6)
    t, t_step, h = 0.0, 0.0, fopt[hy.O_H0]
    tlimit = fopt[hy.O_TLIMIT]
    knee = m.KNEE_LOCKED
    phase, step = np.int64(1), 0  # phase as the other callers pass it (not a literal)
    total = 0.0
    e_now, e_last = 0.0, 0.0
    have_last = False
    while True:
        decide = phase == 1 or not per_step
        if decide:
            e_now = section_error(target_state, phase, y, widths, err)
            block = rule_base(bases, step, phase, steps_per_trial)
            if learn:
                truth_values_into(err, centres, block, alpha_next)
                if have_last:
                    r = eq16_reward(e_now, e_last, rates[R_CAP])
                    _update(ws, traces, chosens, alpha, alpha_next, False, r, rates)
                    total += r
                alpha, alpha_next = alpha_next, alpha
                _act(ws, traces, chosens, values, alpha, rates, rng, u)
            else:
                truth_values_into(err, centres, block, alpha)
                greedy_u(best, alpha, block, u)
        apply_offsets_into(target_actions[phase - 1], u, action)
        code, t, y, knee, h = hy.run_phase(
            phase,
            y,
            t,
            t_step + tlimit,
            par,
            action,
            heights[step : step + 3],
            limits,
            iopt,
            fopt,
            knee,
            h,
        )
        if code != hy.OK:
            if learn:
                _update(ws, traces, chosens, alpha, alpha_next, True, -1.0, rates)
            return total - 1.0 if learn else 0.0, step
        if phase == 3:
            step += 1
            t_step = t
            phase = 1
        else:
            phase = 3 if (phase == 1 and knee_locked) else phase + 1
        if step >= steps_per_trial:
            if not learn:
                return 0.0, step
            e_end = section_error(target_state, phase, y, widths, err)
            r = eq16_reward(e_end, e_now, rates[R_CAP])
            truth_values_into(
                err, centres, rule_base(bases, step, phase, steps_per_trial), alpha_next
            )
            _update(ws, traces, chosens, alpha, alpha_next, False, r, rates)
            return total + r, step
        if decide:
            e_last = e_now
            have_last = True
