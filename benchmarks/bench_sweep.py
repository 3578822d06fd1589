"""Sweep throughput with 1 and 2 local workers (runs per minute).

Run: python benchmarks/bench_sweep.py [--repeat 3] [--trials 300] [--fixed-cost]
20 learn-gait seeds of the paper's robot, each capped at 300 trials (the issue's workload;
--trials sets another cap, to see whether the ratio grows as runs outweigh a sweep's
fixed part), into a fresh folder, through the `pdwctl` on PATH: install it as a user would
(`pip install .`, which compiles the modules' bytecode; an editable install under
PYTHONDONTWRITEBYTECODE compiles every module from source in every worker, about 0.15 s a
process). Each worker count is timed --repeat times, alternating, the two-worker sweep first
in every other repeat (the second of two back-to-back runs reads a few % slower on this
project's VMs). The ratio is of the best times (what the code costs when the machine's
neighbours are quiet), by medians, and as the median of each repeat's own ratio (its two
sweeps ran back to back, in one moment of this VM's drifting speed), with a bootstrap 95 %
interval of that median. --fixed-cost also times 2-run sweeps: a sweep's time as a fixed
part (the driver's start, each worker's numba import and set-up, the summary) plus a part a
run, and the ratio two workers could reach if they divided the runs' part and nothing else.

Each sweep's CPU time (user and system, its driver and workers, from getrusage) is kept
too. Where two workers fall short of 2×, it tells the two causes apart: cores left idle
(the driver's start, the last run's tail: "cores busy" below 2) and each process running
slower when both cores are busy, or doing more (a second worker's start): more CPU time for
the same 20 runs. This project's VMs do the second by themselves in some stretches.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from bench_simulate_cli import median_interval  # this folder is the script's: on sys.path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed sweeps per worker count")
    ap.add_argument(
        "--fixed-cost",
        action="store_true",
        help="also time 2-run sweeps: what a sweep costs besides its runs, and the best ratio "
        "two workers could reach with it",
    )
    ap.add_argument("--trials", type=int, default=300, help="each run's trial cap")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    exp = yaml.safe_load((ROOT / "experiments" / "paper-flat.yaml").read_text())
    exp["learn_gait"] = {"trials": args.trials}
    print(f"20 runs of at most {args.trials} trials")
    (tmp / "base.yaml").write_text(yaml.safe_dump(exp))
    for name, runs in (("sweep", 20), ("short", 2)):
        sweep = {"name": name, "experiment": "base.yaml", "command": "learn-gait"}
        sweep["axes"] = {"seed": {"range": [0, runs]}}
        (tmp / f"{name}.yaml").write_text(yaml.safe_dump(sweep))
    pdwctl = shutil.which("pdwctl") or sys.exit("pdwctl is not on PATH: install it first")
    print(f"pdwctl: {pdwctl}")
    warm = [pdwctl, "learn-gait", str(tmp / "base.yaml"), "--set", "learn_gait.trials=2"]
    warm += ["-o", str(tmp / "warm.h5")]
    subprocess.run(warm, capture_output=True)  # no gait in 2 trials (exit 3); the cache is warm
    took: dict[int, list[float]] = {1: [], 2: []}
    short: dict[int, list[float]] = {1: [], 2: []}  # --fixed-cost: the 2-run sweeps
    cpu: dict[int, list[float]] = {1: [], 2: []}  # each 20-run sweep's CPU seconds
    for rep in range(args.repeat):  # alternating, so that a slow minute hits both, and
        for workers in (1, 2) if rep % 2 == 0 else (2, 1):  # which goes first, too
            wall, used = timed_sweep(pdwctl, tmp, "sweep", workers, rep)
            took[workers].append(wall)
            cpu[workers].append(used)
            if args.fixed_cost:
                short[workers].append(timed_sweep(pdwctl, tmp, "short", workers, rep)[0])
    for workers, times in took.items():
        runs = ", ".join(f"{t:.1f}" for t in times)
        best = min(times)
        print(f"{workers} worker(s): 20 runs in {runs} s; best {20 / best * 60:.1f} runs/min")
    best = min(took[1]) / min(took[2])
    median = float(np.median(took[1]) / np.median(took[2]))
    pairs = np.array(took[1]) / np.array(took[2])  # each repeat's two sweeps, back to back
    lo, hi = median_interval(pairs)
    print(
        f"two workers: {best:.2f}x one worker, best against best "
        f"({median:.2f}x by medians; median of the repeats' own ratios {np.median(pairs):.2f}x, "
        f"95 % interval {lo:.2f}–{hi:.2f}x, range {pairs.min():.2f}–{pairs.max():.2f}x; bar 1.8x)"
    )
    if args.repeat > 1:
        one_first, two_first = (np.median(pairs[k::2]) for k in (0, 1))
        print(f"  one worker first {one_first:.2f}x, two workers first {two_first:.2f}x (medians)")
    cpu_report(took, cpu)
    if args.fixed_cost:
        fixed_cost(took, short)


def timed_sweep(pdwctl: str, tmp: Path, name: str, workers: int, rep: int) -> tuple[float, float]:
    """Wall seconds of ``pdwctl sweep`` on ``tmp/<name>.yaml`` into a fresh folder, and the
    CPU seconds of its process tree (the driver waits for its workers, so theirs count)."""
    out = tmp / f"{name}-out{workers}-{rep}"
    cmd = [pdwctl, "sweep", str(tmp / f"{name}.yaml"), "-o", str(out), "--workers", str(workers)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    used = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return wall, used


def cpu_report(took: dict[int, list[float]], cpu: dict[int, list[float]]) -> None:
    """Each worker count's CPU seconds and cores kept busy (CPU over wall), and each repeat's
    two-worker CPU over its one-worker CPU: what is not idle cores is in that excess."""
    for workers in (1, 2):
        used, wall = np.array(cpu[workers]), np.array(took[workers])
        print(
            f"  {workers} worker(s): CPU {', '.join(f'{x:.1f}' for x in used)} s "
            f"(median {np.median(used):.1f}); cores busy {np.median(used / wall):.2f} (median)"
        )
    extra = np.array(cpu[2]) / np.array(cpu[1]) - 1  # each repeat's, back to back
    each = ", ".join(f"{x:+.0%}" for x in extra)
    print(f"  two workers' CPU time over one worker's, each repeat: {each}")


def fixed_cost(took: dict[int, list[float]], short: dict[int, list[float]]) -> None:
    """A sweep's time as fixed + per run, from the medians of the 20- and 2-run sweeps, and
    the ratio two workers would reach if they divided every run's time and nothing else."""
    fit = {}
    for workers in (1, 2):
        long, brief = np.median(took[workers]), np.median(short[workers])
        per_run = (long - brief) / 18
        fit[workers] = (brief - 2 * per_run, per_run)  # per_run: the sweep's wall time a run
        print(
            f"{workers} worker(s): {fit[workers][0]:.2f} s fixed + {per_run:.3f} s a run "
            f"(2 runs {brief:.2f} s, 20 runs {long:.2f} s, medians)"
        )
    fixed, per_run = (fit[1][0] + fit[2][0]) / 2, fit[1][1]  # the two fits' fixed parts agree
    ceiling = (fixed + 20 * per_run) / (fixed + 10 * per_run)  # within this VM's noise
    print(
        f"  with the fixed part ({fixed:.2f} s, the two fits' mean) undivided and the runs "
        f"divided by two: at most {ceiling:.2f}x for 20 runs"
    )


if __name__ == "__main__":
    main()
