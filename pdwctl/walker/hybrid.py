"""One walking step as a hybrid system: C → phase 1 → M → phase 2 → F → phase 3 → C.

``walk_step`` is compiled with numba and calls the compiled integrator. The same source also
runs as plain Python on scipy's ``solve_ivp`` (``reference.walk_step_reference``): one
readable path the tests compare the fast one against.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from . import compiled
from . import dynamics as dyn
from . import impacts as im
from . import model as m
from .integrator import (
    G_ARC,
    G_BACK,
    G_BEHIND,
    G_CAP,
    G_FALL,
    G_HEEL,
    G_KNEE,
    G_LIFT,
    G_MID,
    G_SCUFF,
    G_SLIP,
    N_GUARDS,
    ST_EVENT,
    ST_TIME,
    _record,
    integrate_phase,
)

# --- outcome codes ---------------------------------------------------------------------------


class Failure(IntEnum):
    """How a phase or step ended: OK, or the failure it met. The lower-case name is what
    result files and reports say (``/events/failure``, docs/model.md's failure table)."""

    OK = 0
    FALL = 1
    FALLS_BACKWARD = 2
    SCUFF = 3
    TRIP = 4
    LIFTOFF = 5
    SLIP = 6
    OFF_FOOT = 7
    KNEE_EXTENDS_BEFORE_M = 8
    SWING_FALLS_BACK = 9
    BENT_KNEE_TOUCHDOWN = 10
    TOUCHDOWN_BEHIND = 11
    TRAILING_FOOT_STUCK = 12
    STEP_TIME = 13
    IMPACT_PULL = 14
    IMPACT_SLIP = 15
    KNEE_HYPEREXTENSION = 16
    INTEGRATION = 17

    @property
    def label(self) -> str:
        return "" if self is Failure.OK else self.name.lower()


FAILURES = tuple(f.label for f in Failure)  # by code: what a walk's failure code says
# the codes as plain integers, the constants compiled code reads (numba folds them in)
OK = int(Failure.OK)
F_FALL = int(Failure.FALL)
F_BACK = int(Failure.FALLS_BACKWARD)
F_SCUFF = int(Failure.SCUFF)
F_TRIP = int(Failure.TRIP)
F_LIFT = int(Failure.LIFTOFF)
F_SLIP = int(Failure.SLIP)
F_ARC = int(Failure.OFF_FOOT)
F_KNEE_EARLY = int(Failure.KNEE_EXTENDS_BEFORE_M)
F_FALLBACK = int(Failure.SWING_FALLS_BACK)
F_BENT = int(Failure.BENT_KNEE_TOUCHDOWN)
F_BEHIND = int(Failure.TOUCHDOWN_BEHIND)
F_STUCK = int(Failure.TRAILING_FOOT_STUCK)
F_TIME = int(Failure.STEP_TIME)
F_IMPACT_PULL = int(Failure.IMPACT_PULL)
F_IMPACT_SLIP = int(Failure.IMPACT_SLIP)
F_HYPER = int(Failure.KNEE_HYPEREXTENSION)
F_INTEGRATION = int(Failure.INTEGRATION)

# event kinds
EV_M = 0
EV_F = 1
EV_C = 2

# integer options
I_KNEE_LOCKED = 0  # knees locked for good: a compass gait, C → phase 1 → M → phase 3 → C
I_SCUFF_IGNORE = 1  # swing-foot penetration before heel strike is not a failure
I_CAP_FAIL = 2  # a knee pushed into hyper-extension at phase 1 fails the step
# float options
O_RTOL = 0
O_ATOL = 1
O_MAXSTEP = 2
O_RECDT = 3
O_TLIMIT = 4
O_H0 = 5
N_FOPT = 6


@compiled
def _set_actions(par: np.ndarray, a: np.ndarray) -> None:
    """Apply one action [k1, k3, k4, φ̄1, φ̄3, φ̄4]."""
    par[m.P_K1] = a[0]
    par[m.P_K3] = a[1]
    par[m.P_K4] = a[2]
    par[m.P_PHI1] = a[3]
    par[m.P_PHI3] = a[4]
    par[m.P_PHI4] = a[5]


@compiled
def set_phase_heights(par: np.ndarray, phase: int, heights: np.ndarray) -> None:
    """The ground in force during a phase (see ``set_phase_inputs``)."""
    par[m.P_HSW] = heights[phase - 1]
    par[m.P_HK] = heights[1]
    par[m.P_HNEXT] = heights[2]


@compiled
def set_phase_inputs(par: np.ndarray, phase: int, heights: np.ndarray, action: np.ndarray) -> None:
    """What is in force during a phase: the ground under its swing foot, knee and next
    foothold (from ``heights`` = h_{k−1}, h_k, h_{k+1}) and its action."""
    set_phase_heights(par, phase, heights)
    _set_actions(par, action)


@compiled
def set_stance_contact(par: np.ndarray, cx: float, cy: float, theta1: float) -> None:
    """The stance foot's contact: its arc centre and θ1 when it touched down."""
    par[m.P_CX] = cx
    par[m.P_CY] = cy
    par[m.P_TH1P] = theta1


@compiled
def _phase_start_check(
    y: np.ndarray, par: np.ndarray, knee: int, limits: np.ndarray, phase: int
) -> int:
    """Checks at the event that starts a phase: angle thresholds and the contact force."""
    if not (limits[phase - 1, 0] <= y[0] <= limits[phase - 1, 1]):
        return F_FALL
    if not (limits[phase - 1, 2] <= y[1] <= limits[phase - 1, 3]):
        return F_FALL
    fx, fy, _ = dyn.ground_force(y, par, knee)
    ft, fn = dyn.tangential_normal(fx, fy, par[m.P_GAMMA])
    if fn <= 0.0:
        return F_LIFT
    if abs(ft) > par[m.P_MU] * fn:
        return F_SLIP
    return OK


# The failure each guard means when it is not the phase's own end event (M, F, C and the cap's
# release end a phase; met elsewhere they are an integration fault). Index: the guard.
_GUARD_FAILURE = np.full(N_GUARDS, F_INTEGRATION, dtype=np.int64)
for _g, _f in (
    (G_LIFT, F_LIFT),
    (G_SLIP, F_SLIP),
    (G_BACK, F_BACK),
    (G_FALL, F_FALL),
    (G_BEHIND, F_FALLBACK),
    (G_ARC, F_ARC),
    (G_KNEE, F_KNEE_EARLY),
    (G_SCUFF, F_SCUFF),
):
    _GUARD_FAILURE[_g] = _f


@compiled
def _guard_failure(gi: int, phase: int, y: np.ndarray, par: np.ndarray) -> int:
    """The failure a guard means when it is not the phase's own end event; a scuff in phase 2
    with the swing foot already ahead is a bent-knee touchdown."""
    if gi == G_SCUFF and phase == 2 and _swing_ahead(y, par):
        return F_BENT
    return _GUARD_FAILURE[gi]


@compiled
def _swing_ahead(y: np.ndarray, par: np.ndarray) -> bool:
    """Is the swing foot's lowest point ahead of the stance contact, along the ground?"""
    q, _ = m.full_state(y, par)
    cx, cy = m.swing_arc_centre(q, par)
    px, py, _ = m.arc_lowest_point(cx, cy, q[4], par)
    sx, sy = m.stance_contact(q, par)
    gam = par[m.P_GAMMA]
    return (px - sx) * np.cos(gam) - (py - sy) * np.sin(gam) > 0.0


@compiled
def _active(phase: int, knee: int, capped: bool, scuff_ignore: bool) -> np.ndarray:
    act = np.zeros(N_GUARDS, dtype=np.bool_)
    act[G_LIFT] = True
    act[G_SLIP] = True
    act[G_BACK] = True
    act[G_FALL] = True
    act[G_ARC] = True
    if phase == 1:
        act[G_MID] = True
    else:
        act[G_BEHIND] = True
    if phase == 3:
        act[G_HEEL] = True
    elif not scuff_ignore:
        act[G_SCUFF] = True
    if knee == m.KNEE_FREE:
        act[G_KNEE] = True
    elif capped:
        act[G_CAP] = True
    return act


# The compiled kernels (integrator.integrate_phase, _run_phase, run_segment, walk_step) share
# one calling convention: state, parameters, options, then the caller's output buffers
# (rec_t, rec_y, rec_p, nrec; ev_t, ev_kind, ev_y, nev) as flat arrays numba can take. Their
# parameter lists repeat by that convention; the logic in each is its own.
@compiled
def _run_phase(
    y: np.ndarray,
    t: float,
    t_max: float,
    par: np.ndarray,
    phase: int,
    knee: int,
    capped: bool,
    iopt: np.ndarray,
    fopt: np.ndarray,
    rec_t: np.ndarray,
    rec_y: np.ndarray,
    rec_p: np.ndarray,
    nrec: int,
    h: float,
) -> tuple[int, float, np.ndarray, int, int, float, int]:
    """Integrate a phase to its end event, releasing the knee cap on the way if it lets go.

    Returns (outcome, t, y, knee mode, nrec, h, guard) with outcome OK when the phase's own
    end event fired (which one is ``guard``), else a failure code.
    """
    scuff_ignore = iopt[I_SCUFF_IGNORE] == 1
    while True:
        act = _active(phase, knee, capped, scuff_ignore)
        st, t, y, gi, nrec, h = integrate_phase(
            y,
            t,
            t_max,
            par,
            phase,
            knee,
            act,
            fopt[O_RTOL],
            fopt[O_ATOL],
            fopt[O_MAXSTEP],
            h,
            fopt[O_RECDT],
            rec_t,
            rec_y,
            rec_p,
            nrec,
        )
        if st == ST_TIME:
            return F_TIME, t, y, knee, nrec, h, gi
        if st != ST_EVENT:
            return F_INTEGRATION, t, y, knee, nrec, h, gi
        if gi == G_CAP:
            # the cap would have to pull: the knee is free from here on
            knee = m.KNEE_FREE
            capped = False
            continue
        end = (phase == 1 and gi == G_MID) or (phase == 2 and gi == G_KNEE)
        end = end or (phase == 3 and gi == G_HEEL)
        if end:
            return OK, t, y, knee, nrec, h, gi
        return _guard_failure(gi, phase, y, par), t, y, knee, nrec, h, gi


@compiled
def run_segment(
    phase: int,
    y0: np.ndarray,
    t0: float,
    t_max: float,
    par: np.ndarray,
    action: np.ndarray,
    heights: np.ndarray,
    limits: np.ndarray,
    iopt: np.ndarray,
    fopt: np.ndarray,
    knee: int,
    rec_t: np.ndarray,
    rec_y: np.ndarray,
    rec_p: np.ndarray,
    nrec: int,
    h: float,
    ev_t: np.ndarray,
    ev_kind: np.ndarray,
    ev_y: np.ndarray,
    nev: int,
) -> tuple[int, float, np.ndarray, int, int, float, int]:
    """Apply ``action`` at the event that starts ``phase``, integrate to its end event, apply it.

    Phase 1 starts just after heel strike (it decides whether the knee cap holds the new swing
    knee), phase 2 at M with the knee mode phase 1 ended in, phase 3 at F (or at M for a
    walker whose knees are locked for good). The end events: M; F with its knee-strike
    impact; C with its heel-strike impact and the label swap (``par``'s stance contact then
    belongs to the new stance foot). ``heights`` are (h_{k−1}, h_k, h_{k+1}).

    Returns (outcome, t, y, knee mode, nrec, h, nev): outcome OK or a failure code.
    """
    y = y0.copy()
    t = t0
    locked = iopt[I_KNEE_LOCKED] == 1
    set_phase_inputs(par, phase, heights, action)
    capped = False
    if phase == 1:
        knee = m.KNEE_LOCKED
        if not locked:
            _, _, lam4 = dyn.ground_force(y, par, m.KNEE_LOCKED)
            if lam4 > 0.0:
                if iopt[I_CAP_FAIL] == 1:
                    return F_HYPER, t, y, knee, nrec, h, nev
                capped = True
            else:
                knee = m.KNEE_FREE
    elif phase == 2:
        capped = knee == m.KNEE_LOCKED
    else:
        knee = m.KNEE_LOCKED
    nrec = _record(t, y, phase, rec_t, rec_y, rec_p, nrec)
    code = _phase_start_check(y, par, knee, limits, phase)
    if code != OK:
        return code, t, y, knee, nrec, h, nev
    code, t, y, knee, nrec, h, _gi = _run_phase(
        y, t, t_max, par, phase, knee, capped, iopt, fopt, rec_t, rec_y, rec_p, nrec, h
    )
    if code != OK:
        return code, t, y, knee, nrec, h, nev
    nrec = _record(t, y, phase, rec_t, rec_y, rec_p, nrec)
    y_minus = y.copy()
    ev_t[nev] = t
    ev_y[nev, 0, :] = y_minus
    if phase == 1:
        ev_kind[nev] = EV_M
    elif phase == 2:
        # F, knee strike: eq. 6 with θ4 = θ3 added
        ev_kind[nev] = EV_F
        y, pt, pn = im.knee_strike_impact(y, par)
        y[2] = y[1]
        knee = m.KNEE_LOCKED
        if pn < 0.0:
            code = F_IMPACT_PULL
        elif abs(pt) > par[m.P_MU] * pn:
            code = F_IMPACT_SLIP
        else:
            q, _ = m.full_state(y, par)
            if iopt[I_SCUFF_IGNORE] == 0 and m.swing_clearance(q, par, heights[2]) < 0.0:
                code = F_TRIP
    else:
        ev_kind[nev] = EV_C
        code, y = heel_strike(y, par)
    ev_y[nev, 1, :] = y
    nev += 1
    return code, t, y, knee, nrec, h, nev


# Deliberately run_segment's signature less the record: the learners' trials call it with
# no record arrays to carry (duplicates lists the pair).
@compiled
def run_phase(
    phase: int,
    y0: np.ndarray,
    t0: float,
    t_max: float,
    par: np.ndarray,
    action: np.ndarray,
    heights: np.ndarray,
    limits: np.ndarray,
    iopt: np.ndarray,
    fopt: np.ndarray,
    knee: int,
    h: float,
) -> tuple[int, float, np.ndarray, int, float]:
    """``run_segment`` recording nothing (the learners' compiled trials): returns (outcome,
    t, y, knee mode, h)."""
    code, t, y, knee, _, h, _ = run_segment(
        phase,
        y0,
        t0,
        t_max,
        par,
        action,
        heights,
        limits,
        iopt,
        fopt,
        knee,
        np.zeros(0),
        np.zeros((0, m.N_Y)),
        np.zeros(0, dtype=np.int64),
        np.int64(0),  # not the literal 0: numba would compile run_segment once more for it
        h,
        np.zeros(1),
        np.zeros(1, dtype=np.int64),
        np.zeros((1, 2, m.N_Y)),
        np.int64(0),
    )
    return code, t, y, knee, h


@compiled
def walk_step(
    y0: np.ndarray,
    t0: float,
    par: np.ndarray,
    actions: np.ndarray,
    heights: np.ndarray,
    limits: np.ndarray,
    iopt: np.ndarray,
    fopt: np.ndarray,
    rec_t: np.ndarray,
    rec_y: np.ndarray,
    rec_p: np.ndarray,
    nrec: int,
    ev_t: np.ndarray,
    ev_kind: np.ndarray,
    ev_y: np.ndarray,
) -> tuple[int, float, np.ndarray, int, int, int, float]:
    """One step, C to C, with fixed per-phase ``actions`` (3, 6).

    Returns (outcome, t, y, phase reached, nrec, n_events, h); on success y is the state
    just after the next heel strike, in the new stance leg's labels.
    """
    t_max = t0 + fopt[O_TLIMIT]
    h = fopt[O_H0]
    y = y0.copy()
    t = t0
    nev = np.int64(0)  # as the Python callers pass it (a literal would be compiled apart)
    knee = m.KNEE_LOCKED
    for phase in range(1, 4):
        if phase == 2 and iopt[I_KNEE_LOCKED] == 1:
            continue
        code, t, y, knee, nrec, h, nev = run_segment(
            phase,
            y,
            t,
            t_max,
            par,
            actions[phase - 1],
            heights,
            limits,
            iopt,
            fopt,
            knee,
            rec_t,
            rec_y,
            rec_p,
            nrec,
            h,
            ev_t,
            ev_kind,
            ev_y,
            nev,
        )
        if code != OK:
            return code, t, y, phase, nrec, nev, h
    return OK, t, y, 3, nrec, nev, h


@compiled
def heel_strike(y: np.ndarray, par: np.ndarray) -> tuple[int, np.ndarray]:
    """Eq. 6 at heel strike, the contact checks, and the label swap.

    On success ``par``'s stance contact becomes the new stance foot's and the returned state
    is in the new labels: new θ1 = old θ3, new θ3 = new θ4 = old θ1.
    """
    gam = par[m.P_GAMMA]
    if not _swing_ahead(y, par):
        return F_BEHIND, y
    if abs(y[1] + gam) > par[m.P_ALPHA]:
        return F_ARC, y
    q, qdp, pt, pn = im.heel_strike_impact(y, par)
    if pn <= 0.0:
        return F_IMPACT_PULL, y
    if abs(pt) > par[m.P_MU] * pn:
        return F_IMPACT_SLIP, y
    # the old stance foot must leave the ground: its arc centre moves away from it
    d = par[m.P_D]
    vx = qdp[0] + d * np.cos(q[2]) * qdp[2]
    vy = qdp[1] + d * np.sin(q[2]) * qdp[2]
    if vx * np.sin(gam) + vy * np.cos(gam) <= 0.0:
        return F_STUCK, y
    cx, cy = m.swing_arc_centre(q, par)
    set_stance_contact(par, cx, cy, q[3])
    # the labels swap: the old swing leg (θ4 = θ3, locked) is the new stance leg
    y_new = y.copy()
    y_new[0], y_new[1], y_new[2] = q[3], q[2], q[2]
    y_new[3], y_new[4], y_new[5] = qdp[3], qdp[2], qdp[2]
    return OK, y_new
