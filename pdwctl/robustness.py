"""How robust a gait, or a gait with a controller, is to uneven floor: the field's measures.

- **Gait sensitivity norm** (Hobbelen and Wisse 2007). Linearise the step map about the
  controller's flat-floor fixed point s* with the next foothold's height change e as the
  disturbance, and take a gait indicator g (here the step time, their choice for floor
  disturbances):

      s_{k+1} − s* = A (s_k − s*) + B e_k,      g_k − g* = C (s_k − s*) + D e_k.

  The norm is the 2-norm of the indicator's response to one unit disturbance e_0 = 1,
  GSN = sqrt(Σ_k (g_k − g*)²) = sqrt(D² + Σ_{k≥1} (C A^{k−1} B)²), in s/m; it is infinite when
  the gait is unstable. A, B, C, D come from central differences of the real step map.
- **Largest single step** down and up that the controller survives: one change of floor
  level d between footholds 0 and 1, the floor flat at the new level after it, ``steps``
  further steps walked; the largest |d| with every smaller step on a 1 mm grid survived.
- **Mean first-passage time** (Byl and Tedrake 2009): the expected number of steps until a
  fall on a stochastic floor, the step that falls counted (a constant fall probability p per
  step gives 1/p). Estimated from walks capped at ``max_steps`` (censored), by maximum
  likelihood for a constant per-step fall rate: steps attempted over falls. The 95 %
  interval is Clopper and Pearson's on that rate, inverted. A walk starts at s*, so the
  first steps are safer than the metastable distribution's; with walks of hundreds of steps
  that start matters little.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .walker import hybrid as hy
from .walker.engine import Engine, Stepper, simulate
from .walker.terrain import FloorRange, Terrain

Controller = Any  # (3, 6) per-phase actions (open loop) or a walker.engine.Policy


def _action(controller: Controller, st: Stepper) -> np.ndarray:
    if callable(controller):
        return controller(st.step, st.phase, st.y, st.ground())
    return controller[st.phase - 1]


def one_step(
    engine: Engine, controller: Controller, section: np.ndarray, rise: float = 0.0
) -> tuple[np.ndarray, float] | None:
    """One step from a post-heel-strike ``section`` on footholds (0, 0, ``rise``): the next
    section and the step's duration (s), or None if it fails."""
    st = Stepper(engine, section, np.array([0.0, 0.0, rise, rise]))
    for _ in range(3):
        if st.advance(_action(controller, st)) != hy.OK:
            return None
        if st.step == 1:
            break
    if st.step != 1:
        return None
    return st.post_heel[-1], float(st.t_step)


