"""Wall time of train-fal, eq. 17 included, on one core: 100 trials of the paper's experiment
(fresh `steps` −4/+2 cm floors) and of fresh `steps` ±1 cm floors, where trials walk further,
each with `fal.keep` 'best' (the default, validations included) and 'last'.

Run: python benchmarks/bench_train_fal.py GAIT   (GAIT: a learn-gait or find-gait file)
The issue's budget: at most 10 s for 100 trials on one core.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pdwctl import results
from pdwctl.config import apply_overrides, load_experiment
from pdwctl.learning.train_fal import target_from, train_fal


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", help="the target gait (a learn-gait or find-gait file)")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    target = target_from(results.read_gait(args.gait))
    base = load_experiment("paper-uneven")
    train_fal(apply_overrides(base, {"fal.trials": 2}), target, 0)  # compile / load the cache
    print("| floors | keep | wall time per 100 trials (mean of seeds) | steps walked |")
    print("| --- | --- | --- | --- |")
    for label, floor in (
        ("steps −4/+2 cm", {}),
        ("steps ±1 cm", {"fal.low": -0.01, "fal.high": 0.01}),
    ):
        for keep in ("best", "last"):
            exp = apply_overrides(base, {**floor, "fal.keep": keep})
            times, steps = [], []
            for seed in range(args.seeds):
                t0 = time.perf_counter()
                run = train_fal(exp, target, seed)
                times.append(time.perf_counter() - t0)
                steps.append(int(np.sum(run.steps)))
            print(
                f"| {label} | {keep} | {np.mean(times):.2f} s (range {min(times):.2f}–"
                f"{max(times):.2f}) | {np.mean(steps):.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
