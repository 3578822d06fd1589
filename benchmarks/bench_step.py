"""Median wall time per walking step, one core, on the step map at the default accuracy.

Run: python benchmarks/bench_step.py [--repeat N]
It walks each experiment's gait (its fixed point, so every step is the same work) and times
each compiled step; it also reports the step map's accuracy against a run at 100× tighter
tolerances, so the speed is quoted at a known accuracy.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from pdwctl.analysis import find_gait, step_map
from pdwctl.config import load_experiment
from pdwctl.walker.engine import Engine
from pdwctl.walker.params import SimSettings

HERE = Path(__file__).resolve().parent.parent / "experiments"


def bench(name: str, repeat: int, tol: tuple[float, float] | None) -> None:
    exp = load_experiment(HERE / f"{name}.yaml")
    settings = exp.to_settings()
    if tol:
        settings = SimSettings(**{**settings.__dict__, "rtol": tol[0], "atol": tol[1]})
    engine = Engine(exp.to_walker(), settings)
    actions = exp.actions.array()
    gait = find_gait(engine, actions, exp.initial.section())
    s = gait.fixed_point
    times = []
    for _ in range(repeat):
        y, par = engine.start(s)
        t0 = time.perf_counter()
        res = engine.step(y, 0.0, par, actions, np.zeros(3))
        times.append(time.perf_counter() - t0)
        assert res.code == 0, res.failure
    tight = Engine(
        exp.to_walker(),
        SimSettings(**{**engine.settings.__dict__, "rtol": 1e-13, "atol": 1e-14}),
    )
    a, _ = step_map(engine, actions, s)
    b, _ = step_map(tight, actions, s)
    err = float(np.max(np.abs(a - b)))
    med = np.median(times) * 1e6
    q1, q3 = np.percentile(times, [25, 75]) * 1e6
    print(
        f"{name:14s} median {med:8.1f} µs/step  (IQR {q1:.1f}–{q3:.1f})  "
        f"step-map error {err:.1e}  rtol {engine.settings.rtol:g}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=300)
    args = ap.parse_args()
    print(f"pid {os.getpid()}, {os.cpu_count()} cpus; one core used")
    for label, tol in (("experiment defaults", None), ("rtol 1e-9, atol 1e-10", (1e-9, 1e-10))):
        print(f"-- {label}")
        for name in ("paper-flat", "compass-gait", "kneed-walker"):
            bench(name, args.repeat, tol)


if __name__ == "__main__":
    main()
