"""Monte Carlo evaluation: controllers on the same held-out floors, over floor ranges.

Held-out floors use seeds EVAL_SEED_BASE + seed · 10⁶ + i, disjoint from every training
floor (train_fal's seeds are 10⁶ · (seed + 1) + trial < 10⁹ for seeds below 999).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import Experiment, parse_experiment
from .learning.train_fal import greedy_controller
from .policy.target import TargetGait, apply_offsets
from .walker import model as m
from .walker.engine import Engine, section_of, simulate
from .walker.record import cost_of_transport, expand, servo_work
from .walker.terrain import FloorRange, Terrain

EVAL_SEED_BASE = 1_000_000_000


def held_out_floors(kind: str, low: float, high: float, seed: int, n: int) -> list[Terrain]:
    """The evaluation's n held-out floors of one range (seeds disjoint from training)."""
    floors = FloorRange(kind, low, high)
    return [floors.floor(held_out_seed(seed, i)) for i in range(n)]


def held_out_seed(seed: int, i: int) -> int:
    """The terrain seed of held-out floor i of an evaluation with this seed (i < 10⁶)."""
    return EVAL_SEED_BASE + seed * 10**6 + i


def baseline_controller(
    target: TargetGait, rate_gain: float, angle_gain: float, limit: float = 1.2
) -> Callable:
    """A hand-tuned feedback on the swing hip's equilibrium alone:
    U = −(rate_gain · θ̇1 error + angle_gain · θ1 error), clipped to Table III's range."""

    def policy(step: int, phase: int, y: np.ndarray, ground: np.ndarray) -> np.ndarray:
        err = target.state[phase - 1] - section_of(y)
        u = -(rate_gain * err[2] + angle_gain * err[0])
        u = -limit if u < -limit else limit if u > limit else float(u)  # np.clip's, on a scalar
        return apply_offsets(target.actions[phase - 1], np.array([u, 0.0, 0.0]))

    return policy


@dataclass
class Score:
    steps: np.ndarray
    failures: list[str]
    distance: float
    duration: float
    positive_work: float
    weight: float
    required: int

    def summary(self) -> dict[str, Any]:
        n = self.steps.size
        ok = self.steps >= self.required
        mean = float(self.steps.mean())
        half = 1.96 * float(self.steps.std(ddof=1)) / np.sqrt(n) if n > 1 else 0.0
        return {
            "success_rate": float(ok.mean()),
            "mean_steps": mean,
            "mean_steps_ci": np.array([mean - half, mean + half]),
            "speed": self.distance / self.duration if self.duration > 0 else 0.0,
            "cost_of_transport": cost_of_transport(self.positive_work, self.weight, self.distance),
            "failure_counts": dict(Counter(f for f in self.failures if f)),
        }


def score(
    engine: Engine, policy: Any, target: TargetGait, floors: list[Terrain], required: int
) -> Score:
    """Walk every floor with one controller."""
    steps, fails = [], []
    dist = dur = work = 0.0
    y0, par0 = engine.start(target.fixed_point)
    x0 = m.full_state(y0, par0)[0][0]  # every walk starts at the same hip position
    for floor in floors:
        walk = simulate(engine, policy, target.fixed_point, floor, required, record=False)
        ex = expand(walk)
        steps.append(walk.steps)
        fails.append(walk.failure)
        pos, _ = servo_work(walk, ex)
        work += pos
        dur += walk.t_end
        if walk.ev_t.size:
            dist += float(ex.ev_q[-1, 0, 0] - x0)
    weight = engine.walker.weight
    return Score(np.array(steps), fails, dist, dur, work, weight, required)


def controllers(
    exp: Experiment, target: TargetGait, fal: dict[str, np.ndarray] | None
) -> dict[str, Any]:
    """The controllers compared: open loop (the gait's actions), the feedback baseline and,
    with a policy, FAL's greedy policy with its own rule bases and decision points."""
    cfg = exp.evaluate
    out: dict[str, Any] = {
        "open_loop": target.actions,
        "baseline": baseline_controller(target, cfg.baseline_rate_gain, cfg.baseline_angle_gain),
    }
    if fal is None:
        return out
    # the policy's own rule bases, decision points and partitions, as it was trained
    trained = fal.get("experiment") or (
        parse_experiment(fal["config_yaml"], "policy:config_yaml") if "config_yaml" in fal else exp
    )
    if fal.get("variant") == "focused":
        from .learning.focused import policy_of

        engine = exp.engine()
        out["fal"] = policy_of(fal, target, trained).controller(engine)
    else:
        out["fal"] = greedy_controller(fal["w"], fal["values"], fal["centres"], target, trained.fal)
    return out


def evaluate(
    exp: Experiment,
    target: TargetGait,
    fal: dict[str, np.ndarray] | None,
    on_done: Callable[[str, str], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> dict[str, dict[str, dict[str, Any]]]:
    """Per floor range and controller, the summary of docs/results.md's /evaluation. ``stop`` is
    asked after every (range, controller): True ends the evaluation with what is done (a
    range left out whole, or in part: the controllers it has)."""
    cfg = exp.evaluate
    engine = exp.engine()
    compared = controllers(exp, target, fal)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for kind, low, high in cfg.ranges:
        name = FloorRange(kind, low, high).name
        floors = held_out_floors(kind, low, high, cfg.seed, cfg.terrains)
        out[name] = {}
        for cname, policy in compared.items():
            s = score(engine, policy, target, floors, cfg.steps)
            out[name][cname] = {**s.summary(), "steps": s.steps, "failure": s.failures}
            if on_done:
                on_done(name, cname)
            if stop is not None and stop():
                return out
    return out
