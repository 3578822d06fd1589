from __future__ import annotations

import numpy as np

from pdwctl.walker.terrain import Terrain


def test_uniform_floor_is_seeded_and_prefix_stable():
    t = Terrain(kind="uniform", low=-0.04, high=0.02, seed=3)
    a, b = t.footholds(5), t.footholds(50)
    np.testing.assert_array_equal(a, b[:7])
    assert a[0] == a[1] == 0.0
    assert np.all((b[2:] >= -0.04) & (b[2:] <= 0.02))
    assert not np.array_equal(a, Terrain(kind="uniform", seed=4).footholds(5))


def test_list_floor_then_flat():
    np.testing.assert_array_equal(
        Terrain(kind="list", heights=(0.01, -0.02)).footholds(3), [0, 0, 0.01, -0.02, 0]
    )


def test_steps_floor_changes_height_by_d_from_one_foothold_to_the_next():
    """docs/model.md's `steps`: h_k = h_{k-1} + d_k, d_k uniform in [low, high]; the same draws as
    `uniform` of the same seed, summed."""
    steps = Terrain(kind="steps", low=-0.04, high=0.02, seed=3).footholds(200)
    uniform = Terrain(kind="uniform", low=-0.04, high=0.02, seed=3).footholds(200)
    d = np.diff(steps)[1:]
    assert steps[0] == steps[1] == 0.0
    np.testing.assert_allclose(d, uniform[2:], atol=1e-15)
    assert np.all((d >= -0.04) & (d <= 0.02))
    assert -2.6 < steps[-1] < -1.4  # drifts down by E[d] = -1 cm a step: about -2 m
    a = Terrain(kind="steps", low=-0.01, high=0.01, seed=5)
    np.testing.assert_array_equal(a.footholds(4), a.footholds(40)[:6])


def test_evaluation_ranges_name_their_kind():
    from pdwctl.evaluate import held_out_floors
    from pdwctl.walker.terrain import FloorRange

    assert FloorRange("steps", -0.04, 0.02).name == "steps_-0.04_0.02"
    assert FloorRange("uniform", -0.01, 0.01).name == "uniform_-0.01_0.01"
    assert FloorRange("flat", 0.0, 0.0).name == FloorRange("steps", 0.0, 0.0).name == "flat"
    for r in (("steps", -0.04, 0.02), ("uniform", -0.005, 0.01), ("steps", -0.1, 0.0)):
        assert FloorRange.from_name(FloorRange(*r).name) == FloorRange(*r)  # read back whole
    floors = held_out_floors("steps", -0.04, 0.02, 0, 3)
    assert [f.kind for f in floors] == ["steps"] * 3 and floors[0].seed == 1_000_000_000


def test_a_policy_is_given_the_floor_its_sensors_read_not_the_physics_vector():
    """Through simulate a policy is asked at every phase's first event with the walker's
    state and the floor: the heights under the swing foot in the coming phase, under the
    stance foot and at the next foothold (issue 32: controllers never see the packed
    physics). The walk is the open-loop one, event for event."""
    from conftest import engine, experiment

    from pdwctl.walker.engine import simulate

    paper = experiment("paper-flat")
    eng, actions = engine(paper), paper.actions.array()
    floor = Terrain(kind="list", heights=(0.004, -0.003, 0.002, 0.001))
    h = floor.footholds(4)
    asked = []

    def policy(step, phase, y, ground):
        asked.append((step, phase, ground.copy()))
        return actions[phase - 1]

    closed = simulate(eng, policy, paper.initial.section(), floor, 4, record=False)
    opened = simulate(eng, actions, paper.initial.section(), floor, 4, record=False)
    assert closed.steps == opened.steps == 4
    np.testing.assert_array_equal(closed.post_heel, opened.post_heel)
    assert [(s, p) for s, p, _ in asked] == [(s, p) for s in range(4) for p in (1, 2, 3)]
    for step, phase, ground in asked:
        window = h[step : step + 3]  # footholds k − 1, k, k + 1 of step k
        np.testing.assert_array_equal(ground, [window[phase - 1], window[1], window[2]])
