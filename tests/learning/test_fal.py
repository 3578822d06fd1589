"""Fuzzy partition and fuzzy advantage learning, against properties and hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pdwctl.learning.fal import FAL, OutputLearner, init_advantages
from pdwctl.policy.fis import N_RULES, memberships, rule_centre, truth_values

CENTRES = np.array([(-0.08, 0, 0.08), (-0.08, 0, 0.08), (-0.24, 0, 0.24), (-0.24, 0, 0.24)])
inputs = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).map(np.array)


@given(inputs)
def test_truth_values_sum_to_one_everywhere(x):
    alpha = truth_values(x, CENTRES)
    assert alpha.shape == (N_RULES,)
    assert alpha.min() >= 0
    assert alpha.sum() == pytest.approx(1.0)
    assert np.count_nonzero(alpha) <= 16  # two triangles per input at most


def _memberships_numpy(x: float, centres) -> np.ndarray:
    """The partition as NumPy reads it (the package's implementation before it was
    compiled, kept as the oracle): searchsorted for the triangle, clamped shoulders."""
    c = np.asarray(centres, dtype=float)
    v = min(max(x, c[0]), c[-1])
    j = min(int(np.searchsorted(c, v, side="right")) - 1, c.size - 2)
    t = (v - c[j]) / (c[j + 1] - c[j])
    mu = np.zeros(c.size)
    mu[j], mu[j + 1] = 1.0 - t, t
    return mu


def _truth_values_numpy(x: np.ndarray, centres) -> np.ndarray:
    alpha = np.ones(1)
    for i in range(4):
        alpha = np.outer(alpha, _memberships_numpy(float(x[i]), centres[i])).ravel()
    return alpha


@given(st.lists(st.floats(-1.0, 1.0) | st.sampled_from([0.0, 0.08, -0.24]), min_size=4, max_size=4))
def test_the_compiled_truth_values_are_numpys_outer_products_bit_for_bit(x):
    """policy.kernel's truth values (the one implementation: the greedy policy's, the
    focused learner's and the compiled trial's) are NumPy's outer products of the
    memberships, centres and clamped shoulders included."""
    x = np.array(x)
    np.testing.assert_array_equal(truth_values(x, CENTRES), _truth_values_numpy(x, CENTRES))


@given(st.floats(-0.1, 0.1) | st.sampled_from([-0.04, -0.01, 0.0, 0.02, 0.05]))
def test_memberships_of_any_partition_are_numpys_bit_for_bit(x):
    """The focused learner's rise sets have five centres: the compiled partition finds the
    triangle as searchsorted does, at every centre and between."""
    rise = np.array([-0.04, -0.01, 0.0, 0.02, 0.05])
    np.testing.assert_array_equal(memberships(x, rise), _memberships_numpy(x, rise))
    np.testing.assert_array_equal(memberships(x, CENTRES[0]), _memberships_numpy(x, CENTRES[0]))


@given(
    st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4),
    st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
)
def test_eq16s_norm_and_eq15_are_numpys_bit_for_bit(err, u):
    """The compiled E (``fal_kernel.error_norm``) is np.linalg.norm of the scaled error, and
    the compiled eq. 15 (``kernel.apply_offsets_into``) is A_p^d + U with k3 kept ≥ 0, as
    Python's max gives it."""
    from pdwctl.learning.fal_kernel import error_norm
    from pdwctl.policy.target import apply_offsets

    e, widths = np.array(err), np.array([0.08, 0.08, 0.24, 0.24])
    assert error_norm(e, widths) == float(np.linalg.norm(e / widths))
    base = np.array([5.0, 0.3, 2.0, 0.1, -0.2, 0.4])
    a = base.copy()
    a[4] += u[0]
    a[1] = max(0.0, a[1] + u[1])
    a[5] += u[2]
    np.testing.assert_array_equal(apply_offsets(base, np.array(u)), a)


