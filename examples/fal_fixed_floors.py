"""The paper's claim on fixed floors: is one `steps` −4/+2 cm floor learned within 100 trials?

For a target gait, takes the first ``--floors`` held-out floors (seeds 1,000,000,000 + i,
in order; with ``--validation`` the examples' floors, 2,000,000,000 + i) that the greedy
search with foresight over FAL's 147 offsets walks, and on each one prints the trial bound
(the ideal model-free learner, pdwctl/search.py) beside each FAL variant over ``--seeds``
seeds: how many seeds' greedy walk walks the 20 steps after 100 trials, and the trial at
which the "learned" criterion was met. Run:

    pdwctl learn-gait paper-flat --seeds 10 --set learn_gait.select=robust -o results/robust.h5
    python examples/fal_fixed_floors.py results/robust.h5 --floors 10 --seeds 5
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pdwctl import results
from pdwctl.config import apply_overrides, load_experiment
from pdwctl.evaluate import held_out_seed
from pdwctl.learning.train_fal import greedy_walk, train_fal
from pdwctl.policy.target import target_from
from pdwctl.search import StepSearch
from pdwctl.walker.terrain import Terrain


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", type=Path, help="learn-gait or find-gait result: the target gait")
    ap.add_argument("--floors", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--branch", type=int, default=12, help="B of the trial bound and 'focused'")
    ap.add_argument(
        "--variants",
        default="focused,paper",
        help="comma-separated: focused (one rule base per step), focused-shared, paper",
    )
    ap.add_argument(
        "--validation",
        action="store_true",
        help="the examples' floors (seeds 2,000,000,000 + i), to choose settings on; "
        "without it the held-out ones the claim is judged on",
    )
    args = ap.parse_args()

    base = load_experiment("paper-fixed-floor")
    target = target_from(results.read_gait(args.gait))
    search = StepSearch(base, target)
    cap = base.fal.steps_per_trial
    floors, i = [], 0
    while len(floors) < args.floors and i < 20 * args.floors:
        seed = 2_000_000_000 + i if args.validation else held_out_seed(0, i)
        h = Terrain(kind="steps", low=-0.04, high=0.02, seed=seed).footholds(cap + 1)
        if search.greedy(h, cap).walked:
            floors.append((seed, h))
        i += 1
    variants = args.variants.split(",")
    print(f"target gait {args.gait}; {len(floors)} floors walked by the search with foresight")
    head = " | ".join(f"{v}: seeds walking (learned at)" for v in variants)
    print(f"| floor seed | trial bound, B = {args.branch} | {head} | s |")
    print("| --- | --- |" + " --- |" * len(variants) + " --- |")
    totals = {v: 0 for v in variants}
    bound_total = 0
    for seed, h in floors:
        t0 = time.monotonic()
        bound = search.trial_bound(h, cap, args.trials, args.branch)
        bound_total += bound.walked
        cells = []
        for v in variants:
            over = {
                "fal.variant": v.split("-")[0],
                "fal.fixed_floor_seed": seed,
                "fal.trials": args.trials,
                "fal.branch": args.branch,
            }
            if v in ("paper", "focused-shared"):
                over["fal.rule_bases"] = "shared"
            exp = apply_overrides(base, over)
            walked, learned = 0, []
            for s in range(args.seeds):
                run = train_fal(exp, target, s)
                walk = greedy_walk(exp, target, run)
                ok = walk.steps >= cap  # on a fixed floor greedy_walk walks that floor
                walked += ok
                learned.append(str(run.learned_at) if run.learned_at else "—")
            totals[v] += walked >= max(1, (4 * args.seeds + 4) // 5)
            cells.append(f"{walked}/{args.seeds} ({', '.join(learned)})")
        trials = str(bound.trials) if bound.walked else f"not in {args.trials}"
        print(
            f"| {seed} | {trials} | {' | '.join(cells)} | {time.monotonic() - t0:.0f} |",
            flush=True,
        )
    need = max(1, (4 * args.seeds + 4) // 5)
    summary = ", ".join(f"{v} {totals[v]}/{len(floors)}" for v in variants)
    print(
        f"floors walked: trial bound {bound_total}/{len(floors)}; learned on at least {need} of "
        f"{args.seeds} seeds: {summary}"
    )


if __name__ == "__main__":
    main()
