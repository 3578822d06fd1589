"""learn-gait's trial in compiled code: one Python call per trial, not one per phase.

The same trial as ``gait_trial`` of tests/oracles.py (the readable path, kept as the oracle the
tests compare with): the phases walked through ``hybrid.run_segment`` exactly as ``Stepper``
drives them, Watkins's Q(λ) exactly as ``qlambda.QLambda`` updates it, and the generator
drawn in the same order (qlambda's compiled ``act`` and ``update``, which ``QLambda`` itself
calls). The result is bit for bit the Python path's.

The one part that stays in Python is refining a fixed point with the root solver: when the
last two sections agree within the tolerances under the same actions, ``run_trial`` returns
``CANDIDATE`` with its state kept in ``TrialState``; the caller refines, and either ends the
trial (a gait) or calls ``run_trial`` again to carry on.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..walker import compiled
from ..walker import hybrid as hy
from ..walker import model as m
from ..walker.engine import Physics
from .qlambda import act as _act
from .qlambda import update as q_update

# run_trial's outcomes
FAILED = 0  # a phase failed: the terminal update is done
CAPPED = 1  # the step cap: the trial ends with the last update done
CANDIDATE = 2  # the last two sections agree: the caller refines, then ends or resumes

# stage 1's rewards (docs/learning.md): a failed step, a walked step, a stable gait found;
# the one place they are written (gait.py's oracle and the env read them here)
REWARD_FAIL = -1.0
REWARD_STEP = 1.0
REWARD_GAIT = 100.0

# the scalars of a trial in flight, in TrialState.f / TrialState.i
F_T, F_TSTEP, F_H, F_TOTAL = 0, 1, 2, 3
I_PHASE, I_STEP, I_KNEE, I_S, I_A, I_NPOST, I_CODE = 0, 1, 2, 3, 4, 5, 6


@compiled
def _state(phase: int, y: np.ndarray, par: np.ndarray, width: float, bins: int) -> int:
    """(phase, bin of K = ½ m |v_com|²) as one index (GaitLearner.state)."""
    k = m.com_kinetic_energy(y, par)
    b = min(int(k / width), bins - 1)
    return (phase - 1) * bins + b


@compiled
def _section(y: np.ndarray) -> np.ndarray:
    return np.array([y[0], y[1], y[3], y[4]])


class Task(NamedTuple):
    """Stage 1's task: the floor (flat: heights all 0), the per-phase action sets, the energy
    bins of the state, the fixed-point tolerances and how long a trial is."""

    heights: np.ndarray
    sets: np.ndarray  # (3, actions, 6), each phase's set padded with zeros
    bins: int
    width: float  # J, one energy bin
    tols: np.ndarray  # fixed_point (angle_tol, rate_tol)
    steps_per_trial: int
    knee_locked: bool


class Learner(NamedTuple):
    """Q(λ)'s arrays, learned into in place, and its settings."""

    q: np.ndarray
    e: np.ndarray
    valid: np.ndarray
    rates: np.ndarray  # (β, γ, λ)
    epsilon: float
    replacing: bool


class Inputs(NamedTuple):
    """Everything ``run_trial`` takes besides the trial's state and the generator."""

    physics: Physics
    task: Task
    learner: Learner


@compiled
def run_trial(
    fs: np.ndarray,
    ints: np.ndarray,
    y: np.ndarray,
    par: np.ndarray,
    used: np.ndarray,
    post: np.ndarray,
    resume: bool,
    given: Inputs,
    rng: np.random.Generator,
) -> int:
    """A trial from the state in (fs, ints, y, par, used, post) until it fails, reaches the
    step cap, or meets a fixed-point candidate; ``resume``: carry on after a candidate the
    caller rejected. ``used`` (2, 3): the action indices of the previous and the current step;
    ``post`` (3, 4): the last three post-heel-strike sections, newest last."""
    limits, iopt, fopt = given.physics
    heights, sets, bins, width, tols, steps_per_trial, knee_locked = given.task
    q, e, valid, rates, epsilon, replacing = given.learner
    tlimit = fopt[hy.O_TLIMIT]
    s, a = ints[I_S], ints[I_A]
    total = fs[F_TOTAL]
    if resume:
        # a rejected candidate: the step's reward, then on as GaitLearner.trial goes on
        used[0, :] = used[1, :]
        used[1, :] = -1
        r = REWARD_STEP
    while True:
        if not resume:
            phase = ints[I_PHASE]
            used[1, phase - 1] = a
            step = ints[I_STEP]
            code, t, y2, knee, h = hy.run_phase(
                phase,
                y,
                fs[F_T],
                fs[F_TSTEP] + tlimit,
                par,
                sets[phase - 1, a],
                heights[step : step + 3],
                limits,
                iopt,
                fopt,
                ints[I_KNEE],
                fs[F_H],
            )
            y[:] = y2
            fs[F_T], fs[F_H] = t, h
            ints[I_KNEE], ints[I_CODE] = knee, code
            if code != hy.OK:
                q_update(q, e, valid, s, a, REWARD_FAIL, -1, -1, rates, replacing)
                fs[F_TOTAL] = total + REWARD_FAIL
                return FAILED
            r = 0.0
            if phase == 3:
                ints[I_STEP] = step + 1
                fs[F_TSTEP] = t
                ints[I_PHASE] = 1
                post[0, :] = post[1, :]
                post[1, :] = post[2, :]
                post[2, :] = _section(y)
                ints[I_NPOST] += 1
                r = REWARD_STEP
                if ints[I_NPOST] >= 3 and _same(used) and _close(post, tols):
                    ints[I_S], ints[I_A] = s, a
                    fs[F_TOTAL] = total
                    return CANDIDATE
                used[0, :] = used[1, :]
                used[1, :] = -1
            else:
                ints[I_PHASE] = 3 if (phase == 1 and knee_locked) else phase + 1
        resume = False
        total += r
        s2 = _state(ints[I_PHASE], y, par, width, bins)
        a2 = _act(q, valid, s2, epsilon, rng)
        q_update(q, e, valid, s, a, r, s2, a2, rates, replacing)
        if ints[I_STEP] >= steps_per_trial:
            ints[I_S], ints[I_A] = s2, a2
            fs[F_TOTAL] = total
            return CAPPED
        s, a = s2, a2


@compiled
def _same(used: np.ndarray) -> bool:
    for p in range(3):  # noqa: SIM110 (a plain loop compiles; all() over a generator may not)
        if used[0, p] != used[1, p]:
            return False
    return True


@compiled
def _close(post: np.ndarray, tols: np.ndarray) -> bool:
    """detect_gait's tolerance test on the last two sections; tols = (angle, rate)."""
    for i in range(4):  # noqa: SIM110 (as in _same)
        if abs(post[2, i] - post[1, i]) > tols[0 if i < 2 else 1]:
            return False
    return True


@compiled
def first_action(
    ints: np.ndarray,
    y: np.ndarray,
    par: np.ndarray,
    q: np.ndarray,
    valid: np.ndarray,
    epsilon: float,
    rng: np.random.Generator,
    bins: int,
    width: float,
) -> None:
    """The trial's first state and ε-greedy action, into ints."""
    s = _state(ints[I_PHASE], y, par, width, bins)
    ints[I_S] = s
    ints[I_A] = _act(q, valid, s, epsilon, rng)