@given(st.floats(0.08, 10.0), st.floats(-10.0, -0.08))
def test_shoulders_saturate_outside_the_outer_centres(hi, lo):
    np.testing.assert_array_equal(memberships(hi, CENTRES[0]), [0, 0, 1])
    np.testing.assert_array_equal(memberships(lo, CENTRES[0]), [1, 0, 0])


def test_each_rule_is_alone_at_its_centre():
    for rule in range(N_RULES):
        alpha = truth_values(rule_centre(rule, CENTRES), CENTRES)
        assert alpha[rule] == 1.0 and np.count_nonzero(alpha) == 1
    # the rule order of docs/protocol.md: index = Σ m_i 3^(3−i), m_i = 0 low, 1 zero, 2 high
    np.testing.assert_allclose(
        rule_centre(1 * 27 + 2 * 9 + 0 * 3 + 1, CENTRES), [0, 0.08, -0.24, 0]
    )


def test_gamma_one_is_fuzzy_q_learning_by_hand():
    """Two rules, one output with actions (−1, +1); β = 0.5, γ = 0.9, λ = 0.5, Γ = 1."""
    fal = FAL(
        [np.array([-1.0, 1.0])], beta=0.5, gamma=0.9, lam=0.5, big_gamma=1.0, epsilon=0.0, n_rules=2
    )
    lr = fal.learners[0]
    lr.w_[...] = [[0.0, 1.0], [2.0, 0.0]]
    fal.reset()
    a1 = np.array([0.25, 0.75])
    u = fal.act(a1)  # greedy: rule 0 → +1, rule 1 → −1
    assert u[0] == pytest.approx(0.25 * 1 - 0.75 * 1)
    np.testing.assert_allclose(lr.trace_, [[0, 0.25], [0.75, 0]])
    # Q(s, U) = 0.25·1 + 0.75·2 = 1.75; next state α' = (1, 0): V*(s') = 1
    a2 = np.array([1.0, 0.0])
    e = fal.update(0.5, a2)
    assert e[0] == pytest.approx(0.5 + 0.9 * 1.0 - 1.75)  # r + γ V*(s') − Q(s, U)
    np.testing.assert_allclose(
        lr.w_, [[0.0, 1.0 + 0.5 * -0.35 * 0.25], [2.0 + 0.5 * -0.35 * 0.75, 0.0]]
    )
    # the traces decay by γλ before the next choice adds α'
    fal.act(a2)
    np.testing.assert_allclose(lr.trace_, [[0, 0.25 * 0.45 + 1.0], [0.75 * 0.45, 0]])


def test_advantage_learning_scales_the_gap_to_the_best():
    """Γ > 1: e = Γ[r + γV*(s')] − (Γ − 1)V*(s) − V(s, U) (Baird's advantage learning)."""
    fal = FAL(
        [np.array([-1.0, 1.0])], beta=0.5, gamma=0.9, lam=0.0, big_gamma=3.0, epsilon=0.0, n_rules=1
    )
    lr = fal.learners[0]
    lr.w_[...] = [[0.0, 1.0]]
    fal.reset()
    fal.act(np.array([1.0]))
    lr.chosen_[0] = 0  # as if exploration picked the worse action
    e = fal.update(0.2, np.array([1.0]))
    assert e[0] == pytest.approx(3 * (0.2 + 0.9 * 1.0) - 2 * 1.0 - 0.0)


def test_eq17_on_a_stub_walker_with_known_errors():
    lr = OutputLearner(np.array([-1.0, 0.0, 1.0]), n_rules=2)
    known = {(0, 0): 1.0, (0, 1): 3.0, (0, 2): 0.0, (1, 0): 0.0, (1, 1): 0.0, (1, 2): 0.0}
    init_advantages(lambda rule, k, j: known[(rule, j)], [lr])
    np.testing.assert_allclose(lr.w_[0], [-0.25, -0.75, 0.0])  # w_ij = −e_ij / Σ_k e_ik
    np.testing.assert_array_equal(lr.w_[1], [0, 0, 0])  # a zero sum is guarded
    assert np.argmax(lr.w_[0]) == 2  # the action with the smallest error is preferred
