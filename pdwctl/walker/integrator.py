"""A compiled Dormand–Prince 8(5,3) integrator with dense output and event location.

The coefficients and the step-size control are those of scipy's ``DOP853`` (Hairer, Nørsett,
Wanner), so ``scipy.integrate.solve_ivp(method="DOP853")`` is the readable reference this is
tested against. Events are sign changes of *guard* functions (safe while positive): after
every accepted step the guards are evaluated; a guard that turned negative is located on the
step's 7th-order dense output by the Illinois method, to ``T_TOL`` in time.
"""

from __future__ import annotations

import numpy as np

from . import compiled
from . import dynamics as dyn
from . import model as m
from .vendor import dop853 as _c

A = np.ascontiguousarray(_c.A, dtype=np.float64)
B = np.ascontiguousarray(_c.B, dtype=np.float64)
B_ROW = B.reshape(1, -1)  # B as a one-row tableau, for _stage_sum
C = np.ascontiguousarray(_c.C, dtype=np.float64)
E3 = np.ascontiguousarray(_c.E3, dtype=np.float64)
E5 = np.ascontiguousarray(_c.E5, dtype=np.float64)
D = np.ascontiguousarray(_c.D, dtype=np.float64)
N_STAGES = 12
N_EXT = 16
N_INTERP = 7
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
T_TOL = 1e-13  # s, event location

# --- guards: safe while positive; an event when one turns negative --------------------------
G_MID = 0  # θ1 − θ3: mid-stance M when the swing leg passes the stance leg
G_KNEE = 1  # −φ4: the swing knee reaching straight (F, or a failure before M)
G_CAP = 2  # λ4 of the knee cap: it would pull, so it releases
G_SCUFF = 3  # swing foot clearance over this phase's ground
G_HEEL = 4  # swing foot clearance over the next foothold (heel strike C)
G_LIFT = 5  # normal ground force N
G_SLIP = 6  # μN − |F_t|
G_BACK = 7  # −θ̇1: falling backward
G_FALL = 8  # hip height above the stance ground − minimum
G_BEHIND = 9  # θ3 − θ1: the swing leg falling back behind the stance leg after M
G_ARC = 10  # α − |θ1 + γ|: the stance foot rolling off its arc
N_GUARDS = 11

# integrate_phase status
ST_EVENT = 0
ST_TIME = 1
ST_FAIL = 2


@compiled
def guards(y: np.ndarray, par: np.ndarray, knee: int, out: np.ndarray) -> None:
    """Every guard's value at state y (see the G_* table)."""
    guards_into(y, par, knee, out, np.empty(dyn.WK))


@compiled
def guards_into(
    y: np.ndarray,
    par: np.ndarray,
    knee: int,
    out: np.ndarray,
    wk: np.ndarray,
    fresh: bool = False,
) -> None:
    """``guards`` with a caller's scratch array; ``fresh``: wk already holds λ at y (the
    integrator's last RHS call was at y with ``want_lambda``), so it is not solved again."""
    hx, hy = m.hip_position(y, par)
    out[G_MID] = y[0] - y[1]
    out[G_KNEE] = y[1] - y[2]
    if not fresh:
        dyn.dynamics_into(y, par, knee, wk, True)
    fx, fy, lam4 = dyn.contact_forces(wk)
    out[G_CAP] = lam4
    out[G_SCUFF] = m.swing_clearance_at(hx, hy, y[1], y[2], par, par[m.P_HSW])
    out[G_HEEL] = m.swing_clearance_at(hx, hy, y[1], y[2], par, par[m.P_HNEXT])
    ft, fn = dyn.tangential_normal(fx, fy, par[m.P_GAMMA])
    out[G_LIFT] = fn
    out[G_SLIP] = par[m.P_MU] * fn - abs(ft)
    out[G_BACK] = -y[3]
    gam = par[m.P_GAMMA]
    hip_n = hx * par[m.P_SG] + hy * par[m.P_CG]
    out[G_FALL] = m.clearance(hip_n, par[m.P_HK], par) - par[m.P_HIPMIN]
    out[G_BEHIND] = y[1] - y[0]
    out[G_ARC] = par[m.P_ALPHA] - abs(y[0] + gam)


@compiled
def guard_value(i: int, y: np.ndarray, par: np.ndarray, knee: int, gbuf: np.ndarray) -> float:
    """One guard's value; the event guards M, F and C need no dynamics solve."""
    if i == G_MID:
        return y[0] - y[1]
    if i == G_KNEE:
        return y[1] - y[2]
    if i == G_BACK:
        return -y[3]
    if i == G_BEHIND:
        return y[1] - y[0]
    if i == G_ARC:
        return par[m.P_ALPHA] - abs(y[0] + par[m.P_GAMMA])
    if i in (G_SCUFF, G_HEEL):
        hx, hy = m.hip_position(y, par)
        h = par[m.P_HSW] if i == G_SCUFF else par[m.P_HNEXT]
        return m.swing_clearance_at(hx, hy, y[1], y[2], par, h)
    guards(y, par, knee, gbuf)
    return gbuf[i]


