"""Eq. 5: the constrained dynamics of the walker in its six coordinates, the actuators'
forces, and the contact forces read off the multipliers (docs/model.md). Every function is
compiled, of a reduced state ``y`` and the parameter vector ``par`` (model.py's layout)."""

from __future__ import annotations

import numpy as np

from . import compiled
from .model import (
    KNEE_FREE,
    KNEE_LOCKED,
    N_Q,
    P_B1,
    P_B3,
    P_B4,
    P_CG,
    P_D,
    P_G,
    P_GAMMA,
    P_I,
    P_K1,
    P_K3,
    P_K4,
    P_MTOT,
    P_P,
    P_PHI1,
    P_PHI3,
    P_PHI4,
    P_R,
    P_S,
    P_SG,
    joint_angles,
    mass_matrix,
)


@compiled
def actuator_torques(q: np.ndarray, qd: np.ndarray, par: np.ndarray) -> np.ndarray:
    """Eq. 7, τ_i = −k_i(φ_i − φ̄_i) − b_i φ̇_i, for the stance hip, swing hip and swing knee."""
    phi, phid = joint_angles(q, qd)
    tau = np.empty(3)
    tau[0] = -par[P_K1] * (phi[0] - par[P_PHI1]) - par[P_B1] * phid[0]
    tau[1] = -par[P_K3] * (phi[1] - par[P_PHI3]) - par[P_B3] * phid[1]
    tau[2] = -par[P_K4] * (phi[2] - par[P_PHI4]) - par[P_B4] * phid[2]
    return tau


@compiled
def generalized_forces(q: np.ndarray, qd: np.ndarray, par: np.ndarray) -> np.ndarray:
    """Q − C(q, q̇)q̇ − g(q): the right-hand side of eq. 1.

    The actuators enter in the Jacobian-transpose form [0, 0, −τ1, −τ3−τ4, τ4, τ1+τ3]
    (docs/model.md): the same motion as the paper's form, with a physical bisecting torque in λ3.
    """
    tau = actuator_torques(q, qd, par)
    f = np.zeros(N_Q)
    f[2] = -tau[0]
    f[3] = -tau[1] - tau[2]
    f[4] = tau[2]
    f[5] = tau[0] + tau[1]
    g = par[P_G]
    f[1] -= par[P_MTOT] * g
    for j in range(4):
        th = q[2 + j]
        s = par[P_S + j]
        w2 = qd[2 + j] * qd[2 + j]
        # velocity-product terms: p̈_b carries Σ_j A_bj u''(θ_j) θ̇_j², u'' = (sin θ, −cos θ)
        f[0] -= s * np.sin(th) * w2
        f[1] += s * np.cos(th) * w2
        for i in range(4):
            f[2 + i] -= par[P_P + 4 * i + j] * np.sin(q[2 + i] - th) * w2
        # gravity: V = g (m y_h + Σ_j S_j cos θ_j)
        f[2 + j] += g * s * np.sin(th)
    return f


@compiled
def stance_rows(q: np.ndarray, par: np.ndarray, a: np.ndarray, row: int, leg: int) -> None:
    """Jacobian rows of a rolling foot-arc contact for the straight leg at angle q[leg].

    They are also the Jacobian of the material contact point, so −(λ1, λ2) is the ground's
    force on the foot at the contact point.
    """
    r, d, gam = par[P_R], par[P_D], par[P_GAMMA]
    th = q[leg]
    a[row, 0] = 1.0
    a[row, leg] = r * np.cos(gam) + d * np.cos(th)
    a[row + 1, 1] = 1.0
    a[row + 1, leg] = -r * np.sin(gam) + d * np.sin(th)


