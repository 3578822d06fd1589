"""What a walk recorded, in full: its samples expanded to the coordinates of
docs/results.md (``Expansion``, ``expand``), the states at its events, and what is computed
from the record (joint angles, servo work, cost of transport).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import compiled, compiled_nogil
from . import hybrid as hy
from . import model as m
from .dynamics import WK, WK_LAMBDA, dynamics_into
from .engine import Stepper, Walk
from .model import (
    KNEE_FREE,
    KNEE_LOCKED,
    P_G,
    P_I,
    P_MTOT,
    P_P,
    P_S,
    _spring_energy_row,
    full_state_row,
)
from .runtime import settings


def phase_par(walk: Walk, step: int, phase: int) -> np.ndarray:
    """The parameter vector in force during a phase of a step."""
    par = walk.step_par[step].copy()
    h = np.ascontiguousarray(walk.heights[step : step + 3], dtype=np.float64)
    hy.set_phase_inputs(par, phase, h, walk.step_actions[step][phase - 1])
    return par


@dataclass
class Expanded:
    """A walk in the full coordinates of docs/results.md."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    phase: np.ndarray
    stance_leg: np.ndarray
    actuators: np.ndarray
    foothold: np.ndarray
    ground_force: np.ndarray
    energy: np.ndarray  # (N, 4): kinetic, gravity, spring, dissipated by the dampers
    ev_q: np.ndarray  # (E, 2, 6) before / after
    ev_qd: np.ndarray


@compiled_nogil
def _expand_into(
    ys: np.ndarray,
    which: np.ndarray,
    phases: np.ndarray,
    pars: np.ndarray,
    seg_act: np.ndarray,
    seg_foot: np.ndarray,
    seg_leg: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    force: np.ndarray,
    energy: np.ndarray,
    act: np.ndarray,
    foot: np.ndarray,
    legs: np.ndarray,
) -> None:
    """Each sample's row of q, q̇, ground force (F_x, N), energies, actuator settings,
    foothold and stance leg into the given arrays, compiled (``samples_into`` below, then the
    segments' settings): sample i lies in segment ``which[i]`` (one phase of one step), whose
    parameters, settings, foothold and leg are the ``seg_*`` rows."""
    samples_into(ys, phases, which, pars, q, qd, force, energy)
    for i in range(ys.shape[0]):
        k = which[i]
        for j in range(6):
            act[i, j] = seg_act[k, j]
        foot[i, 0] = seg_foot[k, 0]
        foot[i, 1] = seg_foot[k, 1]
        legs[i] = seg_leg[k]


def segments(walk: Walk) -> np.ndarray:
    """The segment (one phase of one step, one policy decision) of each sample, 0, 1, …:
    the samples run in time order, so each segment is one run of equal (step, phase)."""
    return _segments(walk)[0]


def _segments(walk: Walk) -> tuple[np.ndarray, np.ndarray]:
    """``segments`` and the first sample of each segment."""
    steps = np.ascontiguousarray(walk.samples_step, dtype=np.int64)
    phases = np.ascontiguousarray(walk.samples_phase, dtype=np.int64)
    which = np.empty(steps.size, dtype=np.int64)
    first = np.empty(steps.size, dtype=np.int64)
    return which, first[: _segments_into(steps, phases, which, first)]


# a block of at least this many samples (about 2 compass steps, 0.3 ms of work) is expanded
# in two threads: handing half to the helper and waking it costs tens of microseconds
PARALLEL_ROWS = 1500


def expand_threads() -> int:
    """How many threads ``Expansion.blocks`` runs a large block in: 1 where the environment
    sets PDWCTL_EXPAND_THREADS=1 (a sweep's workers do: their siblings have the other
    cores) or this process may run on one core only, else 2."""
    if settings().one_thread:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return min(cores, 2)


