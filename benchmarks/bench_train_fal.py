"""Wall time of train-fal, eq. 17 included, on one core: 100 trials of the paper's experiment
(fresh `steps` −4/+2 cm floors) and of fresh `steps` ±1 cm floors, where trials walk further,
each variant: the paper's with `fal.keep` 'best' (the default, validations included) and
'last', and the focused one, on fresh floors and on one fixed floor; beside it, the
compiled step of the target gait on flat floor (`Engine.step`, the experiment's tolerances).
"per step" is the whole run's wall time over the training steps walked, eq. 17 included.

Run: python benchmarks/bench_train_fal.py GAIT   (GAIT: a learn-gait or find-gait file)
The issue's budget: at most 10 s for 100 trials on one core.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pdwctl import results
from pdwctl.config import Experiment, apply_overrides, load_experiment
from pdwctl.learning.train_fal import FALWalker, train_fal
from pdwctl.policy.target import TargetGait, target_from


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", help="the target gait (a learn-gait or find-gait file)")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    target = target_from(results.read_gait(args.gait))
    base = load_experiment("paper-uneven")
    train_fal(apply_overrides(base, {"fal.trials": 2}), target, 0)  # compile / load the cache
    step = compiled_step(base, target)
    t0 = time.perf_counter()
    FALWalker(base, target, 0).initialise()
    init = time.perf_counter() - t0
    print(f"compiled step of the target gait: {step * 1e6:.0f} µs; eq. 17 alone: {init:.2f} s")
    print(
        "| floors | variant | wall time per 100 trials (mean of seeds) | steps walked | per step |"
    )
    print("| --- | --- | --- | --- | --- |")
    fixed = {"fal.floors": "fixed", "fal.fixed_floor_seed": 1_000_000_000}
    per_step_bases = {**fixed, "fal.rule_bases": "per_phase_and_step"}
    for label, floor, variants in (
        ("steps −4/+2 cm", {}, ("best", "last", "focused")),
        ("steps ±1 cm", {"fal.low": -0.01, "fal.high": 0.01}, ("best", "last", "focused")),
        ("one fixed steps −4/+2 cm floor", per_step_bases, ("focused",)),
    ):
        for keep in variants:
            choice = (
                {"fal.variant": "focused"}
                if keep == "focused"
                else {"fal.variant": "paper", "fal.keep": keep}
            )
            exp = apply_overrides(base, {**floor, **choice})
            times, steps = [], []
            for seed in range(args.seeds):
                t0 = time.perf_counter()
                run = train_fal(exp, target, seed)
                times.append(time.perf_counter() - t0)
                steps.append(int(np.sum(run.steps)))
            per_step = np.sum(times) / np.sum(steps)
            name = "focused" if keep == "focused" else f"paper, keep {keep}"
            print(
                f"| {label} | {name} | {np.mean(times):.2f} s (range {min(times):.2f}–"
                f"{max(times):.2f}) | {np.mean(steps):.0f} | "
                f"{per_step * 1e6:.0f} µs ({per_step / step:.1f}×) |",
                flush=True,
            )


def compiled_step(exp: Experiment, target: TargetGait, n: int = 200) -> float:
    """Median wall time of one compiled step C → C of the target gait on flat floor."""
    engine = exp.engine()
    heights = np.zeros(3)
    times = []
    for _ in range(n):
        y, par = engine.start(target.fixed_point)
        t0 = time.perf_counter()
        engine.step(y, 0.0, par, target.actions, heights)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


if __name__ == "__main__":
    main()
