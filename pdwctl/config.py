"""The experiment schema (pydantic v2) and YAML loading with file:line:column errors.

Data flows one way: YAML → ``Experiment`` (validated here) → frozen parameter objects
(``to_walker``, ``to_settings``, ...) → physics. Defaults are Table I of the paper and the
choices of docs/model.md; every field carries its unit in its description, so the JSON schema and
an editor's hover show them.
"""

from __future__ import annotations

import json
import re
import types
import typing
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .errors import ConfigError

if TYPE_CHECKING:  # the physics loads numba: imported where it is used, not for --help
    from .walker.engine import Engine
    from .walker.params import Link, SimSettings, WalkerParams
    from .walker.terrain import Terrain


MAX_RECORD_SAMPLES = 2e7  # a recorded walk's worst case, ~5 GB: refused before allocating


# train-fal's and evaluate's seeds pick disjoint floor streams (docs/learning.md) only below this
MAX_FLOOR_SEED = 998
MAX_SEED = 2**63 - 1  # a result file keeps every seed as a 64-bit integer


class Strict(BaseModel):
    # every number finite: NaN would switch checks off (hip_height_min: NaN never falls)
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_text_for_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        """Where a number or a boolean is meant, text and booleans are refused, not coerced
        (pydantic's lax mode reads "1.5" as 1.5, and "yes" or True as a number)."""
        field = cls.model_fields.get(info.field_name or "")
        bad = _not_a_number(field.annotation, value) if field else None
        if bad is not None:
            want = "true or false" if _scalar(field.annotation) is bool else "a number"
            raise ValueError(f"expected {want}, not {bad!r}")
        return value


def _scalar(ann: Any) -> Any:
    """bool, int or float when ``ann`` is one (optionally with None), else None."""
    if typing.get_origin(ann) is Annotated:
        ann = typing.get_args(ann)[0]
    if typing.get_origin(ann) in (typing.Union, types.UnionType):
        kinds = {_scalar(a) for a in typing.get_args(ann) if a is not type(None)}
        return kinds.pop() if len(kinds) == 1 else None
    return ann if ann in (bool, int, float) else None


def _not_a_number(ann: Any, value: Any) -> Any:
    """The part of ``value`` that is text (or a boolean where a number is meant) at a place
    where ``ann`` wants a number or a boolean, or None."""
    kind = _scalar(ann)
    if kind is bool:
        return (
            value if isinstance(value, str | int | float) and not isinstance(value, bool) else None
        )
    if kind in (int, float):
        return value if isinstance(value, str | bool) else None
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin is Annotated:
        return _not_a_number(args[0], value)
    if origin in (list, tuple) and isinstance(value, list | tuple):
        items = args if origin is tuple and Ellipsis not in args else args[:1] * len(value)
        for a, v in zip(items, value, strict=False):
            bad = _not_a_number(a, v)
            if bad is not None:
                return bad
    return None


Mass = Annotated[float, Field(ge=0.0)]


class LinkConfig(Strict):
    """A rigid link of the walker."""

    mass: Mass = Field(description="Mass, kg.")
    length: float = Field(gt=0.0, description="Length, m.")
    inertia: float = Field(ge=0.0, description="Moment of inertia about its own CoM, kg·m².")
    com: float | None = Field(
        None,
        ge=0.0,
        description="CoM distance from the proximal joint (the hip for thigh and trunk, the knee "
        "for the shin), m. Default: mid-length.",
    )

    def to_link(self) -> Link:
        from .walker.params import Link

        com = self.length / 2 if self.com is None else self.com
        return Link(mass=self.mass, length=self.length, inertia=self.inertia, com=com)


class FootConfig(Strict):
    """The curved foot, rigid to the shin; its arc's centre lies on the leg axis."""

    mass: Mass = Field(0.1, description="Point mass at the leg tip, kg.")
    radius: float = Field(0.2, ge=0.0, description="Arc radius r, m; 0 for point feet.")
    half_angle: float = Field(
        0.6,
        gt=0.0,
        le=np.pi / 2,
        description="Half the angle the arc spans about the leg axis, rad; rolling past it is "
        "the 'off_foot' failure.",
    )


class RobotConfig(Strict):
    """Mechanical parameters (Table I of the paper and docs/model.md's defaults)."""

    trunk: LinkConfig = Field(
        LinkConfig(mass=0.5, length=0.35, inertia=0.005),
        description="Trunk, pointing up from the hip, held on the legs' bisector (mass 0: none).",
    )
    thigh: LinkConfig = Field(
        LinkConfig(mass=0.5, length=0.3, inertia=0.004), description="Thigh, hip → knee."
    )
    shin: LinkConfig = Field(
        LinkConfig(mass=0.5, length=0.3, inertia=0.004), description="Shin, knee → leg tip."
    )
    foot: FootConfig = Field(FootConfig(), description="Curved foot.")
    hip_mass: Mass = Field(0.0, description="Point mass at the hip, kg.")
    gravity: float = Field(9.81, gt=0.0, description="Gravitational acceleration, m/s².")
    knee: Literal["working", "locked"] = Field(
        "working",
        description="'working': knees unlock after heel strike and lock at knee strike; "
        "'locked': locked for good (a compass gait, one step = C → M → C).",
    )

    @model_validator(mode="after")
    def _foot_fits(self) -> RobotConfig:
        if self.foot.radius > self.thigh.length + self.shin.length:
            raise ValueError("foot.radius must not exceed the leg length (thigh + shin)")
        shin = self.shin.mass + self.shin.inertia + self.foot.mass
        if self.thigh.mass + self.thigh.inertia + shin <= 0 or (
            self.knee == "working" and shin <= 0
        ):
            raise ValueError(
                "every leg segment needs mass or inertia (a leg; with working knees its shin "
                "and foot): a massless swing leg has no dynamics"
            )
        return self


class ActuatorConfig(Strict):
    """MACCEPA actuators as spring–dampers (eq. 7)."""

    hip_damping: float = Field(0.1, ge=0.0, description="Damper b of each hip actuator, N·m·s/rad.")
    knee_damping: float = Field(
        0.1, ge=0.0, description="Damper b of the knee actuator, N·m·s/rad."
    )