class Expansion:
    """A walk's record in the full coordinates of docs/results.md, expanded a block of
    samples at a time: the writer streams the blocks to the file, so a long walk never holds
    its whole expansion (27 numbers a sample, 17 GB for 10⁵ compass steps) in memory, and
    the blocks' buffers, reused, stay in the cache. Python builds each segment's (one phase
    of one step) parameters once; the samples run compiled."""

    def __init__(self, walk: Walk, ahead: ExpansionAhead | None = None) -> None:
        self.walk = walk
        self.ahead = ahead  # the blocks it expanded while the walk went on, taken by blocks()
        self.n = int(walk.samples_t.size)
        self.ev_q, self.ev_qd = event_states(walk)
        if not self.n:
            return
        self._phases = np.ascontiguousarray(walk.samples_phase, dtype=np.int64)
        self._which, first = _segments(walk)
        seg_step = np.asarray(walk.samples_step, dtype=np.int64)[first]
        seg_phase = self._phases[first]
        actions = np.ascontiguousarray(walk.step_actions, dtype=np.float64)
        heights = np.ascontiguousarray(walk.heights, dtype=np.float64)
        self._pars = np.empty((first.size, np.shape(walk.step_par)[1]))
        _phase_pars_into(
            np.ascontiguousarray(walk.step_par, dtype=np.float64),
            heights,
            actions,
            seg_step,
            seg_phase,
            self._pars,
        )
        seg_act = actions[seg_step, seg_phase - 1]
        seg_foot = np.column_stack([_contact_x(self._pars), heights[seg_step + 1]])
        self._act = np.ascontiguousarray(seg_act)
        self._foot = np.ascontiguousarray(seg_foot)
        self._leg = np.asarray(walk.step_stance, dtype=np.int64)[seg_step]
        self._ys = np.ascontiguousarray(walk.samples_y, dtype=np.float64)

    def block(
        self, lo: int, hi: int, out: Expanded | None = None, helper: Executor | None = None
    ) -> Expanded:
        """Samples lo..hi−1 (into ``out``'s arrays when given, of at least hi − lo rows); with
        a ``helper`` thread, half of a large block runs there."""
        k = hi - lo
        if out is None:
            out = _empty_expanded(k)
        b = Expanded(
            t=self.walk.samples_t[lo:hi],
            q=out.q[:k],
            qd=out.qd[:k],
            phase=self.walk.samples_phase[lo:hi],
            stance_leg=out.stance_leg[:k],
            actuators=out.actuators[:k],
            foothold=out.foothold[:k],
            ground_force=out.ground_force[:k],
            energy=out.energy[:k],
            ev_q=self.ev_q,
            ev_qd=self.ev_qd,
        )
        if k:
            src = (self._ys[lo:hi], self._which[lo:hi], self._phases[lo:hi])
            segs = (self._pars, self._act, self._foot, self._leg)
            dst = (b.q, b.qd, b.ground_force, b.energy, b.actuators, b.foothold, b.stance_leg)

            def expand(a: int, z: int) -> None:  # the block's rows a .. z − 1
                _expand_into(*(x[a:z] for x in src), *segs, *(x[a:z] for x in dst))

            if helper is not None and k >= PARALLEL_ROWS:
                # the samples are independent: the second half on another core
                other = helper.submit(expand, k // 2, k)
                expand(0, k // 2)
                other.result()
            else:
                expand(0, k)
        return b

    block_rows = 1 << 15  # samples a block (7.4 MB of buffers)

    def blocks(self) -> Iterator[tuple[int, Expanded]]:
        """(first sample, block) over the whole record, the blocks sharing one set of
        buffers: each is valid until the next is made. Blocks that ``ahead`` expanded while
        the walk went on come from it (once: a second pass expands them again)."""
        size = self.block_rows
        buf = _empty_expanded(min(size, self.n))
        ahead, self.ahead = self.ahead, None  # its blocks are taken once
        with contextlib.ExitStack() as stack:
            if ahead is not None:
                stack.callback(ahead.close)
            helper = None
            if self.n >= PARALLEL_ROWS and expand_threads() > 1:
                helper = stack.enter_context(ThreadPoolExecutor(1, "pdwctl-expand"))
            for lo in range(0, self.n, size):
                hi = min(lo + size, self.n)
                done = ahead.take(lo, hi) if ahead is not None else None
                yield lo, done if done is not None else self.block(lo, hi, buf, helper)

    def hip_travel(self) -> float:
        """x of the hip at the last sample minus at the first (0 without samples)."""
        if not self.n:
            return 0.0
        return float(self.block(self.n - 1, self.n).q[0, 0] - self.block(0, 1).q[0, 0])


class ExpansionAhead:
    """A walk's first blocks expanded in a helper thread while the walk goes on (the CLI's
    simulate): the record of completed steps no longer changes, and a block expanded from
    those samples of the walk then is the final expansion's, bit for bit (a test holds them). At
    most ``max_blocks`` blocks are held (7.4 MB each); the others are expanded when written.
    The walk and its expansion then share the two cores, where one waited for the other."""

    max_blocks = 8

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(1, "pdwctl-expand-ahead")
        self._blocks: dict[int, Future[Expanded]] = {}
        self._next = 0  # the first sample no block covers yet

    def offer(self, st: Stepper) -> None:
        """After a completed step (every sample so far is final): each whole block of the
        record not yet submitted goes to the helper."""
        size = Expansion.block_rows
        while st.nrec - self._next >= size and len(self._blocks) < self.max_blocks:
            lo, self._next = self._next, self._next + size
            # the block's samples alone, with the steps' parameters: their segments are
            # numbered afresh, but each sample's segment has the same parameters
            part = Expansion(st.walk(slice(lo, lo + size), events=False))
            self._blocks[lo] = self._pool.submit(part.block, 0, size)

    def take(self, lo: int, hi: int) -> Expanded | None:
        """Samples lo..hi−1 if they are a block expanded here (each is given once)."""
        done = self._blocks.pop(lo, None)
        if done is None or hi - lo != Expansion.block_rows:
            return None
        return done.result()

    def close(self) -> None:
        """Stop the helper; blocks not taken are dropped."""
        for done in self._blocks.values():
            done.cancel()
        self._blocks.clear()
        self._pool.shutdown(wait=True)


@compiled
def _segments_into(
    steps: np.ndarray, phases: np.ndarray, which: np.ndarray, first: np.ndarray
) -> int:
    """Each sample's segment into ``which`` (a new one wherever (step, phase) changes), each
    segment's first sample into ``first``; the number of segments. One pass: the NumPy
    version (keys, a comparison, a cumulative sum) made four."""
    k = -1
    for i in range(steps.size):
        if i == 0 or steps[i] != steps[i - 1] or phases[i] != phases[i - 1]:
            k += 1
            first[k] = i
        which[i] = k
    return k + 1


@compiled
def _phase_pars_into(
    step_par: np.ndarray,
    heights: np.ndarray,
    step_actions: np.ndarray,
    seg_step: np.ndarray,
    seg_phase: np.ndarray,
    pars: np.ndarray,
) -> None:
    """``phase_par`` of every segment (step ``seg_step[j]``, phase ``seg_phase[j]``) into
    ``pars[j]``: a Python call per segment had cost 5 µs."""
    for j in range(seg_step.size):
        k, phase = seg_step[j], seg_phase[j]
        pars[j, :] = step_par[k]
        hy.set_phase_inputs(pars[j], phase, heights[k : k + 3], step_actions[k, phase - 1])


def _empty_expanded(n: int) -> Expanded:
    """Buffers for ``Expansion.block`` (t and phase it takes from the walk itself): views into
    one allocation of 27 numbers a row. A block's 7.4 MB as nine arrays of at most 1.5 MB was
    nine mappings of 4 kB pages (1,800 page faults a fresh block); one array of 4 MB or more
    NumPy asks the kernel to back with huge pages."""
    widths = {"q": 6, "qd": 6, "actuators": 6, "foothold": 2, "ground_force": 2, "energy": 4}
    buf = np.empty(n * (sum(widths.values()) + 1))
    views: dict[str, np.ndarray] = {}
    at = 0
    for name, width in widths.items():
        views[name] = buf[at : at + n * width].reshape(n, width)
        at += n * width
    e = np.zeros((0, 2, 6))
    return Expanded(
        t=np.empty(0),
        phase=np.empty(0, dtype=np.int64),
        stance_leg=buf[at : at + n].view(np.int64),
        ev_q=e,
        ev_qd=e,
        **views,
    )


def expand(walk: Walk) -> Expanded:
    """Full q, q̇, ground force, actuator settings and energies at every sample and event,
    all in memory (``Expansion`` gives them a block at a time)."""
    ex = Expansion(walk)
    return ex.block(0, ex.n)


def event_states(walk: Walk) -> tuple[np.ndarray, np.ndarray]:
    """Full q and q̇ (E, 2, 6) just before and just after every event; after a heel strike in
    the new stance leg's labels and contact."""
    e = walk.ev_t.size
    ev_q = np.zeros((e, 2, 6))
    ev_qd = np.zeros((e, 2, 6))
    if not e:
        return ev_q, ev_qd
    kinds = np.asarray(walk.ev_kind, dtype=np.int64)
    steps = np.asarray(walk.ev_step, dtype=np.int64)
    pars = np.ascontiguousarray(walk.step_par, dtype=np.float64)
    _event_states(
        np.ascontiguousarray(walk.ev_y, dtype=np.float64), kinds, steps, pars, ev_q, ev_qd
    )
    # a heel strike whose next step was never begun: its contact from the event itself
    for j in np.flatnonzero((kinds == hy.EV_C) & (steps + 1 >= len(pars))):
        ev_q[j, 1], ev_qd[j, 1] = m.full_state(walk.ev_y[j, 1], _post_heel_par(walk, int(j)))
    return ev_q, ev_qd


@compiled
def _event_states(
    ev_y: np.ndarray,
    ev_kind: np.ndarray,
    ev_step: np.ndarray,
    step_par: np.ndarray,
    ev_q: np.ndarray,
    ev_qd: np.ndarray,
) -> None:
    """``event_states`` but for a heel strike past the last step begun (left as zeros)."""
    for j in range(ev_kind.size):
        k = ev_step[j]
        for side in range(2):
            y = ev_y[j, side]
            if side == 0 or ev_kind[j] != hy.EV_C:
                par = step_par[k]
            elif k + 1 < step_par.shape[0]:
                par = step_par[k + 1]
            else:
                continue
            m.full_state_row(y, par, np.cos(y[0]), np.sin(y[0]), ev_q[j], ev_qd[j], side)


def _contact_x(pars: np.ndarray) -> np.ndarray:
    """x of the stance contact at each segment's heel strike (C⁺ − r n), rows of ``pars``.
    sin γ is taken once per slope in the walk (one, but for a floor that changes its slope),
    as NumPy's scalar sine: the array sine may differ from it in the last bit on some CPUs,
    and the footholds of a file would move."""
    slopes, which = np.unique(pars[:, m.P_GAMMA], return_inverse=True)
    sines = np.array([np.sin(g) for g in slopes])[which.reshape(-1)]
    return pars[:, m.P_CX] - pars[:, m.P_R] * sines


def _post_heel_par(walk: Walk, j: int) -> np.ndarray:
    """Contact of the new stance foot after the last heel strike of a walk."""
    par = walk.step_par[int(walk.ev_step[j])]
    after = par.copy()
    y = walk.ev_y[j, 0]
    q, _ = m.full_state(y, par)
    after[m.P_CX], after[m.P_CY] = m.swing_arc_centre(q, par)
    after[m.P_TH1P] = q[3]
    return after


@compiled
def _actuator_energies_into(q: np.ndarray, action: np.ndarray, leg: int, e: np.ndarray) -> None:
    """Spring energy of each physical actuator [hip 0, hip 1, knee 0, knee 1] into e, J, for
    the settings ``action`` with ``leg`` standing. The stance knee is locked and its actuator
    counts as relaxed (docs/model.md). Each square is a product (d * d): a power (d ** 2 on a
    NumPy scalar is the C library's pow) differs from it in the last bit for about 1 argument
    in 1,000, and compiled code folds it into the product."""
    d1 = q[5] - q[2] - action[3]
    d3 = q[5] - q[3] - action[4]
    d4 = q[4] - q[3] - action[5]
    e[:] = 0.0
    e[leg] = 0.5 * action[0] * (d1 * d1)
    e[1 - leg] = 0.5 * action[1] * (d3 * d3)
    e[3 - leg] = 0.5 * action[2] * (d4 * d4)


def joint_angle_rows(q: np.ndarray) -> np.ndarray:
    """``model.joint_angles`` over a record's rows: (n, 3) of φ1 = θ5 − θ1 (stance hip),
    φ3 = θ5 − θ3 (swing hip), φ4 = θ4 − θ3 (swing knee) from q (n, 7); of rates too."""
    return np.c_[q[:, 5] - q[:, 2], q[:, 5] - q[:, 3], q[:, 4] - q[:, 3]]


def cost_of_transport(work: float, weight: float, distance: float) -> float:
    """Work over weight and distance travelled (dimensionless); NaN for no distance."""
    return work / (weight * distance) if distance > 0 else float("nan")


def servo_work(walk: Walk, ex: Expanded, periodic: bool = False) -> tuple[float, float]:
    """Positive and net servo work at the settings changes of the walk's events, J.

    The work is the jump of each physical actuator's spring energy when the settings change
    at an event; at C the labels swap, so it is accounted per physical actuator. The initial
    setting at t = 0 is not counted, nor the last heel strike of a walk that ends there,
    unless ``periodic`` (a gait: the next step starts with the first step's phase-1 action).
    """
    if not walk.ev_t.size:
        return 0.0, 0.0
    pos, net = _servo_work(
        np.asarray(walk.ev_kind, dtype=np.int64),
        np.asarray(walk.ev_step, dtype=np.int64),
        np.asarray(walk.step_stance, dtype=np.int64),
        np.ascontiguousarray(walk.step_actions, dtype=np.float64).reshape(-1, 3, 6),
        np.ascontiguousarray(ex.ev_q, dtype=np.float64),
        bool(walk.knee_locked),
        periodic,
    )
    return float(pos), float(net)


@compiled
def _servo_work(
    ev_kind: np.ndarray,
    ev_step: np.ndarray,
    step_stance: np.ndarray,
    step_actions: np.ndarray,
    ev_q: np.ndarray,
    knee_locked: bool,
    periodic: bool,
) -> tuple[float, float]:
    """``servo_work`` over the events' arrays: (positive, net) work."""
    pos = net = 0.0
    n_steps = step_actions.shape[0]
    before = np.zeros(4)
    after = np.zeros(4)
    for j in range(ev_kind.size):
        k, kind = ev_step[j], ev_kind[j]
        leg = step_stance[k]
        if kind == hy.EV_C:
            if k + 1 < n_steps:
                nxt = step_actions[k + 1, 0]
            elif periodic:
                nxt = step_actions[0, 0]
            else:
                continue
            _actuator_energies_into(ev_q[j, 0], step_actions[k, 2], leg, before)
            _actuator_energies_into(ev_q[j, 1], nxt, 1 - leg, after)
        else:
            old = 0 if kind == hy.EV_M else 1
            new = 2 if (kind == hy.EV_F or knee_locked) else 1
            _actuator_energies_into(ev_q[j, 0], step_actions[k, old], leg, before)
            _actuator_energies_into(ev_q[j, 1], step_actions[k, new], leg, after)
        # np.clip(jump, 0, None).sum() and jump.sum(): in order, NaN kept, −0.0 kept
        up = total = 0.0
        for i in range(4):
            d = after[i] - before[i]
            c = 0.0 if d < 0.0 else d
            up = up + c if i else c
            total = total + d if i else d
        pos += up
        net += total
    return pos, net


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
