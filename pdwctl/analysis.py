"""The step map, its fixed points (gaits) and their multipliers (docs/model.md, Poincaré section).

The section is the state just after heel strike, s = (θ1, θ3, θ̇1, θ̇3). On a floor of equal
footholds the image of the step map always has θ3 = −θ1 − 2γ (both feet on one plane), so
a gait is solved for in the 3 unknowns z = (θ1, θ̇1, θ̇3). In coordinates (θ1, u, θ̇1, θ̇3)
with u = θ1 + θ3 + 2γ the Jacobian's u-row is zero, so its eigenvalues are those of the
3 × 3 Jacobian on the section manifold, and 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import NoGaitError
from .walker import hybrid as hy
from .walker import model as m
from .walker.engine import Engine, section_of, simulate
from .walker.record import cost_of_transport, expand, servo_work
from .walker.terrain import Terrain

FLAT = np.zeros(3)
# the grid a gait's ground-force extrema are taken on (describe_gait), Hz
FORCE_GRID_RATE = 1000.0


@dataclass(frozen=True)
class Gait:
    """A period-one gait: the fixed point s* of the step map for fixed per-phase actions."""

    fixed_point: np.ndarray  # (4,) s* just after heel strike
    multipliers: np.ndarray  # (4,) complex, eigenvalues of the step map's Jacobian at s*
    state: np.ndarray  # (3, 4) θ_p^d: section state at the event that starts each phase
    actions: np.ndarray  # (3, 6) A_p^d
    residual: float  # |P(s*) − s*|, ∞-norm
    step_length: float  # m, along the ground
    step_period: float  # s
    cost_of_transport: float  # positive servo work / (m g step length)
    cost_of_transport_net: float
    min_normal_force: float  # N, over the step
    max_friction_demand: float  # max |F_t| / N over the step

    @property
    def speed(self) -> float:
        return self.step_length / self.step_period

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)


def on_manifold(z: np.ndarray, slope: float) -> np.ndarray:
    """The section state (θ1, −θ1 − 2γ, θ̇1, θ̇3) of the 3 unknowns z = (θ1, θ̇1, θ̇3)."""
    return np.array([z[0], -z[0] - 2.0 * slope, z[1], z[2]])


def step_map(engine: Engine, actions: np.ndarray, s: np.ndarray) -> tuple[np.ndarray | None, str]:
    """P(s): the section state after one step on a floor of equal footholds, or its failure."""
    y, par = engine.start(np.asarray(s, dtype=float))
    res = engine.step(y, 0.0, par, actions, FLAT)
    if res.code != hy.OK:
        return None, res.failure
    return section_of(res.y), ""


def _reduced_map(engine: Engine, actions: np.ndarray, z: np.ndarray) -> np.ndarray:
    s1, why = step_map(engine, actions, on_manifold(z, engine.walker.slope))
    if s1 is None:
        raise NoGaitError(f"the step from {np.round(z, 5).tolist()} fails: {why}")
    return np.array([s1[0], s1[2], s1[3]])


def _jacobian(engine: Engine, actions: np.ndarray, z: np.ndarray, h: float) -> np.ndarray:
    jac = np.zeros((3, 3))
    for i in range(3):
        dz = np.zeros(3)
        dz[i] = h
        jac[:, i] = (
            _reduced_map(engine, actions, z + dz) - _reduced_map(engine, actions, z - dz)
        ) / (2 * h)
    return jac


def find_gait(
    engine: Engine,
    actions: np.ndarray,
    s0: np.ndarray,
    tol: float = 1e-11,
    max_iter: int = 40,
    fd_step: float = 1e-6,
) -> Gait:
    """Newton's method on P(z) − z from the start s0, then the gait's figures.

    Raises NoGaitError when a step fails on the way or Newton does not converge.
    """
    z = np.array([s0[0], s0[2], s0[3]], dtype=float)
    gam = engine.walker.slope
    r = _reduced_map(engine, actions, z) - z
    for _ in range(max_iter):
        if np.max(np.abs(r)) < tol:
            break
        jac = _jacobian(engine, actions, z, fd_step) - np.eye(3)
        dz = np.linalg.solve(jac, -r)
        step = 1.0
        while True:
            try:
                r_new = _reduced_map(engine, actions, z + step * dz) - (z + step * dz)
            except NoGaitError:
                r_new = None
            if r_new is not None and np.max(np.abs(r_new)) < np.max(np.abs(r)):
                break
            step *= 0.5
            if step < 1e-4:
                raise NoGaitError(
                    f"no fixed point of the step map near {np.round(s0, 4).tolist()}: Newton "
                    f"stalled at residual {np.max(np.abs(r)):.2e}"
                )
        z = z + step * dz
        r = r_new
    else:
        raise NoGaitError(
            f"no fixed point of the step map near {np.round(s0, 4).tolist()}: residual "
            f"{np.max(np.abs(r)):.2e} after {max_iter} Newton steps"
        )
    jac = _jacobian(engine, actions, z, fd_step)
    mult = np.concatenate([np.linalg.eigvals(jac), [0.0]]).astype(complex)
    mult = mult[np.argsort(-np.abs(mult))]
    return describe_gait(engine, actions, on_manifold(z, gam), mult, float(np.max(np.abs(r))))


def describe_gait(
    engine: Engine, actions: np.ndarray, s: np.ndarray, multipliers: np.ndarray, residual: float
) -> Gait:
    """Walk one step of a gait and measure it: per-phase states, length, period, CoT, forces
    (their extrema over a 1 ms grid, ``FORCE_GRID_RATE``, whatever the experiment records
    at)."""
    walk = simulate(engine.recording_at(FORCE_GRID_RATE), actions, s, Terrain(), 1, record=True)
    if walk.steps != 1:
        raise NoGaitError(f"the gait's step fails: {walk.failure}")
    ex = expand(walk)
    state = np.zeros((3, 4))
    state[0] = s
    for j, kind in enumerate(walk.ev_kind):
        if kind == hy.EV_M:
            state[1] = state[2] = section_of(walk.ev_y[j, 1])
        elif kind == hy.EV_F:
            state[2] = section_of(walk.ev_y[j, 1])
    par0 = walk.step_par[0]
    c = next(j for j, kind in enumerate(walk.ev_kind) if kind == hy.EV_C)
    q_c, _ = m.full_state(walk.ev_y[c, 0], par0)
    sx, sy = m.stance_contact(ex.q[0], par0)
    cx, cy = m.swing_arc_centre(q_c, par0)
    px, py, _ = m.arc_lowest_point(cx, cy, q_c[4], par0)
    gam = engine.walker.slope
    length = (px - sx) * np.cos(gam) - (py - sy) * np.sin(gam)
    pos, net = servo_work(walk, ex, periodic=True)
    weight = engine.walker.weight
    ft = ex.ground_force[:, 0] * np.cos(gam) - ex.ground_force[:, 1] * np.sin(gam)
    fn = ex.ground_force[:, 0] * np.sin(gam) + ex.ground_force[:, 1] * np.cos(gam)
    return Gait(
        fixed_point=np.asarray(s, dtype=float),
        multipliers=multipliers,
        state=state,
        actions=np.asarray(actions, dtype=float),
        residual=residual,
        step_length=float(length),
        step_period=float(walk.ev_t[c]),
        cost_of_transport=cost_of_transport(pos, weight, length),
        cost_of_transport_net=cost_of_transport(net, weight, length),
        min_normal_force=float(fn.min()),
        max_friction_demand=float(np.max(np.abs(ft) / fn)),
    )
