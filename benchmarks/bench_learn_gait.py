"""Wall time of a 2,000-trial learn-gait run on one core.

Run: python benchmarks/bench_learn_gait.py
The fixed-point tolerance is made unreachable so that all 2,000 trials run (a normal run
stops at its first gait); trials therefore last as long as the learner manages to walk.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pdwctl.config import Experiment, apply_overrides, load_experiment
from pdwctl.learning.gait import learn_gait
from pdwctl.walker.simulate import Engine

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    exp = apply_overrides(
        load_experiment(ROOT / "experiments" / "paper-flat.yaml"),
        {
            "learn_gait.trials": 2000,
            "learn_gait.fixed_point.angle_tol": 1e-15,
            "learn_gait.fixed_point.rate_tol": 1e-15,
        },
    )
    learn_gait(apply_overrides(exp, {"learn_gait.trials": 5}), 0)  # compile / load the cache
    t0 = time.perf_counter()
    run = learn_gait(exp, 0)
    dt = time.perf_counter() - t0
    steps = int(np.sum(run.steps))
    per_step = dt / max(steps, 1)
    step = compiled_step(exp)
    print(
        f"2000 trials, {steps} steps walked, {dt:.1f} s on one core "
        f"({dt / 2000 * 1e3:.2f} ms/trial, {per_step * 1e6:.0f} µs/step, "
        f"{per_step / step:.2f}x the compiled step, {step * 1e6:.0f} µs; bar: 8 s and 1.3x)"
    )


def compiled_step(exp: Experiment, n: int = 200) -> float:
    """Median wall time of one compiled step C → C from the experiment's initial state with
    its actions, at its own tolerances (what a trial's steps are made of)."""
    engine = Engine(exp.to_walker(), exp.to_settings())
    heights = np.zeros(3)
    times = []
    for _ in range(n + 1):
        y, par = engine.start(exp.initial.section())
        t0 = time.perf_counter()
        engine.step(y, 0.0, par, exp.actions.array(), heights)
        times.append(time.perf_counter() - t0)
    return float(np.median(times[1:]))


if __name__ == "__main__":
    main()
