"""The fuzzy policy's arithmetic, compiled once: memberships, the rules' truth values, the
greedy U = Σ α p* and eq. 15's A = A_p^d + U.

These are the only implementations in the package. The Python policy (``greedy.greedy_fis``,
the focused learner's values) calls them from Python; the learners' compiled trials
(``learning.fal_kernel``) call them inside their kernels. A truth value is the product of the
four degrees in the rule order of ``fis`` (((μ0 μ1) μ2) μ3), and every dot product is
``np.dot`` over whole contiguous vectors (BLAS ``ddot``, the sum NumPy's ``@`` takes), so
the two paths agree bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..walker import compiled

N_INPUTS = 4
N_MF = 3
N_RULES = N_MF**N_INPUTS


@compiled
def memberships_into(x: float, c: np.ndarray, mu: np.ndarray) -> None:
    """The degrees of one input in a strong triangular partition with the increasing centres
    c (Table II's three, low, zero, high, or the focused learner's rise sets), clamped to
    the outer centres, into mu (c.size,): at most two are non-zero, and they sum to 1."""
    n = c.size
    v = min(max(x, c[0]), c[n - 1])
    j = 0
    while j < n - 2 and c[j + 1] <= v:  # the last centre at or below v, at most n − 2
        j += 1
    t = (v - c[j]) / (c[j + 1] - c[j])
    mu[:] = 0.0
    mu[j] = 1.0 - t
    mu[j + 1] = t


@compiled
def truth_values_into(err: np.ndarray, centres: np.ndarray, block: int, alpha: np.ndarray) -> None:
    """The 81 truth values of the state error err (4,) into rule base ``block`` of alpha,
    0 in every other base."""
    alpha[:] = 0.0
    mu = np.empty((N_INPUTS, N_MF))
    for i in range(N_INPUTS):
        memberships_into(err[i], centres[i], mu[i])
    base = block * N_RULES
    for a in range(N_MF):
        for b in range(N_MF):
            ab = mu[0, a] * mu[1, b]
            for c in range(N_MF):
                abc = ab * mu[2, c]
                for d in range(N_MF):
                    alpha[base + ((a * N_MF + b) * N_MF + c) * N_MF + d] = abc * mu[3, d]


@compiled
def truth_values(err: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """α (81,): the truth value of every rule for the state error err (4,)."""
    alpha = np.empty(N_RULES)
    truth_values_into(err, centres, 0, alpha)
    return alpha


@compiled
def greedy_u(
    best: tuple[np.ndarray, np.ndarray, np.ndarray], alpha: np.ndarray, block: int, u: np.ndarray
) -> None:
    """U = Σ α p* over the acting block's rows, one per output (φ̄3, k3, φ̄4 offsets), into
    u (3,): ``best`` is each output's best local action per rule."""
    lo, hi = block * N_RULES, (block + 1) * N_RULES
    for k in range(3):
        u[k] = np.dot(alpha[lo:hi], best[k][lo:hi])


@compiled
def apply_offsets_into(base: np.ndarray, u: np.ndarray, a: np.ndarray) -> None:
    """Eq. 15, A = A_p^d + U into a (6,): U = (φ̄3 offset, k3 offset, φ̄4 offset) on the
    base action [k1, k3, k4, φ̄1, φ̄3, φ̄4], the stiffness kept ≥ 0."""
    a[:] = base
    a[4] += u[0]
    k = a[1] + u[1]
    a[1] = k if k > 0.0 else 0.0  # max(0.0, k) as Python's max gives it (0.0 on a tie)
    a[5] += u[2]