class ContactConfig(Strict):
    """The unilateral, frictional contact rules of docs/model.md."""

    friction: float = Field(0.8, gt=0.0, description="Coulomb friction coefficient μ.")
    scuff: Literal["fail", "ignore"] = Field(
        "fail",
        description="Swing-foot penetration of the ground before heel strike: a 'scuff' failure, "
        "or ignored (as passive-walking studies of point-foot walkers do).",
    )
    knee_cap: Literal["hold", "fail"] = Field(
        "hold",
        description="A straight knee pushed into hyper-extension at the start of phase 1: the "
        "cap holds it until its reaction would pull, or the step fails.",
    )


class TerrainConfig(Strict):
    """Foothold heights per step; the initial stance and trailing footholds are at 0."""

    kind: Literal["flat", "steps", "uniform", "list"] = Field(
        "flat",
        description="'flat': every foothold at 0; 'steps' (the paper's floor): each foothold's "
        "height changes from the last one's by d drawn from [low, high] by a seeded generator; "
        "'uniform' (harder): each foothold after the first drawn from [low, high] on its own; "
        "'list': the heights given.",
    )
    low: float = Field(
        -0.04, description="'steps': lowest height change; 'uniform': lowest foothold, m."
    )
    high: float = Field(
        0.02, description="'steps': highest height change; 'uniform': highest foothold, m."
    )
    seed: int = Field(0, ge=0, le=MAX_SEED, description="Seed of the random floor's generator.")
    heights: list[float] | None = Field(
        None, description="'list': heights of footholds 1, 2, ... in m; later ones at 0."
    )
    slope: float = Field(0.0, ge=-0.5, le=0.5, description="Slope γ, rad, downhill towards +x.")

    @model_validator(mode="after")
    def _consistent(self) -> TerrainConfig:
        if self.low > self.high:
            raise ValueError("low must not exceed high")
        if self.kind == "list" and not self.heights:
            raise ValueError("kind 'list' needs heights")
        return self

    def to_terrain(self) -> Terrain:
        from .walker.terrain import Terrain

        return Terrain(
            kind=self.kind,
            low=self.low,
            high=self.high,
            seed=self.seed,
            heights=tuple(self.heights or ()),
        )


Interval = tuple[float, float]


class PhaseLimits(Strict):
    theta1: Interval = Field((-1.2, 1.2), description="Allowed stance angle θ1, rad.")
    theta3: Interval = Field((-1.2, 1.2), description="Allowed swing thigh angle θ3, rad.")


class FailureConfig(Strict):
    """Failure thresholds; angle limits are checked at the event that starts each phase."""

    hip_height_min: float | None = Field(
        None,
        description="Fall when the hip is lower than this above the stance ground, m. "
        "Default: half the leg length.",
    )
    step_time_limit: float = Field(3.0, gt=0.0, le=60.0, description="Longest step, s.")
    phase1: PhaseLimits = Field(PhaseLimits(), description="Limits at C.")
    phase2: PhaseLimits = Field(PhaseLimits(), description="Limits at M.")
    phase3: PhaseLimits = Field(PhaseLimits(), description="Limits at F.")


class SimulationConfig(Strict):
    rtol: float = Field(1e-10, gt=0.0, lt=1e-3, description="Relative tolerance of the integrator.")
    atol: float = Field(1e-11, gt=0.0, lt=1e-3, description="Absolute tolerance of the integrator.")
    max_step: float = Field(0.05, gt=0.0, le=1.0, description="Largest integration step, s.")
    record_rate: float = Field(
        200.0,
        ge=0.0,
        le=100_000.0,
        description="Trajectory samples per second, Hz, besides the exact state at both ends "
        "of every phase (200: about 33 kB a compass step; 1000 for a 1 ms grid).",
    )
    steps: int = Field(15, ge=1, le=100_000, description="Steps to simulate.")
    compression: Literal["none", "gzip"] = Field(
        "none",
        description="Filter of the recorded trajectory's datasets: none (fastest; at 200 Hz "
        "about 33 kB a compass step) or gzip (level 1 with shuffle: under half the size, "
        "about 0.3 ms more a step).",
    )


class InitialConfig(Strict):
    """The state just after a heel strike (the Poincaré section), swing knee straight."""

    theta1: float = Field(description="Stance leg angle θ1, rad.")
    theta3: float = Field(description="Swing thigh angle θ3 (= θ4), rad.")
    theta1_dot: float = Field(description="θ̇1, rad/s.")
    theta3_dot: float = Field(description="θ̇3 (= θ̇4), rad/s.")
    stance_leg: Literal[0, 1] = Field(0, description="Physical leg in stance.")

    def section(self) -> np.ndarray:
        return np.array([self.theta1, self.theta3, self.theta1_dot, self.theta3_dot])


Action = tuple[float, float, float, float, float, float]
ACTION_DOC = "[k1, k3, k4 (N·m/rad), φ̄1, φ̄3, φ̄4 (rad)] from the event that starts the phase."


class ActionsConfig(Strict):
    """Per-phase actuator settings: stance hip, swing hip, swing knee."""

    phase1: Action = Field(description="Phase 1 (C → M): " + ACTION_DOC)
    phase2: Action = Field(description="Phase 2 (M → F): " + ACTION_DOC)
    phase3: Action = Field(description="Phase 3 (F → C): " + ACTION_DOC)

    @model_validator(mode="after")
    def _stiffness_nonnegative(self) -> ActionsConfig:
        for name in ("phase1", "phase2", "phase3"):
            if min(getattr(self, name)[:3]) < 0:
                raise ValueError(f"{name}: stiffnesses k1, k3, k4 must be >= 0")
        return self

    def array(self) -> np.ndarray:
        return np.array([self.phase1, self.phase2, self.phase3], dtype=float)


