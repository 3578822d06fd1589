"""Robustness measures (pdwctl/robustness.py, pdwctl analyze): each against what defines it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SMALL_ANALYZE, engine, experiment
from typer.testing import CliRunner

from pdwctl import results
from pdwctl import robustness as rb
from pdwctl.cli import app
from pdwctl.policy.target import target_from
from pdwctl.search import StepSearch
from pdwctl.walker.terrain import Terrain


@pytest.fixture(scope="module")
def gait(learned_gait):
    exp = experiment("paper-uneven")
    return exp, engine(exp), target_from(results.read_gait(learned_gait))


def test_the_gait_sensitivity_norm_is_the_real_walks_response_to_a_small_step(gait):
    """Hobbelen and Wisse's GSN from the linearised step map equals, to first order, the
    2-norm of the step-time deviations of a real walk over one small change of floor level."""
    _, eng, target = gait
    sen = rb.sensitivity(eng, target.actions, target.fixed_point)
    assert sen is not None and sen.stable
    np.testing.assert_allclose(sen.fixed_point, target.fixed_point, atol=1e-9)
    eps = 1e-4
    heights = np.zeros(32)
    heights[2:] = eps
    _, times, n = rb.walk_heights(eng, target.actions, sen.fixed_point, heights)
    assert n == 30
    real = (times - sen.step_time) / eps
    linear = sen.response(30)
    assert abs(linear[0]) > 1.0  # the floor does move the step time
    np.testing.assert_allclose(real, linear, atol=0.02 * np.max(np.abs(linear)))
    assert sen.norm == pytest.approx(float(np.sqrt(np.sum(real**2))), rel=0.01)
    # and the Lyapunov sum is the sum of the impulse response's squares
    assert sen.norm == pytest.approx(float(np.sqrt(np.sum(sen.response(400) ** 2))), rel=1e-9)


@pytest.mark.parametrize("p", [0.02, 0.1, 0.5])
def test_first_passage_time_is_one_over_a_constant_fall_probability(p):
    """With a constant fall probability p per step the chain's MFPT is 1/p (Byl and
    Tedrake): the estimate from censored walks finds it, and its 95 % interval covers it in
    about 95 % of repeated experiments."""
    rng = np.random.default_rng(7)
    cap, covered, estimates = 60, 0, []
    for _ in range(400):
        first = rng.geometric(p, size=200)  # the step that falls, 1, 2, ...
        fell = first <= cap
        steps = np.where(fell, first - 1, cap)  # steps completed
        fp = rb.first_passage(steps, fell, cap)
        estimates.append(fp.mean)
        covered += fp.ci[0] <= 1 / p <= fp.ci[1]
    assert np.median(estimates) == pytest.approx(1 / p, rel=0.03)
    assert 0.91 <= covered / 400 <= 0.99


def test_walks_that_never_fall_give_an_infinite_time_and_a_lower_bound():
    fp = rb.first_passage(np.full(10, 100), np.zeros(10, dtype=bool), 100)
    assert math.isinf(fp.mean) and math.isinf(fp.ci[1])
    assert fp.ci[0] == pytest.approx(1000 / 3.69, rel=0.01)  # the rule of three, about
    with pytest.raises(ValueError):
        rb.first_passage([], [], 10)


def test_the_largest_step_is_survived_and_a_slightly_larger_one_is_not(gait):
    _, eng, target = gait
    for sign in (-1.0, 1.0):
        ok, bad = rb.step_bracket(
            eng, target.actions, target.fixed_point, sign, 12, 0.002, 0.15, 2e-4
        )
        assert 0.002 <= ok < bad <= ok + 2e-4
        assert rb.survives_step(eng, target.actions, target.fixed_point, sign * ok, 12)
        assert not rb.survives_step(eng, target.actions, target.fixed_point, sign * bad, 12)
    assert rb.survives_step(eng, target.actions, target.fixed_point, 0.0, 40)


def test_the_trial_bound_walks_flat_floor_at_once_and_never_a_wall(gait):
    exp, _, target = gait
    search = StepSearch(exp, target)
    flat = search.trial_bound(Terrain().footholds(8), 8, trials=5, branch=3)
    assert flat.walked and flat.trials == 1
    wall = Terrain(kind="list", heights=(0.0, 0.15)).footholds(6)
    stuck = search.trial_bound(wall, 6, trials=30, branch=3)
    assert not stuck.walked and stuck.deepest == 1
    # backtracking: 3 offsets fall at step 1, then the next at step 0 is tried, and so on:
    # after 3 × 3 trials every choice within the branch is spent, before the budget
    assert stuck.trials == 9
    h = Terrain(kind="steps", low=-0.04, high=0.02, seed=2_000_000_001).footholds(8)
    a, b = search.trial_bound(h, 8, 40, 4), search.trial_bound(h, 8, 40, 4)
    assert a == b  # deterministic: every trial is a replay plus the prior's choices


def test_analyze_writes_every_measure_and_its_figure(learned_gait, tmp_path):
    out = tmp_path / "rb.h5"
    res = CliRunner().invoke(
        app, ["analyze", str(learned_gait), "-o", str(out), "--workers", "1", *SMALL_ANALYZE]
    )
    assert res.exit_code == 0, res.output
    assert results.root_attrs(out)["kind"] == "robustness"
    rb_ = results.read_robustness(out)
    assert list(rb_["controllers"]) == ["open_loop", "baseline"]
    for c in rb_["controllers"].values():
        assert c["gait_sensitivity_norm"] > 0 and c["stable"]
        assert c["largest_step_down"] > 0 and c["largest_step_up"] > 0
        assert set(c["first_passage"]) == {"steps_-0.02_0.01", "steps_-0.04_0.02"}
        for p in c["first_passage"].values():
            assert p["walks"] == 6 and p["mean_ci"][0] <= p["mean"] <= p["mean_ci"][1]
    assert rb_["bounds"]["floors"] == 2 and rb_["bounds"]["offsets"] == 147
    assert rb_["attrs"]["source"] == learned_gait.name
    assert "GSN" in res.output and "trial bound" in res.output
    figs = CliRunner().invoke(app, ["plot", str(out), "-o", str(tmp_path / "fig")])
    assert figs.exit_code == 0, figs.output
    assert (tmp_path / "fig" / "first_passage.png").stat().st_size > 10_000


def test_select_robust_keeps_every_distinct_gait_and_takes_the_best_by_its_metric(tmp_path):
    """learn-gait --seeds 2: seeds 0 and 1 find different gaits (0.386 m and 0.356 m
    steps); /gaits keeps both with their measures on validation floors, and /gait is the
    one whose key (search walks, mean steps, step down) is largest."""
    out = tmp_path / "two.h5"
    args = [
        "learn-gait", "paper-flat", "--seeds", "2", "--workers", "1", "-o", str(out),
        "--set", "learn_gait.select=robust", "--set", "analyze.bound_floors=3",
        "--set", "analyze.step_steps=8",
    ]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    gaits = results.read_gaits(out)
    assert gaits["select"] == "robust" and len(gaits["first_seed"]) == 2
    keys = [
        (w, m, d)
        for w, m, d in zip(
            gaits["validation_walked"],
            gaits["validation_mean_steps"],
            gaits["largest_step_down"],
            strict=True,
        )
    ]
    chosen = int(gaits["chosen"])
    assert keys[chosen] == max(keys)
    np.testing.assert_array_equal(
        results.read_gait(out)["fixed_point"], gaits["fixed_point"][chosen]
    )
    assert results.root_attrs(out)["seed"] == gaits["first_seed"][chosen]
    assert res.output.count("gait of seeds") == 2


def test_distinct_gaits_groups_the_seeds_that_found_the_same_gait():
    from types import SimpleNamespace

    from pdwctl.app.core import distinct_gaits

    def run(seed, s, a=0.0):
        gait = SimpleNamespace(actions=np.full((3, 6), a), fixed_point=np.array(s, dtype=float))
        return SimpleNamespace(seed=seed, gait=gait)

    runs = [
        run(0, [0.3, -0.3, -1.6, -1.3]),
        run(1, [0.3, -0.3, -1.6, -1.3], a=1.0),  # other actions: another gait
        SimpleNamespace(seed=2, gait=None),
        run(3, [0.3 + 1e-8, -0.3, -1.6, -1.3]),  # the same gait, to Newton's tolerance
        run(4, [0.31, -0.31, -1.6, -1.3]),
    ]
    assert [[r.seed for r in g] for g in distinct_gaits(runs)] == [[0, 3], [1], [4]]
