"""FAL on one fixed floor, over validation floors: the harness behind the README's "Levers
tried" table (issue 12). Never the held-out floors: those are reproduce's.

Validation floors are `steps` −4/+2 cm floors of seeds 2,000,000,000 + k; the README's table
used k = 0, 2, 3, 4, 5, 6 (the first six of 0–11 that the depth-first search walks). Each
setting is a JSON object of experiment overrides. Run:

    pdwctl learn-gait paper-flat --seed 0 -o results/paper-flat-learn-gait.h5
    python examples/fal_levers.py results/paper-flat-learn-gait.h5 \
        '{}' '{"fal.rule_bases": "per_phase"}'
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from pdwctl import results
from pdwctl.config import apply_overrides, load_experiment
from pdwctl.learning.train_fal import greedy_walk, train_fal
from pdwctl.policy.target import target_from

VALIDATION_SEED_BASE = 2_000_000_000


def one(job: tuple[str, dict, int, int]) -> tuple[int, int | None]:
    """Train on floor k with one seed; (greedy steps on that floor, learned_at)."""
    gait, over, k, seed = job
    target = target_from(results.read_gait(gait))
    fixed = {"fal.floors": "fixed", "fal.fixed_floor_seed": VALIDATION_SEED_BASE + k}
    exp = apply_overrides(load_experiment("paper-uneven"), {**fixed, **over})
    run = train_fal(exp, target, seed)
    walk = greedy_walk(exp, target, run)  # either variant's greedy policy, on that floor
    return walk.steps, run.learned_at


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", type=Path, help="the target gait (a learn-gait file)")
    ap.add_argument("settings", nargs="+", help="JSON objects of experiment overrides")
    ap.add_argument("--floors", default="0,2,3,4,5,6", help="validation floors k")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    floors = [int(k) for k in args.floors.split(",")]
    print("| setting | greedy walks 20 steps | greedy mean steps | learned |")
    print("| --- | --- | --- | --- |")
    with ProcessPoolExecutor(args.workers) as pool:
        for text in args.settings:
            over = json.loads(text)
            jobs = [(str(args.gait), over, k, s) for k in floors for s in range(args.seeds)]
            res = list(pool.map(one, jobs))
            steps = np.array([r[0] for r in res])
            learned = sum(r[1] is not None for r in res)
            print(
                f"| {text} | {np.sum(steps >= 20)}/{steps.size} | {steps.mean():.1f} | "
                f"{learned}/{steps.size} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