class PhaseGrid(Strict):
    """A grid of one phase's actions in docs/model.md's effective terms.

    The hip springs act in parallel on one angle (φ3 ≡ −φ1), so only K = k1 + k3 and the
    effective equilibrium φ* = (k1 φ̄1 − k3 φ̄3) / K move the robot; an entry (K, φ*, k4, φ̄4)
    is applied as [K/2, K/2, k4, φ*, −φ*, φ̄4].
    """

    hip_stiffness: list[float] = Field(min_length=1, description="K = k1 + k3 levels, N·m/rad.")
    hip_equilibrium: list[float] = Field(
        min_length=1, description="φ* levels, rad (φ* > 0 pulls the swing leg forward)."
    )
    knee_stiffness: list[float] = Field([0.0], min_length=1, description="k4 levels, N·m/rad.")
    knee_equilibrium: list[float] = Field(
        [0.0], min_length=1, description="φ̄4 levels, rad (≤ 0: the knee cap stops at 0)."
    )

    @model_validator(mode="after")
    def _nonnegative(self) -> PhaseGrid:
        if min(self.hip_stiffness) < 0 or min(self.knee_stiffness) < 0:
            raise ValueError("stiffness levels must be >= 0")
        return self


class ActionSetConfig(Strict):
    """The learner's discrete actions per phase: a grid, or an explicit list of actions.

    Phase 3 has a locked knee: a grid's knee levels are ignored there.
    """

    phase1: PhaseGrid | list[Action] = Field(
        PhaseGrid(
            hip_stiffness=[6, 10, 14],
            hip_equilibrium=[0.25, 0.5],
            knee_stiffness=[0.3, 1.0],
            knee_equilibrium=[-0.8, -0.4],
        ),
        description="Phase 1 (C → M) grid.",
    )
    phase2: PhaseGrid | list[Action] = Field(
        PhaseGrid(
            hip_stiffness=[6, 10, 14],
            hip_equilibrium=[0.05, 0.25],
            knee_stiffness=[0.0, 0.5],
            knee_equilibrium=[0.0],
        ),
        description="Phase 2 (M → F) grid.",
    )
    phase3: PhaseGrid | list[Action] = Field(
        PhaseGrid(hip_stiffness=[2, 5, 8], hip_equilibrium=[-0.3, 0.0]),
        description="Phase 3 (F → C) grid; knee levels are ignored (the knee is locked).",
    )

    def arrays(self) -> list[np.ndarray]:
        """Per phase, the (n, 6) actuator settings of every grid point."""
        out = []
        for p, grid in enumerate((self.phase1, self.phase2, self.phase3), start=1):
            if isinstance(grid, list):
                out.append(np.array(grid, dtype=float))
                continue
            knee = (
                [(0.0, 0.0)]
                if p == 3
                else [(k, e) for k in grid.knee_stiffness for e in grid.knee_equilibrium]
            )
            rows = [
                [k_hip / 2, k_hip / 2, k4, phi, -phi, e4]
                for k_hip in grid.hip_stiffness
                for phi in grid.hip_equilibrium
                for k4, e4 in knee
            ]
            out.append(np.array(rows, dtype=float))
        return out


class EnergyBins(Strict):
    width: float = Field(0.05, gt=0.0, description="Bin width of K = ½ m |v_com|², J.")
    count: int = Field(
        20, ge=1, le=10_000, description="Number of bins (at most 10,000); the top one is open."
    )


class FixedPointConfig(Strict):
    angle_tol: float = Field(1e-3, gt=0.0, description="|Δθ| between consecutive sections, rad.")
    rate_tol: float = Field(1e-2, gt=0.0, description="|Δθ̇| between consecutive sections, rad/s.")
    refine_rtol: float = Field(1e-11, gt=0.0, description="Integrator rtol of the refinement.")
    settled_tol: float = Field(
        1e-3,
        gt=0.0,
        description="Learning stops when the greedy episode's last post-heel-strike section "
        "lies within this of the gait's s* (∞-norm over θ1, θ3 in rad and θ̇1, θ̇3 in rad/s).",
    )
    require_stable: bool = Field(
        True,
        description="Reward only a gait whose multipliers all lie inside the unit circle "
        "(an unstable fixed point passed on the way counts as an ordinary step).",
    )


class LearnGaitConfig(Strict):
    """Stage 1: Watkins's Q(λ) finds the target gait on flat floor (docs/learning.md)."""

    beta: float = Field(0.2, gt=0.0, le=1.0, description="Learning rate β.")
    epsilon: float = Field(0.1, ge=0.0, le=1.0, description="Exploration ε.")
    gamma: float = Field(0.95, ge=0.0, le=1.0, description="Discount γ.")
    lam: float = Field(0.5, ge=0.0, le=1.0, description="Trace decay λ.")
    traces: Literal["accumulating", "replacing"] = Field("accumulating", description="Trace kind.")
    energy_bins: EnergyBins = Field(EnergyBins(), description="Binning of the state K.")
    actions: ActionSetConfig = Field(ActionSetConfig(), description="The discrete action set.")
    trials: int = Field(
        10000,
        ge=1,
        description="Most trials before giving up (most seeds settle within 2,000; 2 of 24 "
        "measured needed 3,445 and 6,994).",
    )
    steps_per_trial: int = Field(40, ge=2, description="Step cap of one trial.")
    fixed_point: FixedPointConfig = Field(FixedPointConfig(), description="Gait detection.")
    episode_steps: int = Field(
        15, ge=1, le=100_000, description="Steps of the greedy episode kept (at most 100,000)."
    )
    seed: int = Field(0, ge=0, le=MAX_SEED, description="Seed of the exploration.")
    select: Literal["first", "robust"] = Field(
        "first",
        description="With several seeds, which certified gait becomes /gait: 'first', the "
        "first seed's that found one (the paper's); 'robust', the one the search with "
        "foresight walks best on validation floors (analyze.bound_range, "
        "analyze.bound_floors), never the held-out ones; every distinct gait is kept in /gaits.",
    )