@compiled
def _stage_sum(
    k: np.ndarray, a: np.ndarray, row: int, s: int, y: np.ndarray, h: float, out: np.ndarray
) -> None:
    """out = y + h Σ_{j<s} a[row, j] k[j] (the tableau's row by index, not by a view)."""
    for i in range(y.shape[0]):
        out[i] = y[i]
    for j in range(s):
        c = a[row, j] * h
        if c != 0.0:
            for i in range(y.shape[0]):
                out[i] += c * k[j, i]


@compiled
def _dense_coeffs(
    h: float,
    y_old: np.ndarray,
    y_new: np.ndarray,
    k: np.ndarray,
    par: np.ndarray,
    knee: int,
    wk: np.ndarray,
    ys: np.ndarray,
    fc: np.ndarray,
) -> None:
    """The 7 polynomial coefficient rows of DOP853's dense output (3 extra stages) into
    ``fc``; ``ys`` is scratch for the stages."""
    n = y_old.shape[0]
    for s in range(N_STAGES + 1, N_EXT):
        _stage_sum(k, A, s, s, y_old, h, ys)
        dyn.rhs_into_row(ys, par, knee, k, s, wk)
    for i in range(n):
        dy = y_new[i] - y_old[i]
        fc[0, i] = dy
        fc[1, i] = h * k[0, i] - dy
        fc[2, i] = 2.0 * dy - h * (k[N_STAGES, i] + k[0, i])
    for r in range(4):
        for i in range(n):
            fc[3 + r, i] = 0.0
        for j in range(N_EXT):
            c = D[r, j] * h
            if c != 0.0:
                for i in range(n):
                    fc[3 + r, i] += c * k[j, i]


@compiled
def _dense_eval(x: float, y_old: np.ndarray, fc: np.ndarray) -> np.ndarray:
    """The interpolant at fraction x of the step (scipy's Dop853DenseOutput)."""
    out = np.empty((1, y_old.shape[0]))
    _dense_row(x, y_old, fc, out, 0)
    return out[0]


@compiled
def _dense_row(x: float, y_old: np.ndarray, fc: np.ndarray, out: np.ndarray, row: int) -> None:
    """``_dense_eval`` written into ``out[row]``: the recorder's call, once per sample, with no
    array made (Horner in x and 1 − x, the same arithmetic in the same order)."""
    n = y_old.shape[0]
    for i in range(n):
        acc = 0.0
        for idx in range(N_INTERP):
            acc += fc[N_INTERP - 1 - idx, i]
            if idx % 2 == 0:
                acc *= x
            else:
                acc *= 1.0 - x
        out[row, i] = acc + y_old[i]


@compiled
def _locate(
    gi: int,
    t_old: float,
    h: float,
    y_old: np.ndarray,
    fc: np.ndarray,
    g_lo: float,
    g_hi: float,
    par: np.ndarray,
    knee: int,
    gbuf: np.ndarray,
) -> float:
    """Time at which guard gi crosses zero inside the step (Illinois false position)."""
    a, b = 0.0, 1.0
    fa, fb = g_lo, g_hi
    side = 0
    tol = T_TOL / h
    yx = np.empty((1, y_old.shape[0]))  # the interpolant at x, one buffer for all iterations
    for _ in range(100):
        if fa == 0.0:
            b = a
            break
        x = (a * fb - b * fa) / (fb - fa)
        if not (a < x < b):
            x = 0.5 * (a + b)
        _dense_row(x, y_old, fc, yx, 0)
        fx = guard_value(gi, yx[0], par, knee, gbuf)
        if fx < 0.0:
            b, fb = x, fx
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = x, fx
            if side == 1:
                fb *= 0.5
            side = 1
        if b - a < tol:
            break
    # the first point on the unsafe side: the event has happened there
    return t_old + b * h


@compiled
def _record(
    t: float,
    y: np.ndarray,
    phase: int,
    rec_t: np.ndarray,
    rec_y: np.ndarray,
    rec_p: np.ndarray,
    nrec: int,
) -> int:
    if nrec < rec_t.shape[0]:
        rec_t[nrec] = t
        rec_y[nrec, :] = y
        rec_p[nrec] = phase
        return nrec + 1
    return nrec


