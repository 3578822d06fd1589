"""Walking many steps: the Python driver around the compiled step.

``Engine`` holds the packed parameters of one walker and settings; ``Stepper`` walks it a
phase at a time, and ``simulate`` over a terrain, returning a ``Walk``: its samples and
events, which walker/record.py expands to the full coordinates, ground forces and servo
work.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import hybrid as hy
from . import model as m
from .params import SimSettings, WalkerParams
from .terrain import Terrain

if TYPE_CHECKING:  # it offers the walk to one, after every step
    from .record import ExpansionAhead


class Physics(NamedTuple):
    """An engine's constants as compiled trials take them: the joint limits, the integer
    options (hybrid.I_*) and the float options (hybrid.O_*)."""

    limits: np.ndarray
    iopt: np.ndarray
    fopt: np.ndarray


class Engine:
    """One walker with its settings, packed for the compiled step."""

    def __init__(self, walker: WalkerParams, settings: SimSettings) -> None:
        self.walker = walker
        self.settings = settings
        self.base = walker.vector()
        self.iopt = np.array(
            [walker.knee_locked, settings.scuff == "ignore", settings.knee_cap == "fail"],
            dtype=np.int64,
        )
        self.fopt = np.zeros(hy.N_FOPT)
        self.fopt[hy.O_RTOL] = settings.rtol
        self.fopt[hy.O_ATOL] = settings.atol
        self.fopt[hy.O_MAXSTEP] = settings.max_step
        self.fopt[hy.O_TLIMIT] = settings.step_time_limit
        self.fopt[hy.O_H0] = 1e-3
        self.limits = np.array(settings.theta_limits, dtype=float)

    def recording_at(self, rate: float) -> Engine:
        """This physics recording ``rate`` samples a second (0: events only)."""
        return Engine(self.walker, dataclasses.replace(self.settings, record_rate=rate))

    def physics(self) -> Physics:
        """The constants a compiled trial walks with (the float options a copy)."""
        return Physics(self.limits, self.iopt, self.fopt.copy())

    def start(self, section: np.ndarray, h0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Reduced state and parameter vector for a section state with the contact at x = 0."""
        th1, th3, w1, w3 = section
        y = np.array([th1, th3, th3, w1, w3, w3, 0.0])
        par = self.base.copy()
        gam, r = self.walker.slope, self.walker.foot_radius
        hy.set_stance_contact(par, r * np.sin(gam), h0 + r * np.cos(gam), float(th1))
        return y, par

    def no_record(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.zeros(0), np.zeros((0, m.N_Y)), np.zeros(0, dtype=np.int64)

    def step(
        self,
        y: np.ndarray,
        t: float,
        par: np.ndarray,
        actions: np.ndarray,
        heights: np.ndarray,
        record: bool = False,
    ) -> StepResult:
        """One compiled step C → C with fixed per-phase actions; ``par`` moves to the new foot."""
        fopt = self.fopt
        if record and self.settings.record_rate > 0:
            fopt = fopt.copy()
            fopt[hy.O_RECDT] = 1.0 / self.settings.record_rate
            cap = int(self.settings.step_time_limit * self.settings.record_rate) + 16
            rec = (np.zeros(cap), np.zeros((cap, m.N_Y)), np.zeros(cap, dtype=np.int64))
        else:
            rec = self.no_record()
        ev_t = np.zeros(3)
        ev_kind = np.zeros(3, dtype=np.int64)
        ev_y = np.zeros((3, 2, m.N_Y))
        code, t1, y1, phase, nrec, nev, _ = hy.walk_step(
            y,
            t,
            par,
            actions,
            heights,
            self.limits,
            self.iopt,
            fopt,
            *rec,
            0,
            ev_t,
            ev_kind,
            ev_y,
        )
        return StepResult(
            code,
            t1,
            y1,
            phase,
            rec[0][:nrec],
            rec[1][:nrec],
            rec[2][:nrec],
            ev_t[:nev],
            ev_kind[:nev],
            ev_y[:nev],
        )


@dataclass
class StepResult:
    code: int
    t: float
    y: np.ndarray
    phase: int
    rec_t: np.ndarray
    rec_y: np.ndarray
    rec_phase: np.ndarray
    ev_t: np.ndarray
    ev_kind: np.ndarray
    ev_y: np.ndarray

    @property
    def failure(self) -> str:
        return hy.FAILURES[self.code]


@dataclass
class Walk:
    """What a simulation recorded, in reduced coordinates, with what is needed to expand it."""

    samples_t: np.ndarray  # (N,)
    samples_y: np.ndarray  # (N, 7)
    samples_phase: np.ndarray  # (N,)
    samples_step: np.ndarray  # (N,) index of the step each sample belongs to
    ev_t: np.ndarray  # (E,)
    ev_kind: np.ndarray  # (E,) 0 M, 1 F, 2 C
    ev_step: np.ndarray  # (E,)
    ev_y: np.ndarray  # (E, 2, 7) before / after
    step_par: np.ndarray  # (S, N_PAR) the parameter vector (contact) of each step begun
    step_actions: np.ndarray  # (S, 3, 6)
    step_stance: np.ndarray  # (S,) physical stance leg
    heights: np.ndarray  # footholds −1 .. S
    post_heel: np.ndarray  # (S + 1, 4) section state at the start of each step
    steps: int
    failure: str
    failure_phase: int
    t_end: float
    knee_locked: bool = False


# A controller asked at the event that starts each phase: (step, phase, y, ground) -> the
# phase's action [k1, k3, k4, φ̄1, φ̄3, φ̄4]; y the reduced state, ground ``Stepper.ground``'s
# three heights. It sees the walker's state and what its sensors read, never the physics'
# packed parameter vector.
Policy = Callable[[int, int, np.ndarray, np.ndarray], np.ndarray]

REC_ROWS = 1 << 24  # the most rows a recording buffer is made with at first (1.2 GB of addresses)


class Stepper:
    """Walks phase by phase, an action chosen at every event: the learners' interface.

    ``phase`` is the phase about to start and ``y`` the state at the event that starts it
    (just after heel strike for phase 1). ``advance(action)`` runs that phase to its end
    event and returns the outcome code (``hybrid.OK`` or a failure).
    """

    def __init__(
        self,
        engine: Engine,
        section: np.ndarray,
        heights: np.ndarray,
        stance_leg: int = 0,
        record: bool = False,
    ) -> None:
        self.engine = engine
        self.heights = heights
        self.y, self.par = engine.start(np.asarray(section, dtype=float), heights[1])
        self.t = 0.0
        self.t_step = 0.0
        self.phase = 1
        self.step = 0
        self.leg = stance_leg
        self.knee = m.KNEE_LOCKED
        self.h = engine.fopt[hy.O_H0]
        self.code = hy.OK
        self.record = record and engine.settings.record_rate > 0
        self.fopt = engine.fopt.copy()
        if self.record:
            self.fopt[hy.O_RECDT] = 1.0 / engine.settings.record_rate
        # one buffer for the whole walk, the compiled phase appending at ``nrec``: sized for
        # the longest walk the floor allows (a step lasts at most step_time_limit), up to
        # REC_ROWS rows, and doubled before a phase could fill it. Untouched rows are only
        # address space; copying a growing buffer cost more than the walk (page faults).
        self._phase_cap = int(engine.settings.step_time_limit * engine.settings.record_rate) + 16
        self._rec = engine.no_record()
        self.nrec = 0
        if self.record:
            steps = max(heights.size - 2, 1)
            try:
                self._grow(min(max(4, 3 * steps) * self._phase_cap, REC_ROWS))
            except MemoryError:  # a system that counts address space (strict overcommit)
                self._grow(4 * self._phase_cap)
        self._ev = (np.zeros(1), np.zeros(1, dtype=np.int64), np.zeros((1, 2, m.N_Y)))
        self.spans: list[tuple[int, int]] = []  # (step, samples) of each phase run
        self.events: list[tuple[float, int, int, np.ndarray]] = []
        self.step_par = [self.par.copy()]
        self.step_actions = [np.zeros((3, 6))]
        self.step_stance = [stance_leg]
        self.post_heel = [section_of(self.y)]

    def _grow(self, size: int) -> None:
        t, y, p = self._rec
        n = self.nrec
        rec = (np.empty(size), np.empty((size, m.N_Y)), np.empty(size, dtype=np.int64))
        rec[0][:n], rec[1][:n], rec[2][:n] = t[:n], y[:n], p[:n]
        self._rec = rec

    def ground(self) -> np.ndarray:
        """What a policy senses of the floor before the coming phase: the heights (m) under
        the swing foot in that phase, under the stance foot and at the next foothold, the
        ones ``advance`` hands the physics. A policy with a range sensor reads the next
        foothold's height there."""
        w = self.heights[self.step : self.step + 3]
        return np.array([w[self.phase - 1], w[1], w[2]])

    def advance(self, action: np.ndarray) -> int:
        """Run the current phase with ``action`` [k1, k3, k4, φ̄1, φ̄3, φ̄4]."""
        eng = self.engine
        action = np.asarray(action, dtype=float)
        if self.record and self._rec[0].size - self.nrec < self._phase_cap:
            self._grow(max(2 * self._rec[0].size, self.nrec + 4 * self._phase_cap))
        self.step_actions[-1][self.phase - 1] = action
        t_max = self.t_step + eng.settings.step_time_limit
        code, t, y, knee, nrec, h, nev = hy.run_segment(
            self.phase,
            self.y,
            self.t,
            t_max,
            self.par,
            action,
            self.heights[self.step : self.step + 3],
            eng.limits,
            eng.iopt,
            self.fopt,
            self.knee,
            *self._rec,
            self.nrec,
            self.h,
            *self._ev,
            0,
        )
        if self.record:
            self.spans.append((self.step, nrec - self.nrec))
            self.nrec = nrec
        if nev:
            self.events.append(
                (self._ev[0][0], int(self._ev[1][0]), self.step, self._ev[2][0].copy())
            )
        self.t, self.y, self.knee, self.h, self.code = t, y, knee, h, code
        if code != hy.OK:
            if self.record:
                self._record_end(t, y)
            return code
        if self.phase == 3:
            self.step += 1
            self.t_step = t
            self.leg = 1 - self.leg
            self.phase = 1
            self.post_heel.append(section_of(y))
            if self.step + 3 <= self.heights.size:
                self.step_par.append(self.par.copy())
                self.step_actions.append(np.zeros((3, 6)))
                self.step_stance.append(self.leg)
        else:
            self.phase = 3 if (self.phase == 1 and eng.walker.knee_locked) else self.phase + 1
        return code

    def _record_end(self, t: float, y: np.ndarray) -> None:
        """The state a failure ended the walk in, as its last sample (where the phase's own
        record stopped short of it): the record then ends where the walk did, at any record
        rate, and so does the distance measured from it."""
        rec_t, rec_y, rec_p = self._rec  # room: advance left a phase's cap, 16 rows spare
        n = self.nrec
        if (n and rec_t[n - 1] >= t) or not np.all(np.isfinite(y)):
            return
        rec_t[n], rec_y[n], rec_p[n] = t, y, self.phase
        self.nrec = n + 1
        step, count = self.spans[-1]
        self.spans[-1] = (step, count + 1)

    def fork(self) -> Stepper:
        """An independent copy at the same event, to try actions from here (planners, search);
        the engine and floor are shared, everything an ``advance`` changes is copied."""
        other = copy.copy(self)
        other.y, other.par, other.fopt = self.y.copy(), self.par.copy(), self.fopt.copy()
        other._rec = tuple(a[: self.nrec].copy() for a in self._rec)  # the samples so far
        other._ev = tuple(a.copy() for a in self._ev)
        other.spans = list(self.spans)
        other.events = list(self.events)
        other.step_par = [a.copy() for a in self.step_par]
        other.step_actions = [a.copy() for a in self.step_actions]
        other.step_stance = list(self.step_stance)
        other.post_heel = list(self.post_heel)
        return other

    @property
    def failure(self) -> str:
        return hy.FAILURES[self.code]

    def walk(self, samples: slice = slice(None), events: bool = True) -> Walk:
        """What was walked so far, as a ``Walk``: of the record only ``samples``, and no
        events unless ``events`` (what expanding those samples needs: ``ExpansionAhead``)."""
        n = self.step + (0 if self.code == hy.OK else 1)
        n = max(1, min(n, len(self.step_par)))
        k = self.nrec
        st, sy, sp = (a[:k][samples] for a in self._rec)
        spans = np.array(self.spans or [(0, 0)], dtype=np.int64)
        ss = np.repeat(spans[:, 0], spans[:, 1])[samples]
        ev = self.events if events else []
        return Walk(
            samples_t=st,
            samples_y=sy,
            samples_phase=sp,
            samples_step=ss,
            ev_t=np.array([e[0] for e in ev]),
            ev_kind=np.array([e[1] for e in ev], dtype=np.int64),
            ev_step=np.array([e[2] for e in ev], dtype=np.int64),
            ev_y=np.array([e[3] for e in ev]).reshape(-1, 2, m.N_Y),
            step_par=np.array(self.step_par[:n]),
            step_actions=np.array(self.step_actions[:n]),
            step_stance=np.array(self.step_stance[:n], dtype=np.int64),
            heights=self.heights,
            post_heel=np.array(self.post_heel),
            steps=self.step,
            failure=self.failure,
            failure_phase=self.phase if self.code != hy.OK else 0,
            t_end=self.t,
            knee_locked=self.engine.walker.knee_locked,
        )


def simulate(
    engine: Engine,
    actions: np.ndarray | Policy,
    section: np.ndarray,
    terrain: Terrain,
    n_steps: int,
    stance_leg: int = 0,
    record: bool = True,
    on_step: Callable[[int, str], None] | None = None,
    stop: Callable[[], bool] | None = None,
    ahead: ExpansionAhead | None = None,
) -> Walk:
    """Walk up to ``n_steps`` steps from a post-heel-strike ``section`` state.

    ``actions`` is either fixed per-phase settings (3, 6) or a ``Policy`` asked at every
    event. ``stop`` is asked after every
    completed step: True ends the walk there (Ctrl-C), the steps done kept. ``ahead`` is
    offered the walk after every completed step, to expand its record while it goes on.
    """
    st = Stepper(engine, section, terrain.footholds(n_steps), stance_leg, record)
    fixed = None if callable(actions) else np.asarray(actions, dtype=float)
    while st.step < n_steps:
        step = st.step
        a = fixed[st.phase - 1] if fixed is not None else actions(step, st.phase, st.y, st.ground())
        if st.advance(a) != hy.OK:
            if on_step:
                on_step(step, st.failure)
            break
        if st.step > step:
            if ahead is not None:
                ahead.offer(st)
            if on_step:
                on_step(step, "")
            if stop is not None and st.step < n_steps and stop():
                break
    return st.walk()


def section_of(y: np.ndarray) -> np.ndarray:
    """The Poincaré-section state (θ1, θ3, θ̇1, θ̇3) of a reduced state."""
    return np.array([y[0], y[1], y[3], y[4]])