class FALConfig(Strict):
    """Stage 2: fuzzy advantage learning corrects the target gait on uneven floor."""

    centres: list[tuple[float, float, float]] = Field(
        [(-0.08, 0.0, 0.08), (-0.08, 0.0, 0.08), (-0.24, 0.0, 0.24), (-0.24, 0.0, 0.24)],
        min_length=4,
        max_length=4,
        description="Table II: triangle centres of the inputs θ1, θ3 errors (rad) and θ̇1, θ̇3 "
        "errors (rad/s).",
    )
    phi_hip: list[float] = Field(
        [-1.2, -0.6, -0.2, 0.0, 0.2, 0.6, 1.2],
        min_length=1,
        description="Table III: swing-hip equilibrium offsets, rad.",
    )
    k_hip: list[float] = Field(
        [-0.8, -0.4, -0.2, 0.0, 0.2, 0.4, 0.8],
        min_length=1,
        description="Table III: swing-hip stiffness offsets, N·m/rad.",
    )
    phi_knee: list[float] = Field(
        [-0.4, 0.0, 0.4],
        min_length=1,
        description="Table III: swing-knee equilibrium offsets, rad.",
    )
    variant: Literal["paper", "focused"] = Field(
        "focused",
        description="'paper': the paper's FAL exactly (three outputs, ε-greedy, eq. 13-17); "
        "'focused' (beyond the paper): whole-step joint offsets, greedy walks, the model "
        "prior taken at the state reached, and the fall's cost backed up to the steps that "
        "made it inevitable (docs/learning.md).",
    )
    branch: int = Field(
        12,
        ge=1,
        le=10_000,
        description="'focused': offsets the prior makes worth trying at a state (B); when all "
        "of them have fallen there, the step before is blamed.",
    )
    inputs: Literal["state", "state_and_foothold"] = Field(
        "state",
        description="The rules' inputs: 'state', Table II's four state errors (the paper); "
        "'state_and_foothold' (beyond the paper, 'focused' only), also the next foothold's "
        "rise h_{k+1} − h_k at each heel strike, as a range sensor on the robot would measure "
        "it, over the partition rise_centres; the prior then takes the step on the floor seen.",
    )
    rise_centres: list[float] = Field(
        [-0.04, -0.03, -0.02, -0.01, 0.0, 0.01, 0.02],
        min_length=2,
        max_length=21,
        description="'state_and_foothold': centres of the rise's strong triangular partition, "
        "increasing, m (rises beyond the outer centres saturate); 81 rules per centre.",
    )
    beta: float = Field(0.2, gt=0.0, le=1.0, description="Learning rate β.")
    gamma: float = Field(0.95, ge=0.0, le=1.0, description="Discount γ.")
    lam: float = Field(0.5, ge=0.0, le=1.0, description="Trace decay λ.")
    big_gamma: float = Field(3.0, ge=1.0, description="Advantage scaling Γ (1: fuzzy Q-learning).")
    epsilon: float = Field(0.1, ge=0.0, le=1.0, description="Exploration ε per rule.")
    init: Literal["eq17", "zero"] = Field("eq17", description="Initial advantages.")
    fail_error: float = Field(10.0, gt=0.0, description="State error counted for a fall in eq. 17.")
    reward_cap: float = Field(
        1.0,
        gt=0.0,
        description="Eq. 16's exp(−ΔE) − 1 is unbounded when a large error shrinks; rewards "
        "are capped here (a fall costs −1).",
    )
    kind: Literal["steps", "uniform"] = Field(
        "steps",
        description="Training floors' kind (docs/model.md, Terrain): 'steps', each foothold's "
        "height changes from the last by d in [low, high] (the paper's floor); 'uniform', each "
        "foothold in [low, high] on its own.",
    )
    low: float = Field(-0.04, description="Training floors: lowest d (see kind), m.")
    high: float = Field(0.02, description="Training floors: highest d (see kind), m.")
    floors: Literal["fresh", "fixed"] = Field(
        "fresh",
        description="'fresh': a new floor every trial, judged on held-out floors; 'fixed': one "
        "floor (seed fixed_floor_seed) walked every trial, as the paper's Fig. 9 may show, "
        "judged on that floor.",
    )
    fixed_floor_seed: int = Field(
        0, ge=0, le=MAX_SEED, description="'fixed': the seed of the one floor (a terrain seed)."
    )
    rule_bases: Literal["shared", "per_phase", "per_phase_and_step"] = Field(
        "shared",
        description="'shared': one base of 81 rules acts at all three events (the paper); "
        "'per_phase': each phase has its own 81 rules, initialised by eq. 17 from that phase's "
        "own dynamics; 'per_phase_and_step': also one base per step of the trial (a step "
        "counter as an input, steps past the cap use the last). Beyond the paper.",
    )
    decisions: Literal["every_event", "per_step"] = Field(
        "every_event",
        description="'every_event': U chosen at C, M and F (the paper); 'per_step': U chosen "
        "at heel strike and held for the step, eq. 16 paid once a step. Beyond the paper.",
    )
    keep: Literal["last", "best"] = Field(
        "best",
        description="Which advantages the result keeps: 'last', those after the final trial "
        "(the paper); 'best', the best of eq. 17's start and every validate_every trials, by "
        "the greedy policy's mean steps on validation floors (fresh: validation_floors floors "
        "of the training kind and range from their own seed stream; fixed: the floor itself). "
        "Beyond the paper: training that erodes a good start keeps the start.",
    )
    validate_every: int = Field(10, ge=1, description="'best': trials between validations.")
    validation_floors: int = Field(
        10, ge=1, le=1000, description="'best', fresh floors: floors per validation."
    )
    trials: int = Field(100, ge=1, lt=10**6, description="Training trials.")
    steps_per_trial: int = Field(20, ge=1, le=10_000, description="Step cap of a trial.")
    learned_window: int = Field(20, ge=1, description="Trials of the moving average.")
    learned_success: float = Field(
        0.8,
        gt=0.0,
        le=1.0,
        description="Walking is learned at the first trial whose moving-average success rate "
        "(trials that walk the step cap) reaches this.",
    )
    seed: int = Field(
        0,
        ge=0,
        le=MAX_FLOOR_SEED,
        description="Seed of exploration and training floors (at most 998, so that training "
        "floors never meet the held-out ones).",
    )

    def output_values(self) -> list[np.ndarray]:
        """Table III's three action sets, in the learners' order (φ̄ hip, k hip, φ̄ knee)."""
        return [np.array(self.phi_hip), np.array(self.k_hip), np.array(self.phi_knee)]

    def widths(self) -> np.ndarray:
        """Each input's partition width, c2 − c1: eq. 16's error norm and the search's
        distance are scaled by it (one definition; the env used c2 once)."""
        c = np.array(self.centres, dtype=float)
        return c[:, 2] - c[:, 1]

    @model_validator(mode="after")
    def _floor_range(self) -> FALConfig:
        if self.low > self.high:
            raise ValueError(f"low ({self.low}) must not exceed high ({self.high})")
        if np.any(np.diff(self.rise_centres) <= 0) or not np.all(np.isfinite(self.rise_centres)):
            raise ValueError(f"rise_centres ({self.rise_centres}) must be finite and increasing")
        if self.inputs == "state_and_foothold" and self.variant != "focused":
            raise ValueError("inputs 'state_and_foothold' needs variant 'focused'")
        return self


