"""Eq. 6: the plastic impacts, heel strike (the swing foot becomes the stance foot) and
knee strike (the swing knee locks), as momentum balances over the impulse (docs/model.md)."""

from __future__ import annotations

import numpy as np

from . import compiled
from .dynamics import _kkt_matrix, _solve, stance_rows, tangential_normal
from .model import KNEE_LOCKED, N_Q, P_GAMMA, full_state, mass_matrix


@compiled
def heel_strike_impact(
    y: np.ndarray, par: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Eq. 6 at heel strike, in the pre-impact labels.

    The new constraints: the swing foot arc rolls on the ground, the bisector, and both knees
    held locked; the old stance foot is released. Returns q⁺, q̇⁺ and the ground's impulse on
    the new stance foot (tangential, normal).
    """
    q, qd = full_state(y, par)
    k = np.zeros((N_Q + 4, N_Q + 4))
    mm = mass_matrix(q, par)
    k[:N_Q, :N_Q] = mm
    a = np.zeros((4, N_Q))
    stance_rows(q, par, a, 0, 3)
    a[2, 2] = -0.5
    a[2, 3] = -0.5
    a[2, 5] = 1.0
    a[3, 3] = -1.0
    a[3, 4] = 1.0
    for i in range(4):
        for j in range(N_Q):
            k[N_Q + i, j] = a[i, j]
            k[j, N_Q + i] = a[i, j]
    b = np.zeros(N_Q + 4)
    b[:N_Q] = mm @ qd
    sol = _solve(k, b)
    pt, pn = tangential_normal(-sol[N_Q], -sol[N_Q + 1], par[P_GAMMA])
    return q, sol[:N_Q], pt, pn


@compiled
def knee_strike_impact(y: np.ndarray, par: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Eq. 6 at knee strike: the stance constraints stay, θ4 = θ3 is added.

    Returns the post-impact reduced state and the ground's impulse on the stance foot
    (tangential, normal).
    """
    q, qd = full_state(y, par)
    kkt = _kkt_matrix(q, par, KNEE_LOCKED)
    b = np.zeros(N_Q + 4)
    b[:N_Q] = mass_matrix(q, par) @ qd
    sol = _solve(kkt, b)
    out = y.copy()
    out[3] = sol[2]
    out[4] = sol[3]
    out[5] = sol[4]
    pt, pn = tangential_normal(-sol[N_Q], -sol[N_Q + 1], par[P_GAMMA])
    return out, pt, pn
