"""The walker's equations: kinematics, eq. 5 constrained dynamics, eq. 6 plastic impacts.

Everything here is a pure function of a reduced state ``y`` and a flat parameter vector
``par`` (layout below), compiled with numba. docs/model.md fixes the conventions:

* q = [x_h, y_h, θ1, θ3, θ4, θ5]; every angle is the direction of a link's "upward" vector,
  counter-clockwise from +y, so a link at angle θ points up along u(θ) = (−sin θ, cos θ).
* The integrated state is y = [θ1, θ3, θ4, θ̇1, θ̇3, θ̇4, E_damp]: the independent angles
  and rates, plus the energy the dampers have dissipated. The dependent coordinates x_h, y_h
  (rolling stance foot) and θ5 (bisecting trunk) are rebuilt exactly from the constraints, so
  the position and velocity constraints hold to rounding; the accelerations and multipliers
  come from solving eq. 5 in all six coordinates.

Every body's centre of mass is p_b = H + Σ_j A[b, j] u(θ_j) for j over (θ1, θ3, θ4, θ5), which
makes the mass matrix, Coriolis and gravity terms functions of three small tables:
S_j = Σ_b m_b A[b, j], P_ij = Σ_b m_b A[b, i] A[b, j] and the rotational inertia I_j of the
links whose angle is θ_j (see ``params.body_table``).
"""

from __future__ import annotations

import numpy as np

from . import compiled

# --- parameter vector layout ---------------------------------------------------------------
P_MTOT = 0  # total mass, kg
P_G = 1  # gravity, m/s²
P_GAMMA = 2  # slope, rad (downhill towards +x)
P_R = 3  # foot arc radius, m
P_D = 4  # hip → foot-arc centre along the straight leg, m
P_LTH = 5  # thigh length, m
P_LSH = 6  # shin length, m
P_ALPHA = 7  # foot arc half-angle, rad
P_MU = 8  # friction coefficient
P_S = 9  # S_j, 4 entries
P_I = 13  # I_j, 4 entries
P_P = 17  # P_ij, 16 entries, row-major
P_B1 = 33  # damper, stance hip, N·m·s/rad
P_B3 = 34  # damper, swing hip
P_B4 = 35  # damper, swing knee
P_HIPMIN = 36  # fall when the hip is lower than this above the stance ground, m
# per phase: actuator settings in force
P_K1 = 40
P_K3 = 41
P_K4 = 42
P_PHI1 = 43
P_PHI3 = 44
P_PHI4 = 45
# per step: the stance foot-arc centre and θ1 at that step's heel strike
P_CX = 46
P_CY = 47
P_TH1P = 48
# ground heights: under the swing foot in this phase, the stance foothold, the next foothold
P_HSW = 49
P_HK = 50
P_HNEXT = 51
P_CG = 52  # cos γ
P_SG = 53  # sin γ
N_PAR = 56

# --- knee modes ----------------------------------------------------------------------------
KNEE_FREE = 0  # swing knee free (3 DOF)
KNEE_LOCKED = 1  # swing knee held straight by the lock or the cap (2 DOF)

N_Q = 6
N_Y = 7