def check_floor_ranges(ranges: dict[str, tuple[str, float, float]]) -> None:
    """ValueError for the first floor range [kind, low, high] with low > high, by its name."""
    for where, (kind, low, high) in ranges.items():
        if low > high:
            raise ValueError(f"{where} ({kind}): low ({low}) must not exceed high ({high})")


class EvaluateConfig(Strict):
    """Monte Carlo evaluation on held-out floors (seeds disjoint from training)."""

    terrains: int = Field(200, ge=1, le=10**6, description="Floors per floor range.")
    steps: int = Field(
        20, ge=1, le=100_000, description="Steps that count as success (at most 100,000)."
    )
    ranges: list[tuple[Literal["flat", "steps", "uniform"], float, float]] = Field(
        [
            ("flat", 0.0, 0.0),
            ("steps", -0.005, 0.005),
            ("steps", -0.01, 0.01),
            ("steps", -0.02, 0.02),
            ("steps", -0.04, 0.02),
            ("uniform", -0.005, 0.005),
            ("uniform", -0.01, 0.01),
            ("uniform", -0.02, 0.02),
            ("uniform", -0.04, 0.02),
        ],
        min_length=1,
        description="Floor ranges [kind, low, high] (kinds as terrain.kind, m); results name "
        "them kind_low_high, or 'flat'.",
    )
    baseline_rate_gain: float = Field(
        -0.5,
        description="Baseline: swing-hip equilibrium offset per rad/s of stance-rate "
        "error, rad·s/rad.",
    )
    baseline_angle_gain: float = Field(
        2.0,
        description="Baseline: swing-hip equilibrium offset per rad of stance-angle error "
        "(tuned with the rate gain on training-range floors, never the held-out ones).",
    )
    seed: int = Field(
        0, ge=0, le=MAX_FLOOR_SEED, description="Seed of the held-out floors (at most 998)."
    )

    @model_validator(mode="after")
    def _floor_ranges(self) -> EvaluateConfig:
        check_floor_ranges({f"ranges[{i}]": r for i, r in enumerate(self.ranges)})
        return self


class AnalyzeConfig(Strict):
    """Robustness of a gait or a policy, as the field measures it (pdwctl analyze)."""

    ranges: list[tuple[Literal["steps", "uniform"], float, float]] = Field(
        [("steps", -0.01, 0.01), ("steps", -0.02, 0.01), ("steps", -0.04, 0.02)],
        min_length=1,
        max_length=50,
        description="Stochastic floor ranges [kind, low, high] (m) of the mean first-passage "
        "time; named kind_low_high as in /evaluation.",
    )
    walks: int = Field(200, ge=1, le=100_000, description="Walks per floor range.")
    max_steps: int = Field(
        1000, ge=1, le=100_000, description="Step cap of a first-passage walk (censored)."
    )
    step_steps: int = Field(
        20, ge=1, le=10_000, description="Steps walked in all for a single step up or down."
    )
    bound_range: tuple[Literal["steps", "uniform"], float, float] = Field(
        ("steps", -0.04, 0.02),
        description="Floor range [kind, low, high] (m) of the search and trial bounds.",
    )
    bound_floors: int = Field(
        10, ge=0, le=10_000, description="Floors of the search and trial bounds (0: none)."
    )
    bound_steps: int = Field(20, ge=1, le=1000, description="Steps a bound's walk must reach.")
    trial_budget: int = Field(
        100, ge=1, le=100_000, description="Trials the trial bound may spend on a fixed floor."
    )
    trial_branch: int = Field(
        12,
        ge=1,
        le=10_000,
        description="Trial bound: offsets that may fall at a step before it backtracks (B).",
    )
    reactive_samples: int = Field(
        6, ge=1, le=1000, description="Search without foresight: next footholds sampled."
    )
    floors: Literal["held_out", "validation"] = Field(
        "held_out",
        description="Which floors: 'held_out', evaluate's (seeds from 1e9, the report's); "
        "'validation', the stream that choices are made on (seeds from 3e9).",
    )
    # deliberately as EvaluateConfig's seed and range check: analyze's held-out floors are
    # evaluate's (duplicates lists the pair)
    seed: int = Field(
        0, ge=0, le=MAX_FLOOR_SEED, description="'held_out': seed of the floors (as evaluate's)."
    )

    @model_validator(mode="after")
    def _floor_ranges(self) -> AnalyzeConfig:
        ranges = {f"ranges[{i}]": r for i, r in enumerate(self.ranges)}
        check_floor_ranges({**ranges, "bound_range": self.bound_range})
        return self


class JointCalibration(Strict):
    """MACCEPA calibration of one joint, as docs/protocol.md's CALIBRATION record carries it."""

    lever_b: float = Field(0.02, gt=0.0, le=0.065, description="Lever arm B, m.")
    lever_c: float = Field(0.06, gt=0.0, le=0.065, description="Lever arm C, m.")
    spring_constant: float = Field(1000.0, gt=0.0, le=65535, description="Spring constant, N/m.")
    drum_radius: float = Field(0.01, gt=0.0, le=0.065, description="Pretension drum radius, m.")
    equilibrium_offset: int = Field(1500, description="Equilibrium servo at 0 rad, µs.")
    equilibrium_gain: int = Field(600, description="Equilibrium servo gain, µs/rad.")
    pretension_offset: int = Field(1000, description="Pretension servo at 0 mm, µs.")
    pretension_gain: int = Field(50, description="Pretension servo gain, µs/mm.")
    pulse_min: int = Field(900, ge=0, description="Shortest servo pulse, µs.")
    pulse_max: int = Field(2100, ge=0, description="Longest servo pulse, µs.")


class DeployConfig(Strict):
    """What the robot's controller image needs beyond the policy."""

    hip0: JointCalibration = Field(JointCalibration(), description="Hip of leg 0.")
    hip1: JointCalibration = Field(JointCalibration(), description="Hip of leg 1.")
    knee0: JointCalibration = Field(JointCalibration(), description="Knee of leg 0.")
    knee1: JointCalibration = Field(JointCalibration(), description="Knee of leg 1.")


