"""The search bound over FAL's action set (pdwctl/search.py)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import experiment

from pdwctl import results
from pdwctl.policy.target import target_from
from pdwctl.search import StepSearch
from pdwctl.walker.terrain import Terrain


@pytest.fixture(scope="module")
def search(learned_gait):
    return StepSearch(experiment("paper-uneven"), target_from(results.read_gait(learned_gait)))


def test_flat_floor_is_walked_by_holding_the_gait(search):
    flat = Terrain().footholds(10)
    assert search.greedy(flat, 10).walked
    zero = next(i for i, u in enumerate(search.offsets) if not np.any(u))
    s = search.target.fixed_point
    np.testing.assert_allclose(search.step(s, flat[:3], search.offsets[zero]), s, atol=1e-8)


def test_a_wall_cannot_be_walked_and_depth_first_never_does_worse_than_greedy(search):
    wall = Terrain(kind="list", heights=(0.0, 0.15)).footholds(6)  # a 15 cm rise at step 2
    assert search.greedy(wall, 6).deepest == search.depth_first(wall, 6, budget=3000).deepest == 1
    for k in range(3):
        h = Terrain(kind="steps", low=-0.04, high=0.02, seed=2_000_000_000 + k).footholds(8)
        g, d = search.greedy(h, 8), search.depth_first(h, 8, budget=3000)
        assert d.deepest >= g.deepest and (d.walked or not g.walked)


def test_choosing_each_output_alone_holds_the_gait_and_stops_at_a_wall(search):
    """greedy_per_output tries 7 + 7 + 3 offsets a step, each output with the others at zero
    (on −4/+2 cm validation floors it walked 0/20 where the joint greedy walked 5/20)."""
    assert search.greedy_per_output(Terrain().footholds(6), 6).walked
    wall = Terrain(kind="list", heights=(0.0, 0.15)).footholds(6)
    assert search.greedy_per_output(wall, 6).deepest == 1
