"""fal.variant 'focused' (pdwctl/learning/focused.py): the learner that spends its trials where
walks fall, held to what defines it."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import experiment
from typer.testing import CliRunner

from pdwctl import results
from pdwctl.cli import app
from pdwctl.config import apply_overrides
from pdwctl.learning.focused import FALL, FALLEN, FocusedLearner, joint_offsets, prior_values
from pdwctl.learning.train_fal import greedy_walk, train_fal
from pdwctl.policy.target import target_from
from pdwctl.walker.engine import simulate
from pdwctl.walker.terrain import Terrain

FLOOR = Terrain(kind="steps", low=-0.04, high=0.02, seed=2_000_000_011)  # an examples' floor


@pytest.fixture(scope="module")
def setting(learned_gait):
    exp = apply_overrides(experiment("paper-fixed-floor"), {"fal.steps_per_trial": 10})
    return exp, target_from(results.read_gait(learned_gait))


def test_the_prior_ranks_the_offsets_and_only_the_best_b_are_worth_trying():
    d = np.array([3.0, np.inf, 0.5, 2.0, 1.0, np.inf])
    v = prior_values(d, branch=2)
    assert list(np.argsort(-v, kind="stable")) == [2, 4, 3, 0, 1, 5]  # nearest first
    assert np.all((v[[2, 4]] > FALL) & (v[[2, 4]] < 0)) and np.all(v[[3, 0, 1, 5]] < FALL)
    assert np.all(v > FALLEN)  # a fall where it was taken is below every untried offset
    assert joint_offsets(experiment("paper-fixed-floor").fal).shape == (147, 3)


def test_flat_floor_is_walked_at_the_first_trial(setting):
    exp, target = setting
    learner = FocusedLearner(exp, target)
    assert learner.trial(Terrain()) == (10.0, 10)


def test_it_learns_a_fixed_floor_that_open_loop_and_its_first_walk_fall_on(setting):
    """Exploring only where the last walk fell: a floor learn-gait seed 0's gait falls on at
    step 2, learned within 60 trials (it took 15 when this test was written); the policy's
    greedy walk through simulate walks it too."""
    exp, target = setting
    learner = FocusedLearner(exp, target)
    open_loop = simulate(learner.engine, target.actions, target.fixed_point, FLOOR, 10)
    assert open_loop.steps < 10
    steps = [learner.trial(FLOOR)[1] for _ in range(60)]
    assert steps[0] < 10 and 10 in steps
    walk = simulate(
        learner.engine, learner.policy.controller(learner.engine), target.fixed_point, FLOOR, 10
    )
    assert walk.steps == 10


def test_a_walk_of_the_policy_never_depends_on_the_walks_before_it(setting):
    """Rules no trial reached take their prior when a walk reaches them, in a copy: the
    stored policy is not changed, and a floor walks the same after other floors."""
    exp, target = setting
    learner = FocusedLearner(exp, target)
    learner.trial(FLOOR)
    pol = learner.policy
    w, known = pol.w.copy(), pol.known.copy()
    floors = [Terrain(kind="steps", low=-0.01, high=0.01, seed=2_000_000_100 + k) for k in range(4)]

    def walk(floor):
        return simulate(
            learner.engine, pol.controller(learner.engine), target.fixed_point, floor, 10
        )

    alone = walk(floors[-1])
    ctrl = pol.controller(learner.engine)
    for floor in floors:  # one controller, several walks in a row
        last = simulate(learner.engine, ctrl, target.fixed_point, floor, 10)
    assert last.steps == alone.steps
    np.testing.assert_array_equal(last.post_heel, alone.post_heel)
    np.testing.assert_array_equal(pol.w, w)
    np.testing.assert_array_equal(pol.known, known)


def test_a_wall_exhausts_each_step_then_blames_the_step_before(setting):
    exp, target = setting
    exp = apply_overrides(exp, {"fal.branch": 3})
    learner = FocusedLearner(exp, target)
    wall = Terrain(kind="list", heights=(0.0, 0.15))  # a 15 cm rise at step 2
    first = learner.walk(wall.footholds(10))
    for _ in range(3):  # three offsets fall at step 1 ...
        walked = learner.walk(wall.footholds(10))
        assert walked.steps == 1 and walked.fell
        learner.learn(walked)
    # ... so step 1's state is as bad as a fall, and step 0's offset is blamed
    assert learner.walk(wall.footholds(10)).actions[0] != first.actions[0]


def test_train_fal_writes_a_focused_policy_that_evaluate_reads_and_export_refuses(
    learned_gait, tmp_path
):
    out = tmp_path / "focused.h5"
    args = [
        "train-fal", "paper-fixed-floor", "--gait", str(learned_gait), "-o", str(out),
        "--set", f"fal.fixed_floor_seed={FLOOR.seed}", "--set", "fal.steps_per_trial=10",
        "--set", "fal.trials=30",
    ]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    fal = results.read_fal(out)
    assert fal["variant"] == "focused" and fal["w"][0].shape == (10 * 81, 147)
    exp = apply_overrides(experiment("paper-fixed-floor"), {
        "fal.fixed_floor_seed": FLOOR.seed, "fal.steps_per_trial": 10, "fal.trials": 30,
    })  # fmt: skip
    run = train_fal(exp, target_from(results.read_gait(learned_gait)), 0)
    np.testing.assert_array_equal(fal["w"][0], run.policy.w)  # the file holds the run
    assert greedy_walk(exp, run.policy.target, run).steps == 10
    ev = tmp_path / "ev.h5"
    res = CliRunner().invoke(app, [
        "evaluate", "paper-uneven", "--policy", str(out), "-o", str(ev), "--terrains", "2",
        "--set", "evaluate.ranges=[[flat, 0, 0]]",
    ])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert set(results.read_evaluation(ev)[0]["flat"]) == {"open_loop", "baseline", "fal"}
    res = CliRunner().invoke(app, ["export", str(out), "-o", str(tmp_path / "x.pdwc")])
    assert res.exit_code == 6 and "fal.variant 'focused'" in res.output


def test_the_perceptive_option_before_any_trial_is_the_search_with_foresight(setting):
    """fal.inputs 'state_and_foothold': with no corrections learned, Q is the prior taken at
    the state reached on the floor seen, so its walk is the greedy search with foresight's,
    step for step; through simulate the policy sees the same footholds (Stepper.ground)."""
    from pdwctl.search import StepSearch

    exp, target = setting
    exp = apply_overrides(exp, {"fal.inputs": "state_and_foothold", "fal.steps_per_trial": 6})
    learner = FocusedLearner(exp, target)
    h = FLOOR.footholds(7)
    walked = learner.walk(h)
    search, s, greedy = StepSearch(exp, target), target.fixed_point, []
    for k in range(6):  # the greedy search's sections, step by step
        greedy.append(s)
        kids = search.children(s, h[k : k + 3])
        if not kids:
            break
        s = kids[0]
    np.testing.assert_allclose(np.array(walked.sections), np.array(greedy), atol=1e-9)
    assert learner.policy.w.shape == (7 * 6 * 81, 147)  # a base per rise set and step
    walk = simulate(
        learner.engine, learner.policy.controller(learner.engine), target.fixed_point, FLOOR, 6
    )
    assert walk.steps == walked.steps
    n = len(walked.sections)
    np.testing.assert_allclose(np.array(walk.post_heel[:n]), np.array(walked.sections), atol=1e-9)


def test_the_perceptive_option_is_refused_for_the_papers_variant():
    from pdwctl.errors import ConfigError

    with pytest.raises(ConfigError, match="state_and_foothold"):  # paper-uneven pins 'paper'
        apply_overrides(experiment("paper-uneven"), {"fal.inputs": "state_and_foothold"})
