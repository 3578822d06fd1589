"""The readable reference path: the same hybrid step on scipy's ``solve_ivp(DOP853)``.

``walk_step_reference`` runs the very source of ``hybrid.walk_step`` as plain Python, with
the compiled integrator swapped for ``integrate_phase_scipy``: same physics, same hybrid
logic, an independent integrator and event locator. The tests compare the two; it is far too
slow for anything else.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from pdwctl.walker import dynamics as dyn
from pdwctl.walker import hybrid as hy
from pdwctl.walker import model as m
from pdwctl.walker.integrator import N_GUARDS, ST_EVENT, ST_FAIL, ST_TIME, guards


# A deliberate oracle: this signature repeats integrator.integrate_phase's on purpose, so
# that walk_step's own source runs unchanged with it swapped in.
def integrate_phase_scipy(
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
    """``integrator.integrate_phase``'s contract, on scipy."""
    par = par.copy()

    def fun(_t: float, y: np.ndarray) -> np.ndarray:
        out = np.empty(m.N_Y)
        dyn.rhs(y, par, knee, out)
        return out

    def make_event(i: int) -> Callable[[float, np.ndarray], float]:
        def event(t: float, y: np.ndarray) -> float:
            g = np.empty(N_GUARDS)
            guards(y, par, knee, g)
            if t == t0 and abs(g[i]) < 1e-12:
                return 0.0
            return float(g[i])

        event.terminal = True  # type: ignore[attr-defined]
        event.direction = -1  # type: ignore[attr-defined]
        return event

    which = [i for i in range(N_GUARDS) if active[i]]
    sol = solve_ivp(
        fun,
        (t0, t_max),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        first_step=min(h0, max_step),
        events=[make_event(i) for i in which],
        dense_output=True,
    )
    if sol.status == -1:
        return ST_FAIL, float(sol.t[-1]), sol.y[:, -1].copy(), -1, nrec, h0
    t_end = float(sol.t[-1])
    if rec_dt > 0:
        for tr in np.arange((np.floor(t0 / rec_dt) + 1) * rec_dt, t_end, rec_dt):
            if nrec < rec_t.shape[0]:
                rec_t[nrec], rec_y[nrec], rec_p[nrec] = tr, sol.sol(tr), phase
                nrec += 1
    if sol.status == 1:
        for j, i in enumerate(which):
            if sol.t_events[j].size:
                return ST_EVENT, float(sol.t_events[j][0]), sol.y_events[j][0].copy(), i, nrec, h0
    return ST_TIME, t_end, sol.y[:, -1].copy(), -1, nrec, h0


def _rebind(fn: Any, **names: Any) -> Callable[..., Any]:
    """The Python source of a compiled function, with some of its globals replaced."""
    py = fn.py_func
    return types.FunctionType(py.__code__, {**py.__globals__, **names}, py.__name__)


_run_phase_ref = _rebind(hy._run_phase, integrate_phase=integrate_phase_scipy)
run_segment_reference = _rebind(hy.run_segment, _run_phase=_run_phase_ref)
walk_step_reference = _rebind(hy.walk_step, run_segment=run_segment_reference)
