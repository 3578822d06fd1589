"""Every failure has its reason; constructed cases produce the ones they should."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import experiment

from pdwctl.run import run_simulation
from pdwctl.walker.hybrid import FAILURES

CASES = [
    ({"initial.theta1_dot": -0.3}, "falls_backward"),
    ({"contact.friction": 0.05}, "slip"),
    ({"failure.step_time_limit": 0.2}, "step_time"),
    (
        {"actions.phase1": [7.7, 7.7, 5.0, 0.33, -0.33, 0.5], "contact.knee_cap": "fail"},
        "knee_hyperextension",
    ),
    ({"robot.foot.half_angle": 0.2}, "off_foot"),
    ({"actions.phase1": [0.5, 0.5, 0.54, 0.33, -0.33, -0.51]}, "impact_slip"),
    ({"terrain.kind": "list", "terrain.heights": [0.2]}, "trip"),
]


@pytest.mark.parametrize(("overrides", "reason"), CASES, ids=[c[1] for c in CASES])
def test_constructed_failures(overrides, reason):
    sim = run_simulation(experiment("paper-flat", **overrides), 3)
    assert sim.outcome["failure"] == reason
    assert sim.outcome["failure"] in FAILURES


def test_knee_cap_holds_a_knee_pushed_straight():
    """With the cap holding, a knee spring pushing into extension keeps the swing leg straight:
    the straight leg then scuffs (it is as long as the stance leg), never hyper-extends."""
    sim = run_simulation(
        experiment("paper-flat", **{"actions.phase1": [7.7, 7.7, 5.0, 0.33, -0.33, 0.5]}), 1
    )
    q = sim.expanded.q
    assert (q[:, 4] - q[:, 3]).max() <= 1e-12  # φ4 ≤ 0 throughout: the cap held
    assert sim.outcome["failure"] == "scuff"


def test_small_foothold_changes_are_walked_over():
    """±2 mm: the open-loop gait carries it (footholds as h_k, the stance ground follows)."""
    exp = experiment("paper-flat", **{"terrain.kind": "list", "terrain.heights": [-0.002, 0.002]})
    sim = run_simulation(exp, 6)
    assert sim.outcome["steps"] == 6
    np.testing.assert_allclose(np.unique(sim.expanded.foothold[:, 1]), [-0.002, 0.0, 0.002])


def test_a_forked_stepper_walks_on_as_a_fresh_one_and_leaves_the_original_alone():
    from conftest import engine

    from pdwctl.walker.simulate import Stepper
    from pdwctl.walker.terrain import Terrain

    exp = experiment("paper-flat")
    eng = engine(exp)
    acts = exp.actions.array()
    other = acts.copy()
    other[:, 3] += 0.05
    heights = Terrain(kind="uniform", low=-0.005, high=0.005, seed=3).footholds(4)
    start = exp.initial.section()

    def walk(second_step):
        st = Stepper(eng, start, heights)
        for p in range(3):
            st.advance(acts[p])
        for p in range(3):
            st.advance(second_step[p])
        return st

    original = Stepper(eng, start, heights)
    for p in range(3):
        original.advance(acts[p])
    fork = original.fork()
    for p in range(3):
        fork.advance(other[p])
    for p in range(3):
        original.advance(acts[p])
    for st, ref in ((fork, walk(other)), (original, walk(acts))):
        np.testing.assert_array_equal(st.y, ref.y)
        assert st.t == ref.t and st.step == ref.step == 2
        np.testing.assert_array_equal(st.walk().step_actions, ref.walk().step_actions)
    assert not np.array_equal(fork.y, original.y)
