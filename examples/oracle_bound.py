"""How well could any controller over FAL's action set walk a floor range? A search bound.

FAL chooses, at every event, offsets U (swing-hip φ̄ from Table III's 7, swing-hip k from 7,
swing-knee φ̄ from 3) around the target gait. This script gives a controller far more than FAL
has: it knows the floor ahead and can try every one of the 147 offsets for the next step (the
same U in all three phases of it) and keep the one that lands nearest the target gait's
section state (greedy), or search depth first with backtracking over the best ``--branch``
children per step within ``--budget`` step simulations (dfs). ``--per-phase`` searches each
phase's U on its own (FAL's own freedom), children ranked by their distance to the target's
state at the next event. Floors are `pdwctl evaluate`'s
held-out ones. If such a search cannot walk a range, FAL's failure there is not only its
learning. Run:

    pdwctl learn-gait experiments/paper-flat.yaml --seed 0 -o results/paper-flat-learn-gait.h5
    python examples/oracle_bound.py results/paper-flat-learn-gait.h5 --floors 20
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from pdwctl import results
from pdwctl.config import load_experiment
from pdwctl.evaluate import EVAL_SEED_BASE
from pdwctl.policy.target import apply_offsets, target_from
from pdwctl.search import StepSearch
from pdwctl.walker import hybrid as hy
from pdwctl.walker.engine import Stepper
from pdwctl.walker.terrain import Terrain

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", type=Path, help="learn-gait or find-gait result: the target gait")
    ap.add_argument("--experiment", default="paper-uneven", help="file or bundled name")
    ap.add_argument("--floors", type=int, default=20)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--budget", type=int, default=15000, help="step simulations per floor (dfs)")
    ap.add_argument("--branch", type=int, default=4, help="children tried per step (dfs)")
    ap.add_argument("--per-phase", action="store_true", help="dfs over phases, not steps")
    ap.add_argument(
        "--ranges", default="-0.005:0.005,-0.01:0.01,-0.04:0.02", help="low:high,... in m"
    )
    ap.add_argument("--kind", choices=("steps", "uniform"), default="steps", help="floor kind")
    args = ap.parse_args()

    exp = load_experiment(args.experiment)
    target = target_from(results.read_gait(args.gait))
    search = StepSearch(exp, target)  # greedy and depth first per step: pdwctl/search.py
    engine, offsets, widths = search.engine, search.offsets, search.widths
    goal = target.fixed_point

    print(f"target gait {args.gait}; {len(offsets)} offsets; {args.floors} floors per range")
    print("| floors | greedy: walk 20 | mean steps | dfs: walk 20 | deepest (mean) | s |")
    print("| --- | --- | --- | --- | --- | --- |")
    for text in args.ranges.split(","):
        low, high = (float(x) for x in text.split(":"))
        t0 = time.monotonic()
        g_ok, g_steps, d_ok, d_deep = 0, [], 0, []
        for k in range(args.floors):
            h = Terrain(kind=args.kind, low=low, high=high, seed=EVAL_SEED_BASE + k).footholds(
                args.steps
            )
            greedy = search.greedy(h, args.steps)
            g_ok += greedy.walked
            g_steps.append(greedy.deepest)
            if not args.per_phase:
                dfs = search.depth_first(h, args.steps, args.branch, args.budget)
                d_ok += dfs.walked
                d_deep.append(dfs.deepest)
                continue
            evals, deepest = 0, 0

            def dfs_phase(st: Stepper) -> bool:
                nonlocal evals, deepest
                deepest = max(deepest, st.step)
                if st.step == args.steps:
                    return True
                if evals + len(offsets) > args.budget:
                    return False
                evals += len(offsets)
                p = st.phase
                kids = []
                for u in offsets:
                    c = st.fork()
                    if c.advance(apply_offsets(target.actions[p - 1], u)) == hy.OK:
                        nxt = target.state[c.phase - 1]
                        state = np.array([c.y[0], c.y[1], c.y[3], c.y[4]])
                        kids.append((float(np.sum(((state - nxt) / widths) ** 2)), c))
                kids.sort(key=lambda kid: kid[0])
                return any(dfs_phase(c) for _, c in kids[: args.branch])

            d_ok += dfs_phase(Stepper(engine, goal.copy(), h))
            d_deep.append(deepest)
        print(
            f"| U({low * 100:+g}, {high * 100:+g}) cm | {g_ok}/{args.floors} | "
            f"{np.mean(g_steps):.1f} | {d_ok}/{args.floors} | {np.mean(d_deep):.1f} | "
            f"{time.monotonic() - t0:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