def walk_heights(
    engine: Engine, controller: Controller, section: np.ndarray, heights: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """Walk the footholds ``heights`` (−1, 0, 1, …, n) from ``section``: the post-heel-strike
    sections (k + 1, 4), each step's duration (k,), and the steps completed k."""
    n = heights.size - 2
    st = Stepper(engine, section, heights)
    times = []
    last = 0.0
    while st.step < n:
        step = st.step
        if st.advance(_action(controller, st)) != hy.OK:
            break
        if st.step != step:
            times.append(st.t_step - last)
            last = st.t_step
    return np.array(st.post_heel), np.array(times), st.step


def settle(
    engine: Engine, controller: Controller, start: np.ndarray, tol: float = 1e-10
) -> np.ndarray | None:
    """The controller's flat-floor fixed point: Newton's method on P(s) − s from ``start``
    (for open loop the gait's own fixed point), None where it finds none."""
    s = np.asarray(start, dtype=float).copy()
    for _ in range(40):
        nxt = one_step(engine, controller, s)
        if nxt is None:
            return None
        r = nxt[0] - s
        if np.max(np.abs(r)) < tol:
            return s
        jac = _jacobian(lambda x: one_step(engine, controller, x), s, 1e-6)
        if jac is None:
            return None
        try:
            ds = np.linalg.lstsq(jac[0] - np.eye(4), -r, rcond=None)[0]
        except np.linalg.LinAlgError:
            return None
        s = s + ds
    return None


def _jacobian(
    f: Callable[[np.ndarray], tuple[np.ndarray, float] | None], s: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Central differences of (section, duration) = f(s): ∂section/∂s (4, 4), ∂T/∂s (4,)."""
    a, c = np.zeros((4, 4)), np.zeros(4)
    for i in range(4):
        ds = np.zeros(4)
        ds[i] = h
        hi, lo = f(s + ds), f(s - ds)
        if hi is None or lo is None:
            return None
        a[:, i] = (hi[0] - lo[0]) / (2 * h)
        c[i] = (hi[1] - lo[1]) / (2 * h)
    return a, c


@dataclass(frozen=True)
class Sensitivity:
    """The linearised step map about s* with the floor as disturbance, and its GSN."""

    fixed_point: np.ndarray  # (4,) s* of the controller on flat floor
    a: np.ndarray  # (4, 4) ∂s_{k+1}/∂s_k
    b: np.ndarray  # (4,) ∂s_{k+1}/∂e, per m of the next foothold's rise
    c: np.ndarray  # (4,) ∂T_k/∂s_k, s per unit of state
    d: float  # ∂T_k/∂e, s/m
    step_time: float  # T* at s*, s

    @property
    def multipliers(self) -> np.ndarray:
        return np.linalg.eigvals(self.a)

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)

    def response(self, steps: int) -> np.ndarray:
        """The linear step-time response g_k − g* (k = 0 … steps − 1) to e_0 = 1 m."""
        out = np.zeros(steps)
        out[0] = self.d
        x = self.b.copy()
        for k in range(1, steps):
            out[k] = self.c @ x
            x = self.a @ x
        return out

    @property
    def norm(self) -> float:
        """GSN = sqrt(D² + Bᵀ W B), W = Σ_j (Aᵀ)^j Cᵀ C A^j (a discrete Lyapunov equation)."""
        if not self.stable:
            return math.inf
        from scipy.linalg import solve_discrete_lyapunov

        w = solve_discrete_lyapunov(self.a.T, np.outer(self.c, self.c))
        return float(math.sqrt(self.d**2 + max(float(self.b @ w @ self.b), 0.0)))


def sensitivity(
    engine: Engine,
    controller: Controller,
    start: np.ndarray,
    state_step: float = 1e-6,
    rise_step: float = 1e-5,
) -> Sensitivity | None:
    """Linearise the controller's step map about its flat-floor fixed point (None: none)."""
    s = settle(engine, controller, start)
    if s is None:
        return None
    base = one_step(engine, controller, s)
    ac = _jacobian(lambda x: one_step(engine, controller, x), s, state_step)
    up = one_step(engine, controller, s, rise_step)
    down = one_step(engine, controller, s, -rise_step)
    if base is None or ac is None or up is None or down is None:
        return None
    b = (up[0] - down[0]) / (2 * rise_step)
    d = (up[1] - down[1]) / (2 * rise_step)
    return Sensitivity(s, ac[0], b, ac[1], float(d), base[1])


def survives_step(
    engine: Engine, controller: Controller, start: np.ndarray, rise: float, steps: int
) -> bool:
    """Does a walk from ``start`` survive one change of floor level ``rise`` (m) after its
    first step, and ``steps`` steps in all?"""
    h = np.zeros(steps + 2)
    h[2:] = rise
    return walk_heights(engine, controller, start, h)[2] >= steps


def largest_step(
    engine: Engine,
    controller: Controller,
    start: np.ndarray,
    sign: float,
    steps: int = 20,
    grid: float = 0.001,
    limit: float = 0.15,
    tol: float = 1e-4,
) -> float:
    """The largest single step (m, ≥ 0) down (``sign`` −1) or up (+1) with every smaller
    one on the ``grid`` survived, refined by bisection to ``tol``."""
    return step_bracket(engine, controller, start, sign, steps, grid, limit, tol)[0]


def step_bracket(
    engine: Engine,
    controller: Controller,
    start: np.ndarray,
    sign: float,
    steps: int,
    grid: float,
    limit: float,
    tol: float,
) -> tuple[float, float]:
    """``largest_step``'s bracket (survived, failed); failed is ∞ past ``limit``."""
    ok, d = 0.0, grid
    while d <= limit + 1e-12:
        if not survives_step(engine, controller, start, sign * d, steps):
            break
        ok, d = d, d + grid
    else:
        return ok, math.inf
    bad = d
    while bad - ok > tol:
        mid = 0.5 * (ok + bad)
        if survives_step(engine, controller, start, sign * mid, steps):
            ok = mid
        else:
            bad = mid
    return ok, bad


@dataclass(frozen=True)
class FirstPassage:
    """Mean first-passage time (steps to a fall, the falling step counted) from capped walks."""

    mean: float  # steps; ∞ when no walk fell
    ci: tuple[float, float]  # 95 %
    walks: int
    falls: int
    attempted: int  # steps attempted over all walks (a fall's step counted)
    max_steps: int


def first_passage(
    steps: Sequence[int] | np.ndarray, fell: Sequence[bool] | np.ndarray, max_steps: int
) -> FirstPassage:
    """Byl and Tedrake's MFPT from walks that completed ``steps`` and ``fell`` (else were
    stopped at ``max_steps``): 1/p̂ with p̂ = falls / steps attempted, the maximum-likelihood
    per-step fall rate of censored geometric walks; 95 % Clopper–Pearson on p, inverted."""
    from scipy.stats import beta

    steps = np.asarray(steps, dtype=np.int64)
    fell = np.asarray(fell, dtype=bool)
    falls = int(fell.sum())
    attempted = int(steps.sum() + falls)
    if attempted == 0:
        raise ValueError("no step was attempted")
    p_hi = float(beta.ppf(0.975, falls + 1, attempted - falls)) if falls < attempted else 1.0
    upper = math.inf if falls == 0 else attempted / falls
    lower_ci = 1.0 / p_hi
    if falls == 0:
        return FirstPassage(math.inf, (lower_ci, math.inf), steps.size, 0, attempted, max_steps)
    p_lo = float(beta.ppf(0.025, falls, attempted - falls + 1))
    return FirstPassage(upper, (lower_ci, 1.0 / p_lo), steps.size, falls, attempted, max_steps)


def passage_walks(
    engine: Engine,
    controller: Controller,
    start: np.ndarray,
    floors: list[Terrain],
    max_steps: int,
    stop: Callable[[], bool] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Walk each floor up to ``max_steps``: the steps completed and whether it fell."""
    steps, fell = [], []
    for floor in floors:
        walk = simulate(engine, controller, start, floor, max_steps, record=False)
        steps.append(min(walk.steps, max_steps))
        fell.append(bool(walk.failure) and walk.steps < max_steps)
        if stop is not None and stop():
            break
    return np.array(steps, dtype=np.int64), np.array(fell, dtype=bool)


# --- pdwctl analyze: every measure of a gait and its controllers, as jobs a pool can share


def analysis_floor(exp: Any, kind: str, low: float, high: float, i: int) -> Terrain:
    """Floor i of an analysis: evaluate's held-out stream or the validation stream
    (``analyze.floors``), of one kind and range."""
    from .evaluate import held_out_seed
    from .learning.train_fal import validation_seed

    cfg = exp.analyze
    seed = held_out_seed(cfg.seed, i) if cfg.floors == "held_out" else validation_seed(i)
    return Terrain(kind=kind, low=low, high=high, seed=seed)


def jobs(exp: Any, controller_names: Sequence[str]) -> list[tuple]:
    """The analysis as independent jobs: per controller its linearisation and single steps,
    per controller and floor range its first-passage walks, per bound floor its bounds."""
    cfg = exp.analyze
    # the longest jobs first, so that two workers finish together
    out: list[tuple] = [("bounds", k) for k in range(cfg.bound_floors)]
    out.extend(("gait", c) for c in controller_names)
    for kind, low, high in cfg.ranges:
        name = FloorRange(kind, low, high).name
        for c in controller_names:
            for lo in range(0, cfg.walks, PASSAGE_CHUNK):
                out.append(("passage", c, name, lo, min(cfg.walks, lo + PASSAGE_CHUNK)))
    return out


PASSAGE_CHUNK = 50  # first-passage walks per job: small enough for two workers to share


def run_job(exp: Any, target: Any, fal: dict[str, Any] | None, job: tuple) -> tuple[tuple, Any]:
    """One job of ``jobs`` (a pool task): its key and its result."""
    from .evaluate import controllers

    cfg = exp.analyze
    engine = exp.engine()
    start = target.fixed_point
    if job[0] == "gait":
        c = controllers(exp, target, fal)[job[1]]
        sen = sensitivity(engine, c, start)
        down = largest_step(engine, c, start, -1.0, cfg.step_steps)
        up = largest_step(engine, c, start, +1.0, cfg.step_steps)
        return job, {"sensitivity": sen, "step_down": down, "step_up": up}
    if job[0] == "passage":
        _, cname, name, lo, hi = job
        kind, low, high = next(r for r in cfg.ranges if FloorRange(*r).name == name)
        c = controllers(exp, target, fal)[cname]
        floors = [analysis_floor(exp, kind, low, high, i) for i in range(lo, hi)]
        return job, passage_walks(engine, c, start, floors, cfg.max_steps)
    from .search import StepSearch

    k = job[1]
    kind, low, high = cfg.bound_range
    floor = analysis_floor(exp, kind, low, high, k)
    heights = floor.footholds(cfg.bound_steps + 1)
    search = StepSearch(exp, target)
    n = cfg.bound_steps
    greedy = search.greedy(heights, n)
    reactive = search.without_foresight(
        heights, n, kind, low, high, np.random.default_rng(floor.seed), cfg.reactive_samples
    )
    trial = search.trial_bound(heights, n, cfg.trial_budget, cfg.trial_branch)
    return job, {"greedy": greedy, "reactive": reactive, "trial": trial}


def assemble(exp: Any, names: Sequence[str], done: dict[tuple, Any]) -> dict[str, Any]:
    """The jobs' results as docs/results.md's /robustness: per controller, then the bounds.
    A controller or range whose jobs are not all done is left out."""
    cfg = exp.analyze
    out: dict[str, Any] = {"controllers": {}, "bounds": None}
    for c in names:
        g = done.get(("gait", c))
        if g is None:
            continue
        entry: dict[str, Any] = {**g, "passage": {}}
        for r in cfg.ranges:
            name = FloorRange(*r).name
            parts = [
                done.get(("passage", c, name, lo, min(cfg.walks, lo + PASSAGE_CHUNK)))
                for lo in range(0, cfg.walks, PASSAGE_CHUNK)
            ]
            if any(p is None for p in parts):
                continue
            steps = np.concatenate([p[0] for p in parts])
            fell = np.concatenate([p[1] for p in parts])
            entry["passage"][name] = (first_passage(steps, fell, cfg.max_steps), steps, fell)
        out["controllers"][c] = entry
    bounds = [done.get(("bounds", k)) for k in range(cfg.bound_floors)]
    if cfg.bound_floors and all(b is not None for b in bounds):
        out["bounds"] = bounds
    return out


def analyze(
    exp: Any,
    target: Any,
    fal: dict[str, Any] | None,
    workers: int = 1,
    on_total: Callable[[int], None] | None = None,
    on_done: Callable[[tuple], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> tuple[dict[str, Any], int]:
    """Every measure of the gait ``target`` and its controllers (open loop, the baseline and,
    with a policy, FAL); on ``workers`` local processes. ``stop`` is asked after each job
    on one worker: True ends it with the jobs done; on a pool the interrupt contract
    (execution.gather) does the same. Returns ``assemble``'s table and the jobs left undone."""
    from .evaluate import controllers

    names = list(controllers(exp, target, fal))
    todo = jobs(exp, names)
    if on_total:
        on_total(len(todo))
    done: dict[tuple, Any] = {}
    if workers <= 1:
        for job in todo:
            key, res = run_job(exp, target, fal, job)
            done[key] = res
            if on_done:
                on_done(key)
            if stop is not None and stop():
                break
    else:  # the interrupt contract of execution.gather: queued jobs dropped at a stop
        from .execution import executor, gather

        def finished(_i: int, fut: Any) -> None:
            key, res = fut.result()
            done[key] = res
            if on_done:
                on_done(key)

        with executor(workers) as pool:
            gather(pool, [(run_job, (exp, target, fal, job)) for job in todo], finished)
    return assemble(exp, names, done), len(todo) - len(done)


# --- learn_gait.select: robust, the measures of each distinct gait on validation floors

SELECT_METRIC = (
    "walks of the greedy search with foresight over FAL's offsets on analyze.bound_floors "
    "validation floors of analyze.bound_range (20 steps each), then its mean steps reached, "
    "then the largest single step down survived open loop"
)


def gait_measures(exp: Any, target: Any) -> dict[str, float]:
    """A gait's robustness alone, on validation floors only (never the held-out ones): the
    GSN, the largest single steps, and the search-with-foresight bound (learn_gait.select)."""
    from .learning.train_fal import validation_seed
    from .search import StepSearch

    cfg = exp.analyze
    engine = exp.engine()
    s = target.fixed_point
    sen = sensitivity(engine, target.actions, s)
    kind, low, high = cfg.bound_range
    search = StepSearch(exp, target)
    reached = [
        search.greedy(
            Terrain(kind=kind, low=low, high=high, seed=validation_seed(k)).footholds(
                cfg.bound_steps + 1
            ),
            cfg.bound_steps,
        ).deepest
        for k in range(cfg.bound_floors)
    ]
    return {
        "gait_sensitivity_norm": math.nan if sen is None else sen.norm,
        "largest_step_down": largest_step(engine, target.actions, s, -1.0, cfg.step_steps),
        "largest_step_up": largest_step(engine, target.actions, s, +1.0, cfg.step_steps),
        "validation_walked": float(sum(n >= cfg.bound_steps for n in reached)),
        "validation_mean_steps": float(np.mean(reached)) if reached else 0.0,
    }


def robustness_key(m: dict[str, float]) -> tuple[float, float, float]:
    """learn_gait.select 'robust' takes the gait with the largest key (SELECT_METRIC)."""
    return (m["validation_walked"], m["validation_mean_steps"], m["largest_step_down"])


def same_gait(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    """Two certified gaits are one when their actions agree and their fixed points lie within
    1e-6 (Newton's tolerance): learn-gait seeds that settle onto the same gait."""
    return bool(
        np.array_equal(a["actions"], b["actions"])
        and np.allclose(a["fixed_point"], b["fixed_point"], rtol=0.0, atol=1e-6)
    )
