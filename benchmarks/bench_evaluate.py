"""Wall time of `evaluate` on the paper's experiment (its 9 floor ranges × 200 held-out
floors, the open loop, the baseline and a FAL policy), in process, on one core, beside the
compiled step of the target gait.

Run: python benchmarks/bench_evaluate.py GAIT   (GAIT: a learn-gait or find-gait file)
The FAL policy is trained here (20 trials, seed 0), so the figure depends on nothing else.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pdwctl import results
from pdwctl.config import apply_overrides, load_experiment
from pdwctl.evaluate import evaluate
from pdwctl.learning.train_fal import FALWalker, train_fal
from pdwctl.policy.target import target_from


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", help="the target gait (a learn-gait or find-gait file)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    target = target_from(results.read_gait(args.gait))
    exp = load_experiment("paper-uneven")
    run = train_fal(apply_overrides(exp, {"fal.trials": 20}), target, 0)
    walker = FALWalker(exp, target, 0)
    fal = {
        "w": run.w,
        "values": [lr.values for lr in walker.fal.learners],
        "centres": walker.centres,
    }
    small = apply_overrides(exp, {"evaluate.terrains": 2})
    evaluate(small, target, fal)  # compile / load the cache
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        out = evaluate(exp, target, fal)
        times.append(time.perf_counter() - t0)
    steps = sum(int(np.sum(c["steps"])) for r in out.values() for c in r.values())
    walks = sum(len(c["steps"]) for r in out.values() for c in r.values())
    engine = exp.engine()
    y, par = engine.start(target.fixed_point)
    engine.step(y, 0.0, par.copy(), target.actions, np.zeros(3))
    step_times = []
    for _ in range(200):
        y, par = engine.start(target.fixed_point)
        t0 = time.perf_counter()
        engine.step(y, 0.0, par, target.actions, np.zeros(3))
        step_times.append(time.perf_counter() - t0)
    step = float(np.median(step_times))
    best = min(times)
    print(
        f"evaluate: {walks} walks, {steps} steps walked, best of {args.repeat} {best:.2f} s "
        f"(median {np.median(times):.2f} s); {best / steps * 1e6:.0f} µs per walked step, "
        f"{best / steps / step:.1f}x the compiled step ({step * 1e6:.0f} µs)"
    )


if __name__ == "__main__":
    main()
