"""FAL trained on fresh floors of one range, judged on validation floors of several ranges:
the harness behind the README's "Easy floors" and `fal.keep` figures (issue 12). Never the
held-out floors: those are reproduce's.

Validation floors here are seeds 2,000,000,700 + j, j < --floors, of each range. Each
setting is a JSON object of experiment overrides; "init_only": true judges eq. 17's start
without any trial (the paper's variant); '{"fal.variant": "focused"}' is the default
learner (paper-uneven pins the paper's). Run:

    pdwctl learn-gait paper-flat --seed 0 -o results/paper-flat-learn-gait.h5
    python examples/fal_generalisation.py results/paper-flat-learn-gait.h5 \
        '{}' '{"fal.keep": "last"}' '{"fal.kind": "uniform", "fal.keep": "last"}' \
        '{"init_only": true}' '{"fal.low": -0.01, "fal.high": 0.01}'
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from pdwctl import results
from pdwctl.config import apply_overrides, load_experiment
from pdwctl.learning.train_fal import FALWalker, greedy_controller, train_fal
from pdwctl.policy.target import target_from
from pdwctl.walker.engine import simulate
from pdwctl.walker.terrain import Terrain

RANGES = [
    ("steps", -0.005, 0.005),
    ("steps", -0.01, 0.01),
    ("steps", -0.04, 0.02),
    ("uniform", -0.005, 0.005),
    ("uniform", -0.01, 0.01),
]
VALIDATION_SEED_BASE = 2_000_000_700


def one(job: tuple[str, dict, int, int]) -> list[float]:
    """Train one seed (or not), then its greedy policy's success rate on every range."""
    gait, setting, seed, n = job
    setting = dict(setting)
    init_only = setting.pop("init_only", False)
    target = target_from(results.read_gait(gait))
    exp = apply_overrides(load_experiment("paper-uneven"), setting)
    walker = FALWalker(exp, target, seed)
    run = None
    if init_only:
        walker.initialise()
        w = [lr.w_ for lr in walker.fal.learners]
    else:
        run = train_fal(exp, target, seed)
        w = run.w
    if run is not None and run.policy is not None:  # fal.variant 'focused'
        policy = run.policy.controller(walker.engine)
    else:
        values = [lr.values for lr in walker.fal.learners]
        policy = greedy_controller(w, values, walker.centres, target, exp.fal)
    rates = []
    for kind, low, high in RANGES:
        walked = [
            simulate(
                walker.engine,
                policy,
                target.fixed_point,
                Terrain(kind=kind, low=low, high=high, seed=VALIDATION_SEED_BASE + j),
                20,
                record=False,
            ).steps
            >= 20
            for j in range(n)
        ]
        rates.append(float(np.mean(walked)))
    return rates


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", help="the target gait (a learn-gait file)")
    ap.add_argument("settings", nargs="+", help="JSON objects of experiment overrides")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--floors", type=int, default=30, help="validation floors per range")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    head = " | ".join(f"{k} {lo * 100:+g}/{hi * 100:+g} cm" for k, lo, hi in RANGES)
    print(f"| setting | {head} |")
    print("| --- |" + " --- |" * len(RANGES))
    with ProcessPoolExecutor(args.workers) as pool:
        for text in args.settings:
            setting = json.loads(text)
            seeds = 1 if setting.get("init_only") else args.seeds
            jobs = [(args.gait, setting, s, args.floors) for s in range(seeds)]
            res = np.array(list(pool.map(one, jobs)))
            cells = [" / ".join(f"{x:.0%}" for x in res[:, i]) for i in range(len(RANGES))]
            print(f"| {text} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
