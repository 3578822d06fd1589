"""Every failure mode of walker.hybrid.FAILURES, each built: by a whole walk from a
constructed experiment where one exists, else (impact_pull, integration) from a state no walk
we found reaches, handed to the compiled step that judges it."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import engine, experiment

from pdwctl.app.core import run_simulation
from pdwctl.walker import hybrid as hy
from pdwctl.walker.engine import Stepper
from pdwctl.walker.hybrid import FAILURES
from pdwctl.walker.record import phase_par

# (experiment, overrides, steps, the failure). The less obvious ones were found by a seeded
# random search over initial states and actions; each is checked here, not assumed.
CASES = [
    ("paper-flat", {"initial.theta1_dot": -0.3}, 3, "falls_backward"),
    ("paper-flat", {"actions.phase2": [10.198, 14.049, 0.546, 1.208, -0.452, -0.133]}, 3, "fall"),
    ("paper-flat", {"contact.friction": 0.05}, 3, "slip"),
    ("paper-flat", {"failure.step_time_limit": 0.2}, 3, "step_time"),
    (
        "paper-flat",
        {"actions.phase1": [7.7, 7.7, 5.0, 0.33, -0.33, 0.5], "contact.knee_cap": "fail"},
        3,
        "knee_hyperextension",
    ),
    ("paper-flat", {"robot.foot.half_angle": 0.2}, 3, "off_foot"),
    ("paper-flat", {"actions.phase1": [0.5, 0.5, 0.54, 0.33, -0.33, -0.51]}, 3, "impact_slip"),
    ("paper-flat", {"terrain.kind": "list", "terrain.heights": [0.2]}, 3, "trip"),
    ("paper-flat", {"initial.theta1": 0.153}, 3, "bent_knee_touchdown"),
    (
        "paper-flat",
        {
            "actions.phase1": [5.386, 10.129, 0.809, -0.168, -0.103, 0.24],
            "initial.theta3_dot": -3.434,
        },
        3,
        "scuff",
    ),
    (
        "paper-flat",
        {
            "actions.phase1": [10.364, 13.796, 0.985, -0.656, -0.083, 0.509],
            "actions.phase2": [4.537, 11.896, 0.841, -0.032, -0.309, -0.127],
        },
        3,
        "knee_extends_before_m",
    ),
    (
        "paper-flat",
        {
            "initial.theta1": 0.574,
            "initial.theta3": -0.626,
            "initial.theta1_dot": -5.645,
            "initial.theta3_dot": -4.03,
        },
        2,
        "liftoff",
    ),
    ("compass-gait", {"initial.theta3_dot": 1.094}, 3, "swing_falls_back"),
    ("compass-gait", {"initial.theta1_dot": -1.871}, 3, "touchdown_behind"),
    (
        "kneed-walker",
        {
            "initial.theta1": 0.492,
            "initial.theta3": -0.111,
            "initial.theta1_dot": -1.694,
            "initial.theta3_dot": 4.026,
        },
        2,
        "trailing_foot_stuck",
    ),
]


@pytest.mark.parametrize(("name", "overrides", "steps", "reason"), CASES, ids=[c[3] for c in CASES])
def test_constructed_failures(name, overrides, steps, reason):
    sim = run_simulation(experiment(name, **overrides), steps)
    assert sim.outcome["failure"] == reason


def test_a_heel_strike_whose_impulse_would_pull_fails_as_impact_pull():
    """The pre-impact state of a real heel strike, velocities reversed: the swing foot leaves
    the ground, so the plastic impact's normal impulse would have to pull."""
    walk = run_simulation(experiment("paper-flat"), 1).walk
    c = int(np.flatnonzero(walk.ev_kind == hy.EV_C)[0])
    y_minus = walk.ev_y[c, 0].copy()
    par = phase_par(walk, int(walk.ev_step[c]), 3)
    assert hy.heel_strike(y_minus.copy(), par.copy())[0] == hy.OK  # the real one is fine
    y_minus[3:6] *= -1.0
    assert FAILURES[hy.heel_strike(y_minus, par.copy())[0]] == "impact_pull"


def test_a_state_the_integrator_cannot_step_fails_as_integration():
    """An infinite rate: every error estimate is non-finite, the step size shrinks to nothing."""
    exp = experiment("paper-flat")
    section = exp.initial.section().copy()
    section[2] = np.inf
    st = Stepper(engine(exp), section, np.zeros(5))
    assert FAILURES[st.advance(exp.actions.array()[0])] == "integration" == st.failure


def test_every_failure_mode_is_built_here():
    built = {c[3] for c in CASES} | {"impact_pull", "integration"}
    assert built == set(FAILURES) - {""}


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

    from pdwctl.walker.engine import Stepper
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
