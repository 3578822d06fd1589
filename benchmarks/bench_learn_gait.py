"""Wall time of a 2,000-trial learn-gait run on one core.

Run: python benchmarks/bench_learn_gait.py
The fixed-point tolerance is made unreachable so that all 2,000 trials run (a normal run
stops at its first gait); trials therefore last as long as the learner manages to walk.

This VM's speed changes twice over from one minute to the next, so the compiled step is also
timed during the run: after every 100th trial, 10 steps from the experiment's initial state
(their time is left out of the run's). Each stretch of 100 trials is divided by the steps
timed right after it, and the median of those ratios is the same-moment figure.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pdwctl.config import Experiment, apply_overrides, load_experiment
from pdwctl.learning.gait import learn_gait
from pdwctl.walker.engine import Engine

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
    engine = exp.engine()
    compiled_step(exp, engine, 20)  # its first calls
    steps_in: list[int] = []  # steps walked in each stretch of 100 trials
    stretch: list[float] = []  # their wall time
    step_us: list[float] = []  # the compiled step timed right after each stretch
    aside = 0.0  # time spent timing the compiled step, left out of the run's
    mark = [time.perf_counter(), 0]

    def on_trial(i: int, _ret: float, steps: int, _success: bool) -> None:
        nonlocal aside
        mark[1] += steps
        if i % 100:
            return
        now = time.perf_counter()
        stretch.append(now - mark[0])
        steps_in.append(mark[1])
        step_us.append(compiled_step(exp, engine, 10) * 1e6)
        mark[0], mark[1] = time.perf_counter(), 0
        aside += mark[0] - now

    t0 = time.perf_counter()
    mark[0] = t0
    run = learn_gait(exp, 0, on_trial)
    dt = time.perf_counter() - t0 - aside
    steps = int(np.sum(run.steps))
    per_step = dt / max(steps, 1)
    ratios = [t / max(n, 1) * 1e6 / s for t, n, s in zip(stretch, steps_in, step_us, strict=True)]
    q1, med, q3 = np.percentile(ratios, [25, 50, 75])
    print(
        f"2000 trials, {steps} steps walked, {dt:.1f} s on one core "
        f"({dt / 2000 * 1e3:.2f} ms/trial, {per_step * 1e6:.0f} µs/step); "
        f"the compiled step during the run {np.median(step_us):.0f} µs "
        f"(fastest {min(step_us):.0f}, slowest {max(step_us):.0f}); a walked step "
        f"{med:.2f}x the compiled step timed beside it (quartiles {q1:.2f}-{q3:.2f}, "
        f"{len(ratios)} stretches of 100 trials); bar: 8 s and 1.3x"
    )


def compiled_step(exp: Experiment, engine: Engine, n: int) -> float:
    """Median wall time of one compiled step C → C from the experiment's initial state with
    its actions, at its own tolerances (what a trial's steps are made of)."""
    heights = np.zeros(3)
    actions = exp.actions.array()
    times = []
    for _ in range(n):
        y, par = engine.start(exp.initial.section())
        t0 = time.perf_counter()
        engine.step(y, 0.0, par, actions, heights)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


if __name__ == "__main__":
    main()