class Experiment(Strict):
    """A pdwctl experiment: a walker, its floor, how to simulate it, and what it does."""

    name: str = Field(
        pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$",
        description="Short name, used in result file names: letters, digits, '.', '_', '-' "
        "(no folders: results/<name>-<kind>.h5 stays under results/).",
    )
    description: str = Field("", description="What the experiment is, with its sources.")
    robot: RobotConfig = Field(RobotConfig(), description="The walker.")
    actuators: ActuatorConfig = Field(ActuatorConfig(), description="Actuator dampers.")
    contact: ContactConfig = Field(ContactConfig(), description="Contact rules.")
    terrain: TerrainConfig = Field(TerrainConfig(), description="The floor.")
    failure: FailureConfig = Field(FailureConfig(), description="Failure thresholds.")
    simulation: SimulationConfig = Field(SimulationConfig(), description="Integration settings.")
    initial: InitialConfig = Field(description="Initial state just after heel strike.")
    actions: ActionsConfig = Field(description="Per-phase actuator settings.")
    learn_gait: LearnGaitConfig = Field(LearnGaitConfig(), description="Gait learning (stage 1).")
    fal: FALConfig = Field(FALConfig(), description="Fuzzy advantage learning (stage 2).")
    evaluate: EvaluateConfig = Field(EvaluateConfig(), description="Evaluation.")
    analyze: AnalyzeConfig = Field(AnalyzeConfig(), description="Robustness analysis.")
    deploy: DeployConfig = Field(DeployConfig(), description="Controller image calibration.")

    @model_validator(mode="after")
    def _record_fits(self) -> Experiment:
        worst = self.simulation.steps * self.failure.step_time_limit * self.simulation.record_rate
        if worst > MAX_RECORD_SAMPLES:
            raise ValueError(
                f"simulation: steps × failure.step_time_limit × record_rate = {worst:.3g} samples "
                f"at worst, over {MAX_RECORD_SAMPLES:.0e} (about 240 bytes each): lower "
                "record_rate or steps"
            )
        return self

    def to_walker(self) -> WalkerParams:
        from .walker.params import WalkerParams

        r = self.robot
        legs = r.thigh.length + r.shin.length
        hmin = self.failure.hip_height_min
        return WalkerParams(
            trunk=r.trunk.to_link(),
            thigh=r.thigh.to_link(),
            shin=r.shin.to_link(),
            foot_mass=r.foot.mass,
            foot_radius=r.foot.radius,
            foot_half_angle=r.foot.half_angle,
            hip_mass=r.hip_mass,
            gravity=r.gravity,
            slope=self.terrain.slope,
            friction=self.contact.friction,
            damping_hip=self.actuators.hip_damping,
            damping_knee=self.actuators.knee_damping,
            knee_locked=r.knee == "locked",
            hip_height_min=0.5 * legs if hmin is None else hmin,
        )

    def engine(self, record_rate: float | None = None) -> Engine:
        """The physics of this experiment: its robot under its simulation settings, recording
        at ``record_rate`` Hz where given (the telemetry's 1 ms clock), else at
        ``simulation.record_rate``."""
        from .walker.engine import Engine

        engine = Engine(self.to_walker(), self.to_settings())
        return engine if record_rate is None else engine.recording_at(record_rate)

    def to_settings(self) -> SimSettings:
        from .walker.params import SimSettings

        s, f = self.simulation, self.failure
        return SimSettings(
            rtol=s.rtol,
            atol=s.atol,
            max_step=s.max_step,
            record_rate=s.record_rate,
            step_time_limit=f.step_time_limit,
            scuff=self.contact.scuff,
            knee_cap=self.contact.knee_cap,
            theta_limits=tuple((*p.theta1, *p.theta3) for p in (f.phase1, f.phase2, f.phase3)),
        )

    def to_yaml(self) -> str:
        """The resolved experiment, every default filled in."""
        return dump_yaml(self.model_dump(mode="json"))


def json_schema() -> str:
    return json.dumps(Experiment.model_json_schema(), indent=2, ensure_ascii=False) + "\n"


# --- loading -----------------------------------------------------------------------------------
def _marks(node: yaml.Node, path: tuple = ()) -> dict[tuple, tuple[int, int]]:
    """Line and column (1-based) of every key path in a composed YAML document."""
    out = {path: (node.start_mark.line + 1, node.start_mark.column + 1)}
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            sub = (*path, key.value)
            out.update(_marks(value, sub))
            # point at the key, where a reader looks for the field
            out[sub] = (key.start_mark.line + 1, key.start_mark.column + 1)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            out.update(_marks(item, (*path, i)))
    return out


def _duplicates(node: yaml.Node, source: str, path: tuple = ()) -> list[str]:
    """A key given twice in one mapping (YAML would silently keep the second): one line per
    repeat, naming both lines."""
    out: list[str] = []
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for key, value in node.value:
            name = ".".join(str(p) for p in (*path, key.value))
            line = key.start_mark.line + 1
            if key.value in seen:
                out.append(
                    f"{source}:{line}:{key.start_mark.column + 1}: {name}: given twice (lines "
                    f"{seen[key.value]} and {line}); keep one"
                )
            else:
                seen[key.value] = line
            out.extend(_duplicates(value, source, (*path, key.value)))
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            out.extend(_duplicates(item, source, (*path, i)))
    return out


def _where(marks: dict[tuple, tuple[int, int]], loc: tuple) -> tuple[int, int]:
    """The mark of the deepest existing prefix of a pydantic error location."""
    for n in range(len(loc), -1, -1):
        key = tuple(str(p) if not isinstance(p, int) else p for p in loc[:n])
        if key in marks:
            return marks[key]
    return (1, 1)


# libyaml's parser and emitter when PyYAML was built with them (its wheels are): the same
# documents, events and marks, 10-20x faster than the pure-Python ones, which a sweep pays for
# on every run (an experiment is parsed and dumped several times per run).
SafeDumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

