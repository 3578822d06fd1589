"""One checker for every learner, in scikit-learn's check_estimator spirit.

Each learner pdwctl ships is described once in LEARNERS; every check runs on each. A new
learner joins by adding its entry, and then has to pass all of them:
- the same seed gives the same tables, and another seed other tables;
- a run stopped after k trials (Ctrl-C, or the progress callback) holds exactly the tables of
  a straight run of k trials;
- a second Ctrl-C in the middle of trial k + 1 keeps exactly those too;
- where the learner can resume, a resumed run equals a straight one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import pytest
from conftest import engine, experiment

from pdwctl.config import Experiment, apply_overrides


@dataclass(frozen=True)
class Learner:
    name: str
    exp: Callable[[int], Experiment]  # the experiment, capped at n trials
    run: Callable[..., Any]  # run(exp, seed, on_trial=None, resume=None)
    tables: Callable[[Any], list[np.ndarray]]
    trial_owner: Any  # the class whose ``trial`` method runs one trial
    resumes: bool


def _gait_exp(n: int) -> Experiment:
    return apply_overrides(experiment("paper-flat"), {"learn_gait.trials": n})


def _run_gait(exp: Experiment, seed: int, on_trial=None, resume=None) -> Any:
    from pdwctl.learning.gait import learn_gait

    return learn_gait(exp, seed, on_trial, resume=resume)


@cache
def _target() -> Any:
    from pdwctl.analysis import find_gait
    from pdwctl.policy.target import target_from

    exp = experiment("paper-flat")
    g = find_gait(engine(exp), exp.actions.array(), exp.initial.section())
    return target_from({"state": g.state, "actions": g.actions, "fixed_point": g.fixed_point})


def _fal_exp(n: int) -> Experiment:
    # keep 'last': the tables are what was learned (keep 'best' may hold eq. 17's start)
    over = {"fal.trials": n, "fal.steps_per_trial": 8, "fal.keep": "last"}
    return apply_overrides(experiment("fal-moderate"), over)


def _run_fal(exp: Experiment, seed: int, on_trial=None, resume=None) -> Any:
    from pdwctl.learning.train_fal import train_fal

    return train_fal(exp, _target(), seed, on_trial, resume=resume)


def _focused_exp(n: int) -> Experiment:
    over = {"fal.trials": n, "fal.steps_per_trial": 8, "fal.variant": "focused"}
    return apply_overrides(experiment("fal-moderate"), over)


def _owner(module: str, name: str) -> Any:
    import importlib

    return getattr(importlib.import_module(module), name)


LEARNERS = [
    Learner(
        "learn-gait Q(λ)",
        _gait_exp,
        _run_gait,
        lambda r: [r.q],
        ("pdwctl.learning.gait", "GaitLearner"),
        resumes=True,
    ),
    Learner(
        "train-fal FAL",
        _fal_exp,
        _run_fal,
        lambda r: list(r.w),
        ("pdwctl.learning.train_fal", "FALWalker"),
        resumes=True,
    ),
    Learner(
        "train-fal focused",
        _focused_exp,
        _run_fal,
        lambda r: [r.policy.w, r.policy.known],
        ("pdwctl.learning.focused", "FocusedLearner"),
        resumes=True,
    ),
]
IDS = [lr.name for lr in LEARNERS]
K = 10  # trials before the stop


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def _stop_at(k: int) -> Callable[..., None]:
    def on_trial(n: int, *_: Any) -> None:
        if n == k:
            raise KeyboardInterrupt

    return on_trial


@pytest.mark.parametrize("lr", LEARNERS, ids=IDS)
def test_the_same_seed_gives_the_same_tables_and_another_seed_others(lr):
    exp = lr.exp(K)
    first, again, other = lr.run(exp, 4), lr.run(exp, 4), lr.run(exp, 5)
    assert _same(lr.tables(first), lr.tables(again))
    assert not _same(lr.tables(first), lr.tables(other))


@pytest.mark.parametrize("lr", LEARNERS, ids=IDS)
def test_a_run_stopped_after_k_trials_is_a_straight_run_of_k(lr):
    straight = lr.run(lr.exp(K), 2)
    stopped = lr.run(lr.exp(3 * K), 2, _stop_at(K))
    assert stopped.interrupted and stopped.trials == K and not straight.interrupted
    assert _same(lr.tables(stopped), lr.tables(straight))


@pytest.mark.parametrize("lr", LEARNERS, ids=IDS)
def test_a_second_ctrl_c_mid_trial_keeps_the_trials_before_it(lr, monkeypatch):
    owner = _owner(*lr.trial_owner)
    real = owner.trial
    calls = {"n": 0}

    def interrupted_at_k_plus_one(self, *args):
        calls["n"] += 1
        out = real(self, *args)  # the trial runs (and learns), then the Ctrl-C lands
        if calls["n"] == K + 1:
            raise KeyboardInterrupt
        return out

    straight = lr.run(lr.exp(K), 2)
    monkeypatch.setattr(owner, "trial", interrupted_at_k_plus_one)
    cut = lr.run(lr.exp(3 * K), 2)
    assert cut.interrupted and cut.trials == K
    assert _same(lr.tables(cut), lr.tables(straight))


@pytest.mark.parametrize("lr", LEARNERS, ids=IDS)
def test_a_resumed_run_equals_a_straight_one(lr):
    if not lr.resumes:
        pytest.skip(f"{lr.name} cannot resume yet")
    straight = lr.run(lr.exp(3 * K), 2)
    part = lr.run(lr.exp(3 * K), 2, _stop_at(K))
    rest = lr.run(lr.exp(3 * K), 2, resume=part)
    assert rest.trials == straight.trials
    assert _same(lr.tables(rest), lr.tables(straight))


def test_a_resumed_fal_run_keeping_its_best_equals_a_straight_one():
    """fal.keep 'best' carries validations and the advantages it kept across the stop: a run
    stopped after 15 trials and resumed to 30 validates, keeps and learns as one of 30."""
    over = {"fal.trials": 30, "fal.steps_per_trial": 8, "fal.keep": "best"}
    over |= {"fal.validate_every": 10, "fal.validation_floors": 3}
    exp = apply_overrides(experiment("fal-moderate"), over)
    straight = _run_fal(exp, 3)
    part = _run_fal(exp, 3, _stop_at(15))
    assert part.interrupted and part.trials == 15
    rest = _run_fal(exp, 3, resume=part)
    assert rest.validation == straight.validation and rest.kept_at == straight.kept_at
    assert rest.returns == straight.returns and rest.learned_at == straight.learned_at
    assert _same(rest.w, straight.w) and _same(rest.w_last, straight.w_last)