@compiled
def integrate_phase(
    y0: np.ndarray,
    t0: float,
    t_max: float,
    par: np.ndarray,
    phase: int,
    knee: int,
    active: np.ndarray,
    rtol: float,
    atol: float,
    max_step: float,
    h0: float,
    rec_dt: float,
    rec_t: np.ndarray,
    rec_y: np.ndarray,
    rec_p: np.ndarray,
    nrec: int,
) -> tuple[int, float, np.ndarray, int, int, float]:
    """Integrate one phase until an active guard turns negative or t_max.

    Returns (status, t, y, guard, nrec, h): the state at the event (on the guard's unsafe
    side by at most T_TOL in time), which guard fired, the samples recorded on the global
    grid of ``rec_dt`` (0: none) and the last step size, for the next phase to start with.
    """
    n = y0.shape[0]
    k = np.zeros((N_EXT, n))
    ys = np.empty(n)
    wk = np.empty(dyn.WK)
    f = np.empty(n)
    dyn.rhs_into(y0, par, knee, f, wk)
    g_old = np.empty(N_GUARDS)
    g_new = np.empty(N_GUARDS)
    gbuf = np.empty(N_GUARDS)
    guards(y0, par, knee, g_old)
    for i in range(N_GUARDS):
        # a guard that starts on its boundary is safe until it moves to the unsafe side
        if active[i] and abs(g_old[i]) < 1e-12:
            g_old[i] = 0.0
    t = t0
    y = y0.copy()
    y_new = np.empty(n)  # the two state buffers swap on each accepted step
    fc = np.zeros((N_INTERP, n))  # the dense output's coefficients, filled when needed
    h_abs = min(max(h0, 1e-8), max_step)
    next_rec = (np.floor(t0 / rec_dt) + 1.0) * rec_dt if rec_dt > 0.0 else np.inf
    rejected = False
    exponent = -1.0 / 8.0
    while True:
        if t >= t_max:
            return ST_TIME, t, y, -1, nrec, h_abs
        h = min(h_abs, t_max - t)
        if h < 1e-14:
            return ST_TIME, t, y, -1, nrec, h_abs
        # --- one DOP853 step
        for i in range(n):
            k[0, i] = f[i]
        for s in range(1, N_STAGES):
            _stage_sum(k, A, s, s, y, h, ys)
            dyn.rhs_into_row(ys, par, knee, k, s, wk)
        _stage_sum(k, B_ROW, 0, N_STAGES, y, h, y_new)
        dyn.rhs_into_row(y_new, par, knee, k, N_STAGES, wk, True)  # λ too: the guards reuse it
        e5 = 0.0
        e3 = 0.0
        for i in range(n):
            sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
            a5 = 0.0
            a3 = 0.0
            for j in range(N_STAGES + 1):
                a5 += E5[j] * k[j, i]
                a3 += E3[j] * k[j, i]
            e5 += (a5 / sc) ** 2
            e3 += (a3 / sc) ** 2
        err = 0.0 if e5 == 0.0 and e3 == 0.0 else h * e5 / np.sqrt((e5 + 0.01 * e3) * n)
        if not np.isfinite(err):
            h_abs *= MIN_FACTOR
            rejected = True
            if h_abs < 1e-12:
                return ST_FAIL, t, y, -1, nrec, h_abs
            continue
        if err >= 1.0:
            h_abs *= max(MIN_FACTOR, SAFETY * err**exponent)
            rejected = True
            if h_abs < 1e-12:
                return ST_FAIL, t, y, -1, nrec, h_abs
            continue
        # --- accepted
        factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err**exponent)
        if rejected:
            factor = min(1.0, factor)
        rejected = False
        t_new = t + h
        guards_into(y_new, par, knee, g_new, wk, True)
        hit = -1
        t_hit = t_new
        have_dense = False
        for i in range(N_GUARDS):
            if active[i] and g_old[i] >= 0.0 and g_new[i] < 0.0:
                if not have_dense:
                    _dense_coeffs(h, y, y_new, k, par, knee, wk, ys, fc)
                    have_dense = True
                ti = _locate(i, t, h, y, fc, g_old[i], g_new[i], par, knee, gbuf)
                if ti < t_hit or hit < 0:
                    hit = i
                    t_hit = ti
        t_end = t_hit if hit >= 0 else t_new
        if rec_dt > 0.0 and next_rec <= t_end:
            if not have_dense:
                _dense_coeffs(h, y, y_new, k, par, knee, wk, ys, fc)
                have_dense = True
            while next_rec <= t_end:
                if nrec < rec_t.shape[0]:
                    _dense_row((next_rec - t) / h, y, fc, rec_y, nrec)
                    rec_t[nrec] = next_rec
                    rec_p[nrec] = phase
                    nrec += 1
                next_rec += rec_dt
        if hit >= 0:
            return ST_EVENT, t_hit, _dense_eval((t_hit - t) / h, y, fc), hit, nrec, h_abs
        t = t_new
        y, y_new = y_new, y
        for i in range(n):
            f[i] = k[N_STAGES, i]
        for i in range(N_GUARDS):
            g_old[i] = g_new[i]
        h_abs = min(h_abs * factor, max_step)