@compiled
def full_state(y: np.ndarray, par: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rebuild q and q̇ from the reduced state: rolling contact (eqs. 2–3) and bisector (eq. 4)."""
    q = np.empty((1, N_Q))
    qd = np.empty((1, N_Q))
    full_state_row(y, par, np.cos(y[0]), np.sin(y[0]), q, qd, 0)
    return q[0], qd[0]


@compiled
def full_state_row(
    y: np.ndarray,
    par: np.ndarray,
    c1: float,
    s1: float,
    q: np.ndarray,
    qd: np.ndarray,
    row: int,
) -> None:
    """``full_state`` into row ``row`` of q and qd, given c1, s1 = cos θ1, sin θ1."""
    th1, th3, th4 = y[0], y[1], y[2]
    w1, w3, w4 = y[3], y[4], y[5]
    r, d = par[P_R], par[P_D]
    roll = r * (th1 - par[P_TH1P])
    cg, sg = par[P_CG], par[P_SG]  # cos γ, sin γ
    # arc centre C = C⁺ − r(θ1 − θ1⁺) t with t = (cos γ, −sin γ); hip H = C + d u(θ1)
    q[row, 0] = par[P_CX] - roll * cg - d * s1
    q[row, 1] = par[P_CY] + roll * sg + d * c1
    q[row, 2] = th1
    q[row, 3] = th3
    q[row, 4] = th4
    q[row, 5] = 0.5 * (th1 + th3)
    qd[row, 0] = -(r * cg + d * c1) * w1
    qd[row, 1] = (r * sg - d * s1) * w1
    qd[row, 2] = w1
    qd[row, 3] = w3
    qd[row, 4] = w4
    qd[row, 5] = 0.5 * (w1 + w3)


@compiled
def mass_matrix(q: np.ndarray, par: np.ndarray) -> np.ndarray:
    """M(q) of eq. 1 in the six coordinates."""
    m = np.zeros((N_Q, N_Q))
    m[0, 0] = par[P_MTOT]
    m[1, 1] = par[P_MTOT]
    for j in range(4):
        th = q[2 + j]
        s = par[P_S + j]
        m[0, 2 + j] = -s * np.cos(th)
        m[2 + j, 0] = m[0, 2 + j]
        m[1, 2 + j] = -s * np.sin(th)
        m[2 + j, 1] = m[1, 2 + j]
        for i in range(4):
            m[2 + i, 2 + j] = par[P_P + 4 * i + j] * np.cos(q[2 + i] - th)
        m[2 + j, 2 + j] += par[P_I + j]
    return m


@compiled
def joint_angles(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ1 = θ5 − θ1 (stance hip), φ3 = θ5 − θ3 (swing hip), φ4 = θ4 − θ3 (swing knee)."""
    phi = np.empty(3)
    phid = np.empty(3)
    phi[0] = q[5] - q[2]
    phi[1] = q[5] - q[3]
    phi[2] = q[4] - q[3]
    phid[0] = qd[5] - qd[2]
    phid[1] = qd[5] - qd[3]
    phid[2] = qd[4] - qd[3]
    return phi, phid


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


@compiled
def unit(th: float) -> tuple[float, float]:
    """u(θ) = (−sin θ, cos θ), the upward direction of a link at angle θ."""
    return -np.sin(th), np.cos(th)


@compiled
def swing_arc_centre(q: np.ndarray, par: np.ndarray) -> tuple[float, float]:
    """Centre of the swing foot's arc, rigid to the shin: knee − (l_shin − r) u(θ4)."""
    ux, uy = unit(q[3])
    kx = q[0] - par[P_LTH] * ux
    ky = q[1] - par[P_LTH] * uy
    vx, vy = unit(q[4])
    e = par[P_LSH] - par[P_R]
    return kx - e * vx, ky - e * vy


@compiled
def arc_lowest_point(
    cx: float, cy: float, leg: float, par: np.ndarray
) -> tuple[float, float, float]:
    """Lowest point (along the ground normal) of a foot arc and its height above the datum plane.

    The arc spans ±α about the leg axis; the lowest point is straight below the centre while
    the normal falls inside the arc, else the arc's nearer end.
    """
    r, gam, alpha = par[P_R], par[P_GAMMA], par[P_ALPHA]
    beta = -(leg + gam)
    if beta > alpha:
        beta = alpha
    elif beta < -alpha:
        beta = -alpha
    ux, uy = unit(leg + beta)
    px = cx - r * ux
    py = cy - r * uy
    return px, py, px * np.sin(gam) + py * np.cos(gam)


@compiled
def clearance(height_above_datum: float, h: float, par: np.ndarray) -> float:
    """Normal distance above the plane of a foothold of height h (y = h − x tan γ)."""
    return height_above_datum - h * np.cos(par[P_GAMMA])


@compiled
def swing_clearance(q: np.ndarray, par: np.ndarray, h: float) -> float:
    """Height of the swing foot arc above the ground of height h."""
    return swing_clearance_at(q[0], q[1], q[3], q[4], par, h)


@compiled
def hip_position(y: np.ndarray, par: np.ndarray) -> tuple[float, float]:
    """(x_h, y_h) from the rolling constraint (eqs. 2–3), without building q."""
    roll = par[P_R] * (y[0] - par[P_TH1P])
    return (
        par[P_CX] - roll * par[P_CG] - par[P_D] * np.sin(y[0]),
        par[P_CY] + roll * par[P_SG] + par[P_D] * np.cos(y[0]),
    )


@compiled
def swing_clearance_at(
    hx: float, hy: float, th3: float, th4: float, par: np.ndarray, h: float
) -> float:
    """``swing_clearance`` from the hip position and the swing thigh and shin angles."""
    e = par[P_LSH] - par[P_R]
    cx = hx + par[P_LTH] * np.sin(th3) + e * np.sin(th4)
    cy = hy - par[P_LTH] * np.cos(th3) - e * np.cos(th4)
    _, _, hn = arc_lowest_point(cx, cy, th4, par)
    return clearance(hn, h, par)


@compiled
def stance_contact(q: np.ndarray, par: np.ndarray) -> tuple[float, float]:
    """The stance foot's contact point, C − r n."""
    ux, uy = unit(q[2])
    cx = q[0] - par[P_D] * ux
    cy = q[1] - par[P_D] * uy
    gam = par[P_GAMMA]
    return cx - par[P_R] * np.sin(gam), cy - par[P_R] * np.cos(gam)


@compiled
def spring_energy(q: np.ndarray, par: np.ndarray) -> float:
    """½ Σ k_i (φ_i − φ̄_i)² of the three active actuators (with the knee locked its spring's
    share is constant, φ4 = 0)."""
    return _spring_energy_row(q.reshape((1, q.size)), 0, par)


@compiled
def _spring_energy_row(q: np.ndarray, row: int, par: np.ndarray) -> float:
    """``spring_energy`` of row ``row`` of q (the expansion's call: no view of the row)."""
    e = 0.5 * par[P_K1] * (q[row, 5] - q[row, 2] - par[P_PHI1]) ** 2
    e += 0.5 * par[P_K3] * (q[row, 5] - q[row, 3] - par[P_PHI3]) ** 2
    e += 0.5 * par[P_K4] * (q[row, 4] - q[row, 3] - par[P_PHI4]) ** 2
    return e


@compiled
def energy(y: np.ndarray, par: np.ndarray) -> tuple[float, float, float]:
    """Kinetic, gravitational and spring energy of a reduced state."""
    q, qd = full_state(y, par)
    kin = 0.5 * qd @ (mass_matrix(q, par) @ qd)
    pot = par[P_G] * par[P_MTOT] * q[1]
    for j in range(4):
        pot += par[P_G] * par[P_S + j] * np.cos(q[2 + j])
    return kin, pot, spring_energy(q, par)


@compiled
def samples_into(
    ys: np.ndarray,
    phases: np.ndarray,
    which: np.ndarray,
    pars: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    force: np.ndarray,
    energy: np.ndarray,
) -> None:
    """The recorded outputs of every sample i, reduced state ys[i] of phase phases[i] under
    the parameters pars[which[i]]: q, q̇ (``full_state``), the ground force (F_x, N)
    (``ground_force``) and the energies (kinetic, gravitational, spring; ``energy``) with
    y[6], the dissipated energy. No array is made, and the energies reuse the cosines and
    sines ``dynamics_into`` leaves in ``wk`` (so they may differ from ``energy`` in the last
    bits). One loop over all samples, not a call per sample: a compiled call with five array
    arguments cost as much as the dynamics (numba counts references to each)."""
    wk = np.empty(WK)
    # the sample's state and its segment's parameters are copied into scratch arrays (the
    # parameters only when the segment changes): a row view costs a reference-counted array
    # per sample, which was a third of the loop
    y = np.empty(ys.shape[1])
    par = np.empty(pars.shape[1])
    seg = -1
    for row in range(ys.shape[0]):
        for i in range(y.size):
            y[i] = ys[row, i]
        if which[row] != seg:
            seg = which[row]
            for i in range(par.size):
                par[i] = pars[seg, i]
        locked = phases[row] == 3 or abs(y[2] - y[1]) < 1e-14
        dynamics_into(y, par, KNEE_LOCKED if locked else KNEE_FREE, wk, True)
        full_state_row(y, par, wk[0], wk[4], q, qd, row)
        force[row, 0] = -wk[WK_LAMBDA]
        force[row, 1] = -wk[WK_LAMBDA + 1]
        # ½ q̇ᵀ M q̇ and the potential, M of ``mass_matrix`` with cos(θi − θj) = ci cj + si sj
        vx, vy = qd[row, 0], qd[row, 1]
        mt, g = par[P_MTOT], par[P_G]
        kin = mt * (vx * vx + vy * vy)
        pot = g * mt * q[row, 1]
        for j in range(4):
            sj = par[P_S + j]
            wj = wk[8 + j]
            kin -= 2.0 * sj * (wk[0 + j] * vx + wk[4 + j] * vy) * wj
            kin += par[P_I + j] * wj * wj
            pot += g * sj * wk[0 + j]
            for i in range(4):
                pij = par[P_P + 4 * i + j]
                if pij != 0.0:
                    kin += pij * (wk[0 + i] * wk[0 + j] + wk[4 + i] * wk[4 + j]) * wk[8 + i] * wj
        energy[row, 0] = 0.5 * kin
        energy[row, 1] = pot
        energy[row, 2] = _spring_energy_row(q, row, par)
        energy[row, 3] = y[6]


@compiled
def com_kinetic_energy(y: np.ndarray, par: np.ndarray) -> float:
    """K = ½ m_total |v_com|², the Q(λ) learner's state variable."""
    q, qd = full_state(y, par)
    vx = par[P_MTOT] * qd[0]
    vy = par[P_MTOT] * qd[1]
    for j in range(4):
        s = par[P_S + j]
        vx += -s * np.cos(q[2 + j]) * qd[2 + j]
        vy += -s * np.sin(q[2 + j]) * qd[2 + j]
    return 0.5 * (vx * vx + vy * vy) / par[P_MTOT]
