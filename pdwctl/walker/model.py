"""The walker's model: the parameter vector's layout, kinematics, the mass matrix and the
energies; eq. 5's constrained dynamics are dynamics.py's, eq. 6's plastic impacts impacts.py's.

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
