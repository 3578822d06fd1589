"""Sweep throughput with 1 and 2 local workers (runs per minute).

Run: python benchmarks/bench_sweep.py [--repeat 3]
20 learn-gait seeds of the paper's robot, each capped at 300 trials, into a fresh folder,
through the `pdwctl` on PATH: install it as a user would (`pip install .`, which compiles the
modules' bytecode; an editable install under PYTHONDONTWRITEBYTECODE compiles every module
from source in every worker, about 0.15 s a process). Each worker count is timed --repeat
times, alternating, the two-worker sweep first in every other repeat (the second of two
back-to-back runs reads a few % slower on this project's VMs). The ratio is of the best
times (what the code costs when the machine's neighbours are quiet), by medians, and as the
median of each repeat's own ratio (its two sweeps ran back to back, in one moment of this
VM's drifting speed).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed sweeps per worker count")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    exp = yaml.safe_load((ROOT / "experiments" / "paper-flat.yaml").read_text())
    exp["learn_gait"] = {"trials": 300}
    (tmp / "base.yaml").write_text(yaml.safe_dump(exp))
    (tmp / "sweep.yaml").write_text(
        yaml.safe_dump(
            {
                "name": "bench",
                "experiment": "base.yaml",
                "command": "learn-gait",
                "axes": {"seed": {"range": [0, 20]}},
            }
        )
    )
    pdwctl = shutil.which("pdwctl") or sys.exit("pdwctl is not on PATH: install it first")
    print(f"pdwctl: {pdwctl}")
    warm = [pdwctl, "learn-gait", str(tmp / "base.yaml"), "--set", "learn_gait.trials=2"]
    warm += ["-o", str(tmp / "warm.h5")]
    subprocess.run(warm, capture_output=True)  # no gait in 2 trials (exit 3); the cache is warm
    took: dict[int, list[float]] = {1: [], 2: []}
    for rep in range(args.repeat):  # alternating, so that a slow minute hits both, and
        for workers in (1, 2) if rep % 2 == 0 else (2, 1):  # which goes first, too
            out = tmp / f"out{workers}-{rep}"
            cmd = [pdwctl, "sweep", str(tmp / "sweep.yaml"), "-o", str(out)]
            t0 = time.perf_counter()
            subprocess.run([*cmd, "--workers", str(workers)], check=True, capture_output=True)
            took[workers].append(time.perf_counter() - t0)
    for workers, times in took.items():
        runs = ", ".join(f"{t:.1f}" for t in times)
        best = min(times)
        print(f"{workers} worker(s): 20 runs in {runs} s; best {20 / best * 60:.1f} runs/min")
    best = min(took[1]) / min(took[2])
    median = float(np.median(took[1]) / np.median(took[2]))
    pairs = np.array(took[1]) / np.array(took[2])  # each repeat's two sweeps, back to back
    print(
        f"two workers: {best:.2f}x one worker, best against best "
        f"({median:.2f}x by medians; median of the repeats' own ratios {np.median(pairs):.2f}x, "
        f"{pairs.min():.2f}–{pairs.max():.2f}x; bar 1.8x)"
    )
    if args.repeat > 1:
        one_first, two_first = (np.median(pairs[k::2]) for k in (0, 1))
        print(f"  one worker first {one_first:.2f}x, two workers first {two_first:.2f}x (medians)")


if __name__ == "__main__":
    main()