@compiled
def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Gaussian elimination with partial pivoting (small dense systems, no allocation churn)."""
    n = b.shape[0]
    m = a.copy()
    x = b.copy()
    for k in range(n):
        p = k
        big = abs(m[k, k])
        for i in range(k + 1, n):
            v = abs(m[i, k])
            if v > big:
                big = v
                p = i
        if p != k:
            for j in range(n):
                tmp = m[k, j]
                m[k, j] = m[p, j]
                m[p, j] = tmp
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
        piv = m[k, k]
        for i in range(k + 1, n):
            fac = m[i, k] / piv
            if fac != 0.0:
                for j in range(k, n):
                    m[i, j] -= fac * m[k, j]
                x[i] -= fac * x[k]
    for k in range(n - 1, -1, -1):
        s = x[k]
        for j in range(k + 1, n):
            s -= m[k, j] * x[j]
        x[k] = s / m[k, k]
    return x


@compiled
def _kkt_matrix(q: np.ndarray, par: np.ndarray, knee: int) -> np.ndarray:
    """[[M, Aᵀ], [A, 0]] with A = stance rolling (2 rows), bisector, and the knee row.

    In the free-knee mode the knee row is replaced by λ4 = 0 so the system keeps its size.
    """
    k = np.zeros((N_Q + 4, N_Q + 4))
    k[:N_Q, :N_Q] = mass_matrix(q, par)
    a = np.zeros((4, N_Q))
    stance_rows(q, par, a, 0, 2)
    a[2, 2] = -0.5
    a[2, 3] = -0.5
    a[2, 5] = 1.0
    if knee == KNEE_LOCKED:
        a[3, 3] = -1.0
        a[3, 4] = 1.0
        nrow = 4
    else:
        k[N_Q + 3, N_Q + 3] = 1.0
        nrow = 3
    for i in range(nrow):
        for j in range(N_Q):
            k[N_Q + i, j] = a[i, j]
            k[j, N_Q + i] = a[i, j]
    return k


@compiled
def accelerations(
    q: np.ndarray, qd: np.ndarray, par: np.ndarray, knee: int
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 5: solve for q̈ and λ = (λ1, λ2, λ3, λ4); λ4 is the knee lock's (0 when free)."""
    kkt = _kkt_matrix(q, par, knee)
    rhs = np.zeros(N_Q + 4)
    rhs[:N_Q] = generalized_forces(q, qd, par)
    d = par[P_D]
    w1 = qd[2]
    # −Ȧq̇ of the rolling rows; the bisector and knee rows are linear with constant A
    rhs[N_Q] = d * np.sin(q[2]) * w1 * w1
    rhs[N_Q + 1] = -d * np.cos(q[2]) * w1 * w1
    sol = _solve(kkt, rhs)
    return sol[:N_Q], sol[N_Q:]


@compiled
def _t_row(k: int, knee: int, out: np.ndarray, o: int) -> None:
    """Row k of T, the map from the independent rates v to (θ̇1, θ̇3, θ̇4, θ̇5), into out[o:o+3]."""
    out[o] = 0.0
    out[o + 1] = 0.0
    out[o + 2] = 0.0
    if k == 0:
        out[o] = 1.0
    elif k == 1:
        out[o + 1] = 1.0
    elif k == 2:
        if knee == KNEE_FREE:
            out[o + 2] = 1.0
        else:
            out[o + 1] = 1.0
    else:
        out[o] = 0.5
        out[o + 1] = 0.5


# dynamics_into's scratch: q̈ at [WK_QDD : WK_QDD + 6], λ at [WK_LAMBDA : WK_LAMBDA + 4]
WK_QDD = 38
WK_LAMBDA = 44
WK = 48