# YAML 1.2's core schema (https://yaml.org/spec/1.2.2/#103-core-schema), not PyYAML's 1.1:
# true/false are the only booleans (not on, yes, y), numbers have no underscores, no
# sexagesimal (1:30) and no leading-zero octal (012 is twelve), 1e3 is a number, and no merge
# keys. Safe output (dump_yaml) quotes every string that either schema would read otherwise.
CORE_INT = r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"
CORE_RESOLVERS = (
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("tag:yaml.org,2002:int", CORE_INT, "-+0123456789"),
    (
        "tag:yaml.org,2002:float",
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
        "-+0123456789.",
    ),
)


def _core(base: type) -> type:
    """``base`` (a PyYAML safe loader) reading the core schema's plain scalars."""

    class Core(base):  # type: ignore[misc, valid-type]
        yaml_implicit_resolvers: ClassVar[dict] = {}

        def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
            text = self.construct_scalar(node)
            if not re.fullmatch(CORE_INT, text):
                raise yaml.constructor.ConstructorError(  # an explicit !!int on other text
                    None, None, f"!!int {text!r} is not an integer", node.start_mark
                )
            sign, digits = (-1, text[1:]) if text[0] == "-" else (1, text.lstrip("+"))
            base_ = 8 if digits.startswith("0o") else 16 if digits.startswith("0x") else 10
            return sign * int(digits[2:] if base_ != 10 else digits, base_)

    for tag, pattern, first in CORE_RESOLVERS:
        Core.add_implicit_resolver(tag, re.compile(pattern), list(first))
    Core.add_constructor("tag:yaml.org,2002:int", Core.construct_yaml_int)
    return Core


SafeLoader = _core(getattr(yaml, "CSafeLoader", yaml.SafeLoader))
PureSafeLoader = _core(yaml.SafeLoader)  # the pure-Python parser, for its messages


def dump_yaml(data: Any) -> str:
    """YAML text of plain data, keys in their order (a resolved experiment, a sweep file)."""
    return yaml.dump(data, Dumper=SafeDumper, sort_keys=False, allow_unicode=True)


def compose_yaml(text: str) -> yaml.Node | None:
    """The node tree of one YAML document (for the marks of its keys)."""
    return yaml.compose(text, Loader=SafeLoader)


MAX_ALIASES = 50  # an experiment needs few, if any; a billion-laughs file needs many
MAX_DEPTH = 64
MAX_NODES = 100_000  # nodes once aliases are expanded: an experiment has about a thousand
MAX_TEXT = 1_000_000  # characters of one YAML document (an experiment is about 3,000)


def _guard(text: str, source: str, loader: type = SafeLoader) -> None:
    """Refuse YAML that would expand or nest without bound, before composing it: the event
    stream is read once, in time linear in the text (aliases are not followed, but the size
    they would expand to is counted: an alias adds its anchor's whole node count)."""
    if len(text) > MAX_TEXT:
        raise ConfigError([f"{source}:1:1: yaml: longer than {MAX_TEXT:,} characters"])
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:  # a lone surrogate (bytes that were not UTF-8)
        line = text.count("\n", 0, exc.start) + 1
        raise ConfigError([f"{source}:{line}:1: yaml: not UTF-8 text ({exc.reason})"]) from None
    aliases, depth, open_anchors = 0, 0, []
    sizes: dict[str, int] = {}  # an anchor's node count, aliases in it expanded
    counts = [0]  # nodes so far in each open collection, the document's at the bottom
    for ev in yaml.parse(text, Loader=loader):
        where = f"{source}:{ev.start_mark.line + 1}:{ev.start_mark.column + 1}"
        if isinstance(ev, yaml.AliasEvent):
            aliases += 1
            if ev.anchor in open_anchors:
                raise ConfigError([f"{where}: yaml: alias *{ev.anchor} refers to itself"])
            if aliases > MAX_ALIASES:
                raise ConfigError([f"{where}: yaml: more than {MAX_ALIASES} aliases"])
            counts[-1] += sizes.get(ev.anchor, 1)
        elif isinstance(ev, yaml.ScalarEvent):
            counts[-1] += 1
            if ev.anchor:
                sizes[ev.anchor] = 1
        elif isinstance(ev, yaml.CollectionStartEvent):
            depth += 1
            open_anchors.append(ev.anchor)
            counts.append(1)
            if depth > MAX_DEPTH:
                raise ConfigError([f"{where}: yaml: nested deeper than {MAX_DEPTH} levels"])
        elif isinstance(ev, yaml.CollectionEndEvent):
            depth -= 1
            anchor, size = open_anchors.pop(), counts.pop()
            if anchor:
                sizes[anchor] = size
            counts[-1] += size
        if counts[-1] > MAX_NODES or sum(counts) > MAX_NODES:
            raise ConfigError(
                [f"{where}: yaml: expands to more than {MAX_NODES:,} nodes (aliases included)"]
            )


def _compose(text: str, source: str, loader: type) -> tuple[Any, yaml.Node | None]:
    """The guarded document: its data and its node tree, composed once (the data is
    constructed from the very nodes that give the marks)."""
    _guard(text, source, loader)
    reader = loader(text)
    try:
        node = reader.get_single_node()
        if node is None:
            return None, None
        try:
            return reader.construct_document(node), node
        except yaml.YAMLError:
            raise
        except Exception as exc:  # an explicit tag's constructor on text it cannot read
            raise yaml.constructor.ConstructorError(  # (!!float x, !!timestamp 1x, ...)
                None, None, f"a tagged value cannot be read ({exc})", node.start_mark
            ) from None
    finally:
        reader.dispose()


def read_value(text: str, source: str) -> Any:
    """One YAML value (a ``--set`` value), read as files are: the core schema, the same
    guards; ConfigError of one line naming ``source``."""
    try:
        data, _ = _compose(text, source, SafeLoader)
    except yaml.MarkedYAMLError as exc:
        raise ConfigError([f"{source}: not a YAML value ({exc.problem or 'unreadable'})"]) from None
    except yaml.YAMLError:
        raise ConfigError([f"{source}: not a YAML value"]) from None
    except ConfigError as exc:  # the guard's: its position is within the value
        raise ConfigError([f"{source}: {exc.problems[0].split(': ', 1)[-1]}"]) from None
    return data


