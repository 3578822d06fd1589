"""Where `pdwctl simulate`'s per-step time goes, measured in one process: the walk (with its
1 kHz recording), the expansion of the record, and expansion and write together, per compass
step (220 steps minus 20), beside the hand-written compiled step of the closed-form compass.

Run: python benchmarks/bench_simulate_parts.py [--repeat 9] [--folder DIR]
Each part is the fastest of --repeat runs: inside one process the parts do not pay the CLI's
start-up, whose ±100 ms on this project's VMs is wider than the 200 steps' whole cost
(bench_simulate_cli.py measures the CLI itself). The ratio is also given as the median of
each repeat's own ratio, its 20- and 220-step walks over the mean step of 1,500 hand-written
steps walked right after them: this VM's speed has doubled and halved within minutes. The file goes
to a temporary folder in --folder (default: the system's temporary folder; name one on the
disk results go to).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_simulate_cli import (  # this folder is the script's: on sys.path
    hand_written_us,
    hand_written_walk_us,
)

from pdwctl import results
from pdwctl.app import core as run
from pdwctl.config import load_experiment
from pdwctl.walker.engine import Engine, simulate
from pdwctl.walker.record import Expansion, ExpansionAhead, expand_threads

ROOT = Path(__file__).resolve().parent.parent


def parts(exp, engine: Engine, steps: int, folder: Path) -> np.ndarray:
    """Seconds of (walk, outcome, expansion alone, expansion and write) for one walk, as
    ``pdwctl simulate`` runs them (``app.core.run_simulation(..., overlap=True)``): the walk's
    first blocks expanded by a helper thread while it goes on. The expansion alone is of the
    whole record, without that help (information; not in the sum)."""
    ahead = ExpansionAhead() if expand_threads() > 1 else None
    t0 = time.perf_counter()
    walk = simulate(
        engine,
        exp.actions.array(),
        exp.initial.section(),
        exp.terrain.to_terrain(),
        steps,
        stance_leg=exp.initial.stance_leg,
        ahead=ahead,
    )
    t1 = time.perf_counter()
    ex = Expansion(walk, ahead)
    out = run.outcome(engine, walk, ex)
    t2 = time.perf_counter()
    for _ in Expansion(walk).blocks():
        pass
    t3 = time.perf_counter()
    path = folder / "walk.h5"
    with results.result_file(path, "simulation", 0, exp.to_yaml()) as f:
        results.write_trajectory(f, ex, walk, out)
    t4 = time.perf_counter()
    path.unlink()
    return np.array([t1 - t0, t2 - t1, t3 - t2, t4 - t3])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--folder", type=Path, default=None)
    args = ap.parse_args()
    exp = load_experiment(ROOT / "experiments" / "compass-gait.yaml")
    engine = exp.engine()
    with tempfile.TemporaryDirectory(dir=args.folder) as tmp:
        folder = Path(tmp)
        parts(exp, engine, 20, folder)  # compile / load the cache
        rounds = []
        for _ in range(args.repeat):
            short, long = parts(exp, engine, 20, folder), parts(exp, engine, 220, folder)
            rounds.append((short, long, hand_written_walk_us()))
    short = np.min([r[0] for r in rounds], axis=0)
    long = np.min([r[1] for r in rounds], axis=0)
    walk, outcome, expansion, written = (long - short) / 200 * 1e6
    hand = hand_written_us()[1]  # the fastest single step
    total = walk + outcome + written
    ratios = [((lg - sh) / 200 * 1e6)[[0, 1, 3]].sum() / h for sh, lg, h in rounds]
    print(
        f"per compass step (fastest of {args.repeat}): walk {walk:.0f} µs, outcome "
        f"{outcome:.0f} µs, expansion {expansion:.0f} µs, expansion and write {written:.0f} µs; "
        f"in all {total:.0f} µs, hand-written step {hand:.1f} µs: ratio {total / hand:.1f} "
        f"(bar 10); median of the repeats' own ratios {np.median(ratios):.1f} "
        f"({np.min(ratios):.1f}–{np.max(ratios):.1f})"
    )


if __name__ == "__main__":
    main()