@compiled
def dynamics(y: np.ndarray, par: np.ndarray, knee: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 5 for q̈ and λ by the null-space method (see ``dynamics_into``)."""
    wk = np.empty(WK)
    dynamics_into(y, par, knee, wk, True)
    return wk[WK_QDD:WK_LAMBDA].copy(), wk[WK_LAMBDA:WK].copy()


@compiled
def dynamics_into(
    y: np.ndarray, par: np.ndarray, knee: int, wk: np.ndarray, want_lambda: bool
) -> None:
    """Eq. 5 by the null-space method: q̈ and λ, equal to ``accelerations`` (a test holds them).

    With the independent rates v = (θ̇1, θ̇3, θ̇4) (θ̇4 = θ̇3 when the knee is locked) every
    constraint-satisfying velocity is q̇ = J v, J = [a e1ᵀ; T] with a = ∂(x_h, y_h)/∂θ1, so
    eq. 5 reduces to (Jᵀ M J) v̇ = Jᵀ (F − M J̇ v). λ then follows from the rows of
    Aᵀλ = F − M q̈ whose A columns are unit vectors: x_h gives λ1, y_h λ2, θ5 λ3, θ4 λ4.
    This is the simulator's hot path, written with scalars into the scratch array ``wk``
    (size WK) by offset rather than through slices (each numba slice is a reference-counted
    view): cos 0–3, sin 4–7, rates 8–11, F on the angles 12–15, hip coupling 16–19, Jᵀ M J
    20–28, Jᵀ b 29–31, rows of T 32–37, q̈ 38–43 and λ 44–47 (when ``want_lambda``).
    """
    mt, g = par[P_MTOT], par[P_G]
    d = par[P_D]
    th5 = 0.5 * (y[0] + y[1])
    wk[0], wk[4] = np.cos(y[0]), np.sin(y[0])
    wk[0 + 1], wk[4 + 1] = np.cos(y[1]), np.sin(y[1])
    if knee == KNEE_LOCKED and y[2] == y[1]:
        wk[0 + 2], wk[4 + 2] = wk[0 + 1], wk[4 + 1]
    else:
        wk[0 + 2], wk[4 + 2] = np.cos(y[2]), np.sin(y[2])
    if par[P_S + 3] != 0.0 or par[P_P + 15] != 0.0 or par[P_I + 3] != 0.0:
        wk[0 + 3], wk[4 + 3] = np.cos(th5), np.sin(th5)
    else:  # nothing hangs on θ5 (no trunk): its terms all vanish
        wk[0 + 3], wk[4 + 3] = 1.0, 0.0
    wk[8], wk[8 + 1], wk[8 + 2] = y[3], y[4], y[5]
    wk[8 + 3] = 0.5 * (y[3] + y[4])
    # actuators (eq. 7) in the Jacobian-transpose form
    tau1 = -par[P_K1] * (th5 - y[0] - par[P_PHI1]) - par[P_B1] * (wk[8 + 3] - wk[8])
    tau3 = -par[P_K3] * (th5 - y[1] - par[P_PHI3]) - par[P_B3] * (wk[8 + 3] - wk[8 + 1])
    tau4 = -par[P_K4] * (y[2] - y[1] - par[P_PHI4]) - par[P_B4] * (wk[8 + 2] - wk[8 + 1])
    wk[12] = -tau1
    wk[12 + 1] = -tau3 - tau4
    wk[12 + 2] = tau4
    wk[12 + 3] = tau1 + tau3
    fx = 0.0
    fy = -mt * g
    ax = -(par[P_R] * par[P_CG] + d * wk[0])
    ay = par[P_R] * par[P_SG] - d * wk[4]
    jx = d * wk[4] * wk[8] * wk[8]  # J̇v, hip rows
    jy = -d * wk[0] * wk[8] * wk[8]
    for j in range(4):
        sj = par[P_S + j]
        w2 = wk[8 + j] * wk[8 + j]
        fx -= sj * wk[4 + j] * w2
        fy += sj * wk[0 + j] * w2
        wk[12 + j] += g * sj * wk[4 + j]
        for i in range(4):
            pij = par[P_P + 4 * i + j]
            if pij != 0.0:
                wk[12 + i] -= pij * (wk[4 + i] * wk[0 + j] - wk[0 + i] * wk[4 + j]) * w2
    # b = F − M J̇v on the angle rows; hv_j = a · (−S_j c_j, −S_j s_j)
    for j in range(4):
        sj = par[P_S + j]
        wk[12 + j] += sj * (wk[0 + j] * jx + wk[4 + j] * jy)
        wk[16 + j] = -sj * (ax * wk[0 + j] + ay * wk[4 + j])
    bx = fx - mt * jx
    by = fy - mt * jy
    nv = 3 if knee == KNEE_FREE else 2
    for k in range(9):
        wk[20 + k] = 0.0
    wk[29] = ax * bx + ay * by
    wk[29 + 1] = 0.0
    wk[29 + 2] = 0.0
    wk[20] = mt * (ax * ax + ay * ay)
    for i in range(4):
        _t_row(i, knee, wk, 32)
        for a_ in range(nv):
            wk[29 + a_] += wk[32 + a_] * wk[12 + i]
            # e1 (Tᵀh)ᵀ + (Tᵀh) e1ᵀ
            wk[20 + a_] += wk[32 + a_] * wk[16 + i]
            wk[20 + 3 * a_] += wk[32 + a_] * wk[16 + i]
        for j in range(4):
            pij = par[P_P + 4 * i + j]
            mij = pij * (wk[0 + i] * wk[0 + j] + wk[4 + i] * wk[4 + j]) if pij != 0.0 else 0.0
            if i == j:
                mij += par[P_I + j]
            if mij == 0.0:
                continue
            _t_row(j, knee, wk, 35)
            for a_ in range(nv):
                if wk[32 + a_] != 0.0:
                    for b_ in range(nv):
                        wk[20 + 3 * a_ + b_] += wk[32 + a_] * mij * wk[35 + b_]
    vd0, vd1, vd2 = _solve_spd(wk, 20, 29, nv)
    wk[WK_QDD] = ax * vd0 + jx
    wk[WK_QDD + 1] = ay * vd0 + jy
    wk[WK_QDD + 2] = vd0
    wk[WK_QDD + 3] = vd1
    wk[WK_QDD + 4] = vd2 if knee == KNEE_FREE else vd1
    wk[WK_QDD + 5] = 0.5 * (vd0 + vd1)
    if not want_lambda:
        return
    # Aᵀλ = F − M q̈, read on the rows x_h, y_h, θ5, θ4
    rx = fx
    ry = fy
    for j in range(4):
        sj = par[P_S + j]
        rx += sj * wk[0 + j] * wk[WK_QDD + 2 + j]
        ry += sj * wk[4 + j] * wk[WK_QDD + 2 + j]
    wk[WK_LAMBDA] = rx - mt * wk[WK_QDD]
    wk[WK_LAMBDA + 1] = ry - mt * wk[WK_QDD + 1]
    for row, out in ((3, 2), (2, 3)):
        acc = wk[12 + row] - par[P_S + row] * (wk[0 + row] * jx + wk[4 + row] * jy)  # back to F
        acc += par[P_S + row] * (wk[0 + row] * wk[WK_QDD] + wk[4 + row] * wk[WK_QDD + 1])
        for j in range(4):
            mij = par[P_P + 4 * row + j] * (wk[0 + row] * wk[0 + j] + wk[4 + row] * wk[4 + j])
            if row == j:
                mij += par[P_I + j]
            acc -= mij * wk[WK_QDD + 2 + j]
        wk[WK_LAMBDA + out] = acc
    if knee == KNEE_FREE:
        wk[WK_LAMBDA + 3] = 0.0


@compiled
def _solve_spd(wk: np.ndarray, m: int, b: int, nv: int) -> tuple[float, float, float]:
    """Solve the SPD 2 × 2 or 3 × 3 system held row-major at wk[m:], right side at wk[b:]."""
    if nv == 2:
        a, c, dd = wk[m], wk[m + 1], wk[m + 4]
        det = a * dd - c * c
        x0 = (dd * wk[b] - c * wk[b + 1]) / det
        x1 = (a * wk[b + 1] - c * wk[b]) / det
        return x0, x1, x1
    # Cholesky of a 3 × 3
    l00 = np.sqrt(wk[m])
    l10 = wk[m + 3] / l00
    l20 = wk[m + 6] / l00
    l11 = np.sqrt(wk[m + 4] - l10 * l10)
    l21 = (wk[m + 7] - l20 * l10) / l11
    l22 = np.sqrt(wk[m + 8] - l20 * l20 - l21 * l21)
    z0 = wk[b] / l00
    z1 = (wk[b + 1] - l10 * z0) / l11
    z2 = (wk[b + 2] - l20 * z0 - l21 * z1) / l22
    x2 = z2 / l22
    x1 = (z1 - l21 * x2) / l11
    x0 = (z0 - l10 * x1 - l20 * x2) / l00
    return x0, x1, x2


@compiled
def rhs(y: np.ndarray, par: np.ndarray, knee: int, out: np.ndarray) -> None:
    """dy/dt for the reduced state (angles, rates, dissipated energy)."""
    rhs_into(y, par, knee, out, np.empty(WK))


@compiled
def rhs_into(
    y: np.ndarray,
    par: np.ndarray,
    knee: int,
    out: np.ndarray,
    wk: np.ndarray,
    want_lambda: bool = False,
) -> None:
    """``rhs`` with a caller's scratch array. With ``want_lambda`` the multipliers stay in
    wk[WK_LAMBDA:WK] for the guards at the same state."""
    rhs_into_row(y, par, knee, out.reshape((1, out.size)), 0, wk, want_lambda)


@compiled
def rhs_into_row(
    y: np.ndarray,
    par: np.ndarray,
    knee: int,
    out: np.ndarray,
    row: int,
    wk: np.ndarray,
    want_lambda: bool = False,
) -> None:
    """``rhs_into`` into row ``row`` of ``out``: the integrator's innermost call, a stage's
    derivative into its row of the stages' array. Element by element, and not through a row
    view (``k[s]``): each numba view is a reference-counted array made and released."""
    dynamics_into(y, par, knee, wk, want_lambda)
    out[row, 0] = y[3]
    out[row, 1] = y[4]
    out[row, 2] = y[5]
    out[row, 3] = wk[WK_QDD + 2]
    out[row, 4] = wk[WK_QDD + 3]
    out[row, 5] = wk[WK_QDD + 4]
    w5 = 0.5 * (y[3] + y[4])
    p1 = w5 - y[3]
    p3 = w5 - y[4]
    p4 = y[5] - y[4]
    out[row, 6] = par[P_B1] * p1 * p1 + par[P_B3] * p3 * p3 + par[P_B4] * p4 * p4


@compiled
def ground_force(y: np.ndarray, par: np.ndarray, knee: int) -> tuple[float, float, float]:
    """(F_x, N) = (−λ1, −λ2), the ground's force on the stance foot, and λ4 (knee lock)."""
    wk = np.empty(WK)
    dynamics_into(y, par, knee, wk, True)
    return contact_forces(wk)


@compiled
def contact_forces(wk: np.ndarray) -> tuple[float, float, float]:
    """(F_x, N, λ4) from a scratch array ``dynamics_into`` filled with ``want_lambda``."""
    return -wk[WK_LAMBDA], -wk[WK_LAMBDA + 1], wk[WK_LAMBDA + 3]


@compiled
def tangential_normal(fx: float, fy: float, gam: float) -> tuple[float, float]:
    """Components of a force along the ground's t = (cos γ, −sin γ) and n = (sin γ, cos γ)."""
    return fx * np.cos(gam) - fy * np.sin(gam), fx * np.sin(gam) + fy * np.cos(gam)
