"""Watkins's Q(λ) against values computed by hand on a tiny chain MDP."""

from __future__ import annotations

import numpy as np
import pytest

from pdwctl.learning.qlambda import QLambda


def learner(replacing: bool = False) -> QLambda:
    # two states, two actions (0 "advance", 1 "stay"); β = 0.5, γ = 0.9, λ = 0.8
    return QLambda(
        np.ones((2, 2), dtype=bool), beta=0.5, gamma=0.9, lam=0.8, epsilon=0.0, replacing=replacing
    )


def test_ties_at_zero_keep_the_trace_and_an_exploratory_action_cuts_it():
    q = learner()
    # episode 1: (0, advance) → 1, then (1, stay) → 1, then (1, advance) → end with r = 1.
    # With Q = 0 everywhere every action ties for the max, so no trace is cut.
    q.reset()
    assert q.update(0, 0, 0.0, 1, 1) == 0.0
    assert q.e_[0, 0] == pytest.approx(0.72)  # γλ · 1: kept although a' = 1 was "exploratory"
    assert q.update(1, 1, 0.0, 1, 0) == 0.0
    np.testing.assert_allclose([q.e_[0, 0], q.e_[1, 1]], [0.5184, 0.72])
    assert q.update(1, 0, 1.0, None, None) == pytest.approx(1.0)
    # δ = 1 reaches every pair on the trace: Q += β δ e
    np.testing.assert_allclose(q.q_, [[0.2592, 0.0], [0.5, 0.36]])
    assert not q.e_.any()  # a terminal transition ends the traces

    # episode 2: (0, stay) → 0 with a' = advance, greedy: δ = 0.9·0.2592 − 0 = 0.23328
    q.reset()
    assert q.update(0, 1, 0.0, 0, 0) == pytest.approx(0.23328)
    assert q.q_[0, 1] == pytest.approx(0.11664)
    # (0, advance) → 1 with a' = stay although Q(1, advance) = 0.5 is larger: exploratory.
    # a* = advance: δ = 0.9·0.5 − 0.2592 = 0.1908, applied along the trace, then the trace is cut
    assert q.update(0, 0, 0.0, 1, 1) == pytest.approx(0.1908)
    np.testing.assert_allclose(q.q_[0], [0.2592 + 0.0954, 0.11664 + 0.5 * 0.1908 * 0.72])
    assert not q.e_.any()
    # so the next TD error updates (1, stay) alone
    before = q.q_[0].copy()
    assert q.update(1, 1, 0.0, None, None) == pytest.approx(-0.36)
    assert q.q_[1, 1] == pytest.approx(0.18)
    np.testing.assert_array_equal(q.q_[0], before)


def test_replacing_traces_are_set_to_one():
    q = learner(replacing=True)
    q.reset()
    q.update(0, 0, 0.0, 0, 0)
    q.update(0, 0, 0.0, 0, 0)
    assert q.e_[0, 0] == pytest.approx(0.72)  # set to 1 then decayed, not 1.72 · 0.72
    a = learner()
    a.reset()
    a.update(0, 0, 0.0, 0, 0)
    a.update(0, 0, 0.0, 0, 0)
    assert a.e_[0, 0] == pytest.approx(1.72 * 0.72)


def test_epsilon_greedy_respects_the_valid_actions():
    valid = np.array([[True, False, True]])
    q = QLambda(valid, epsilon=1.0, rng=np.random.default_rng(1))
    assert {q.act(0) for _ in range(200)} == {0, 2}
    q.q_[0] = [0.0, 5.0, 1.0]  # an invalid action never wins
    q.epsilon = 0.0
    assert q.act(0) == 2