def read_yaml(text: str, source: str, what: str = "experiment") -> tuple[dict, dict]:
    """A YAML mapping and the ``line, column`` of each key path, read safely: bounded
    aliases and nesting, no duplicate keys; ConfigError with ``file:line:column`` lines.
    Experiments and sweep files both come through here."""
    try:
        try:
            data, node = _compose(text, source, SafeLoader)
        except yaml.YAMLError:
            # A broken document is read again by the pure-Python parser, for its messages:
            # libyaml's are terser, and it gives up on deep nesting before the guard can say why.
            data, node = _compose(text, source, PureSafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        raise ConfigError([f"{source}:{line}:{col}: yaml: {exc.problem or exc}"]) from None
    except yaml.YAMLError as exc:
        raise ConfigError([f"{source}:1:1: yaml: {exc}"]) from None
    if not isinstance(data, dict):
        raise ConfigError([f"{source}:1:1: (root): expected a mapping of {what} fields"])
    repeated = _duplicates(node, source)
    if repeated:
        raise ConfigError(repeated)
    return data, _marks(node)


def validation_problems(exc: ValidationError, marks: dict, source: str) -> list[str]:
    """pydantic's errors as ``file:line:column: field: message`` lines."""
    problems = []
    for err in exc.errors():
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function")))
        line, col = _where(marks, loc)
        field = ".".join(str(p) for p in loc) or "(root)"
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown field (not in the schema; see `pdwctl schema`)"
        elif err["type"] == "missing":
            msg = "required field is missing"
        problems.append(f"{source}:{line}:{col}: {field}: {msg}")
    return problems


def parse_experiment(text: str, source: str = "<string>") -> Experiment:
    """Validate an experiment's YAML text; raise ConfigError with one line per problem."""
    data, marks = read_yaml(text, source)
    if isinstance(data, dict) and {"experiment", "command", "axes"} <= data.keys():
        raise ConfigError(  # rather than a dozen missing and unknown fields
            [
                f"{source}: a sweep file (experiment, command, axes), not an experiment: "
                f"`pdwctl sweep {source}` runs it"
            ]
        )
    try:
        return Experiment.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(validation_problems(exc, marks, source)) from None


def load_calibration(path: Path) -> DeployConfig:
    """A deploy section (the joints' calibration) from a YAML file: a whole experiment's
    ``deploy:``, or the section alone; read as safely as an experiment."""
    data, marks = read_yaml(read_text(path, "calibration"), str(path), "deploy")
    if isinstance(data.get("deploy"), dict):
        data = data["deploy"]
        marks = {k[1:]: v for k, v in marks.items() if k[:1] == ("deploy",)}
    try:
        return DeployConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(validation_problems(exc, marks, str(path))) from None


def bundled_experiment(name: str) -> Path:
    """A bundled experiment's file by its name (``paper-flat``)."""
    from . import bundled

    return bundled.experiment(name)


def resolve_experiment(path: str | Path) -> Path:
    """An experiment file by its path, or, when no such file exists and the argument is a bare
    name, the bundled experiment of that name (``pdwctl simulate paper-flat``)."""
    from . import bundled

    p = Path(path)
    if p.exists() or p.parent != Path(".") or p.suffix in (".yaml", ".yml"):
        return p
    if bundled.experiment(str(p)).is_file():
        return bundled.experiment(str(p))
    names = ", ".join(bundled.experiment_names())
    raise ConfigError(
        [
            f"{p}: cannot read the experiment: no such file, and no bundled experiment of that "
            f"name (bundled: {names})"
        ]
    )


def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment file (or a bundled experiment by its name)."""
    p = resolve_experiment(path)
    return parse_experiment(read_text(p, "the experiment"), str(p))


def read_text(path: Path, what: str) -> str:
    """A config file's UTF-8 text; ConfigError ``<path>: cannot read <what>: <why>``. Only
    a regular file of at most MAX_TEXT bytes is read (a FIFO would block, /dev/zero never
    ends)."""
    import os
    import stat

    try:
        mode = os.stat(path).st_mode
        if stat.S_ISDIR(mode):
            raise ConfigError([f"{path}: cannot read {what}: is a folder"])
        if not stat.S_ISREG(mode):
            raise ConfigError([f"{path}: cannot read {what}: not a regular file"])
        with open(path, "rb") as fh:
            data = fh.read(MAX_TEXT + 1)
        if len(data) > MAX_TEXT:
            raise ConfigError([f"{path}: cannot read {what}: larger than {MAX_TEXT:,} bytes"])
        return data.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError([f"{path}: cannot read {what}: no such file"]) from None
    except UnicodeDecodeError as exc:
        raise ConfigError([f"{path}: cannot read {what}: not UTF-8 text ({exc.reason})"]) from None
    except OSError as exc:
        raise ConfigError([f"{path}: cannot read {what}: {exc.strerror or exc}"]) from None


def apply_overrides(
    exp: Experiment, overrides: dict[str, Any], where: dict[str, str] | None = None
) -> Experiment:
    """A copy with dotted-path fields replaced, validated again (sweeps, CLI options).

    Raises ConfigError with one line per problem, ``where[dotted]: dotted: message`` (``where``
    names each override's origin, e.g. a sweep file's ``file:line:column``).
    """
    where = where or {}
    data = exp.model_dump(mode="json")
    problems = []
    for dotted, value in overrides.items():
        node: Any = data
        keys = dotted.split(".")
        origin = where.get(dotted, "override")
        for depth, k in enumerate(keys):
            if not isinstance(node, dict) or k not in node:
                known = ", ".join(node) if isinstance(node, dict) else "(not a mapping)"
                at = ".".join(keys[: depth + 1])
                problems.append(f"{origin}: {dotted}: no experiment field {at} (there: {known})")
                break
            if depth == len(keys) - 1:
                node[k] = value
            else:
                node = node[k]
    if problems:
        raise ConfigError(problems)
    try:
        return Experiment.model_validate(data)
    except ValidationError as exc:
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"] if not str(p).startswith("function"))
            default = next(iter(overrides)) if overrides else loc
            dotted = next((d for d in overrides if loc == d or loc.startswith(d + ".")), default)
            value = overrides.get(dotted, "")
            msg = err["msg"].removeprefix("Value error, ")
            problems.append(
                f"{where.get(dotted, 'override')}: {loc or dotted}: {msg} (value {value!r})"
            )
        raise ConfigError(problems) from None
