"""Frozen parameter objects the physics sees, and their packing into the flat vector ``par``.

The config layer (pydantic) converts a YAML experiment into these once; the compiled physics
only ever reads the float vector of ``model``'s layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import model as m


@dataclass(frozen=True)
class Link:
    """A rigid link; ``com`` is the distance of its centre of mass from its proximal joint."""

    mass: float  # kg
    length: float  # m
    inertia: float  # kg·m², about its own centre of mass
    com: float  # m, from the hip (thigh, trunk) or the knee (shin)


@dataclass(frozen=True)
class WalkerParams:
    """A planar kneed walker with curved feet, a bisecting trunk and MACCEPA actuators."""

    trunk: Link
    thigh: Link
    shin: Link
    foot_mass: float  # kg, a point mass at the leg tip
    foot_radius: float  # m, 0 for point feet
    foot_half_angle: float  # rad, half the angle the foot arc spans about the leg axis
    hip_mass: float = 0.0  # kg, a point mass at the hip
    gravity: float = 9.81  # m/s²
    slope: float = 0.0  # rad, downhill towards +x
    friction: float = 0.8  # Coulomb coefficient μ
    damping_hip: float = 0.1  # N·m·s/rad, both hip actuators
    damping_knee: float = 0.1  # N·m·s/rad, the swing knee actuator
    knee_locked: bool = False  # True: knees locked for good (compass gait)
    hip_height_min: float = 0.1  # m above the stance ground: lower is a fall

    @property
    def leg_length(self) -> float:
        return self.thigh.length + self.shin.length

    @property
    def arc_centre_distance(self) -> float:
        """d = l_thigh + l_shin − r: hip to the foot arc's centre along the straight leg."""
        return self.leg_length - self.foot_radius

    @property
    def weight(self) -> float:
        """m g, N: what a cost of transport divides work by (with the distance)."""
        return self.total_mass * self.gravity

    @property
    def total_mass(self) -> float:
        return (
            self.trunk.mass
            + 2 * (self.thigh.mass + self.shin.mass + self.foot_mass)
            + self.hip_mass
        )

    def body_table(self) -> BodyTable:
        """Point masses and inertias of every body as p_b = H + Σ_j A[b, j] u(θ_j)."""
        lt, ls = self.thigh.length, self.shin.length
        rows = [
            # name, mass, inertia, angle index (0 θ1, 1 θ3, 2 θ4, 3 θ5), A row
            ("stance_thigh", self.thigh.mass, self.thigh.inertia, 0, (-self.thigh.com, 0, 0, 0)),
            ("stance_shin", self.shin.mass, self.shin.inertia, 0, (-(lt + self.shin.com), 0, 0, 0)),
            ("stance_foot", self.foot_mass, 0.0, 0, (-(lt + ls), 0, 0, 0)),
            ("swing_thigh", self.thigh.mass, self.thigh.inertia, 1, (0, -self.thigh.com, 0, 0)),
            ("swing_shin", self.shin.mass, self.shin.inertia, 2, (0, -lt, -self.shin.com, 0)),
            ("swing_foot", self.foot_mass, 0.0, 2, (0, -lt, -ls, 0)),
            ("trunk", self.trunk.mass, self.trunk.inertia, 3, (0, 0, 0, self.trunk.com)),
            ("hip", self.hip_mass, 0.0, 3, (0, 0, 0, 0)),
        ]
        return BodyTable(
            names=tuple(r[0] for r in rows),
            mass=np.array([r[1] for r in rows], dtype=float),
            inertia=np.array([r[2] for r in rows], dtype=float),
            angle=np.array([r[3] for r in rows], dtype=np.int64),
            coef=np.array([r[4] for r in rows], dtype=float),
        )

    def vector(self) -> np.ndarray:
        """The flat parameter vector of ``model``'s layout (actuators relaxed, contact at 0)."""
        bt = self.body_table()
        par = np.zeros(m.N_PAR)
        par[m.P_MTOT] = bt.mass.sum()
        par[m.P_G] = self.gravity
        par[m.P_GAMMA] = self.slope
        par[m.P_CG] = np.cos(self.slope)
        par[m.P_SG] = np.sin(self.slope)
        par[m.P_R] = self.foot_radius
        par[m.P_D] = self.arc_centre_distance
        par[m.P_LTH] = self.thigh.length
        par[m.P_LSH] = self.shin.length
        par[m.P_ALPHA] = self.foot_half_angle if self.foot_radius > 0 else np.pi
        par[m.P_MU] = self.friction
        weighted = bt.coef * bt.mass[:, None]
        par[m.P_S : m.P_S + 4] = weighted.sum(axis=0)
        inertia = np.zeros(4)
        np.add.at(inertia, bt.angle, bt.inertia)
        par[m.P_I : m.P_I + 4] = inertia
        par[m.P_P : m.P_P + 16] = (bt.coef.T @ weighted).ravel()
        par[m.P_B1] = self.damping_hip
        par[m.P_B3] = self.damping_hip
        par[m.P_B4] = self.damping_knee
        par[m.P_HIPMIN] = self.hip_height_min
        return par


@dataclass(frozen=True)
class BodyTable:
    names: tuple[str, ...]
    mass: np.ndarray  # (nb,) kg
    inertia: np.ndarray  # (nb,) kg·m²
    angle: np.ndarray  # (nb,) index into (θ1, θ3, θ4, θ5) of the body's own rotation
    coef: np.ndarray  # (nb, 4) m

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass of every body, (nb, 2)."""
        th = q[2:6]
        u = np.stack([-np.sin(th), np.cos(th)], axis=1)
        return q[:2] + self.coef @ u

    def velocities(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        th = q[2:6]
        du = np.stack([-np.cos(th), -np.sin(th)], axis=1) * qd[2:6, None]
        return qd[:2] + self.coef @ du


@dataclass(frozen=True)
class SimSettings:
    """Integration, event and contact-rule settings of one simulation."""

    rtol: float = 1e-10
    atol: float = 1e-11
    max_step: float = 0.05  # s
    record_rate: float = 200.0  # Hz, besides both ends of every phase; 0 records only events
    step_time_limit: float = 3.0  # s
    scuff: str = "fail"  # "fail" or "ignore" swing-foot penetration before heel strike
    knee_cap: str = "hold"  # "hold" a knee pushed into hyper-extension, or "fail" the step
    theta_limits: tuple[tuple[float, float], ...] = field(
        default=((-1.2, 1.2), (-1.2, 1.2), (-1.2, 1.2))
    )  # per phase 1..3: allowed θ1 and θ3 at the event that starts it, rad
