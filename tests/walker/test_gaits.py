"""The simulator against independent published gaits, and the paper robot's hand-set gait."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import engine, experiment

from pdwctl.analysis import find_gait
from pdwctl.walker.engine import simulate


def test_compass_gait_reaches_goswamis_published_fixed_point():
    """Goswami, Thuilot & Espiau (1996), 3° slope: (0.2187, −0.3234, −1.0918, −0.3772)."""
    exp = experiment("compass-gait")
    start = exp.initial.section() + np.array([0.01, -0.01, 0.02, -0.02])  # not handed the answer
    gait = find_gait(engine(exp), exp.actions.array(), start)
    np.testing.assert_allclose(gait.fixed_point, [0.2187, -0.3234, -1.0918, -0.3772], atol=5e-4)
    assert gait.step_period == pytest.approx(0.7347, abs=5e-4)
    assert gait.residual < 1e-9
    assert gait.stable
    assert abs(gait.multipliers[-1]) < 1e-6  # the structural zero of the section


def test_kneed_walker_reaches_hsu_chens_published_fixed_point():
    """Hsu Chen (2007), MIT thesis sec. 3.3: q1 = 0.1877, q2 = −0.2884, q̇1 = −1.1014, q̇2 = −0.0399.

    The thesis integrated with a fixed 1 ms step; we (and another independent public
    implementation) get (0.18819, −0.28899, −1.10959, −0.05715): the angles agree to 1e-3 and
    θ̇1 to 1 %, θ̇3 (a small number, sensitive to the impact instant) to 0.02 rad/s. Its
    period, read off the thesis's energy plot, is 0.559 s ± 2 %.
    """
    exp = experiment("kneed-walker")
    gait = find_gait(engine(exp), exp.actions.array(), exp.initial.section())
    s = gait.fixed_point
    assert s[0] == pytest.approx(0.1877, abs=1e-3)
    assert s[1] == pytest.approx(-0.2884, abs=1e-3)
    assert s[2] == pytest.approx(-1.1014, rel=0.01)
    assert s[3] == pytest.approx(-0.0399, abs=0.02)
    assert gait.step_period == pytest.approx(0.559, rel=0.02)
    assert gait.stable


def test_paper_robot_walks_15_steps_onto_a_stable_gait(paper):
    """The issue's independent implementation: 15 steps, step ≈ 0.37 m, period ≈ 0.53 s,
    normal force ≥ 17 N, friction demand < 0.5."""
    eng = engine(paper)
    walk = simulate(
        eng,
        paper.actions.array(),
        paper.initial.section(),
        paper.terrain.to_terrain(),
        15,
        record=False,
    )
    assert walk.steps == 15 and walk.failure == ""
    last = walk.post_heel[-1]
    gait = find_gait(eng, paper.actions.array(), paper.initial.section())
    assert gait.stable and gait.residual < 1e-9
    np.testing.assert_allclose(gait.fixed_point, last, atol=1e-3)  # it had settled there
    assert gait.step_length == pytest.approx(0.37, abs=0.01)
    assert gait.step_period == pytest.approx(0.53, abs=0.01)
    assert gait.min_normal_force >= 17.0
    assert gait.max_friction_demand < 0.5


def test_compass_step_map_equals_an_independent_closed_form_model():
    """Hand-derived Lagrange equations and a momentum-based impact law (tests/closed_form_compass)
    give the generic engine's step map for the compass gait."""
    import closed_form_compass as cf

    exp = experiment("compass-gait", **{"simulation.rtol": 1e-12, "simulation.atol": 1e-13})
    eng = engine(exp)
    from pdwctl.analysis import step_map

    for s in ([0.2187, -0.3234, -1.0918, -0.3772], [0.25, -0.3547, -1.2, -0.2]):
        s = np.array(s)
        ours, why = step_map(eng, exp.actions.array(), s)
        assert why == ""
        _, theirs = cf.walk_step(s.copy(), cf.goswami_parameters(), 1e-12, 1e-13, 0.05)
        np.testing.assert_allclose(ours, theirs, atol=1e-9)
