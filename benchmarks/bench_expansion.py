"""The recorded walk's expansion (full state, ground force, energies of every 1 kHz sample) in
one thread against two, per compass step, on one walk of 220 steps.

Run: python benchmarks/bench_expansion.py [--repeat 25]
The two are timed alternately, --repeat times each, so that this VM's minutes of slow and
fast (the same work has taken twice as long from one second to the next) hit both alike;
each prints its fastest and its median run. The blocks are checked equal bit for bit.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from pdwctl.app.core import run_simulation
from pdwctl.config import load_experiment
from pdwctl.walker import record as sim

ROOT = Path(__file__).resolve().parent.parent
STEPS = 220


def expand(ex: sim.Expansion, threads: int) -> tuple[float, list[np.ndarray]]:
    """Seconds to run every block with ``threads`` threads, and the blocks' ground forces."""
    os.environ["PDWCTL_EXPAND_THREADS"] = str(threads)
    t0 = time.perf_counter()
    forces = [b.ground_force.copy() for _, b in ex.blocks()]
    return time.perf_counter() - t0, forces


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=25)
    args = ap.parse_args()
    exp = load_experiment(ROOT / "experiments" / "compass-gait.yaml")
    simulation = run_simulation(exp, STEPS)  # no helper during the walk: all blocks to time
    walk, ex = simulation.walk, simulation.expansion
    one, two = expand(ex, 1)[1], expand(ex, 2)[1]  # also loads the compiled cache
    same = all(np.array_equal(a, b) for a, b in zip(one, two, strict=True))
    took: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(args.repeat):
        for threads in (1, 2):
            took[threads].append(expand(ex, threads)[0] / walk.steps * 1e6)
    print(f"{ex.n} samples, {walk.steps} steps; two threads equal to one bit for bit: {same}")
    for threads, us in took.items():
        print(f"{threads} thread(s): fastest {min(us):.1f} µs a step, median {np.median(us):.1f}")
    print(
        f"two threads: {min(took[1]) / min(took[2]):.2f}x one, fastest against fastest "
        f"({np.median(took[1]) / np.median(took[2]):.2f}x by medians)"
    )


if __name__ == "__main__":
    main()
