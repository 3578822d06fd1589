"""Sweep throughput with 1 and 2 local workers (runs per minute).

Run: python benchmarks/bench_sweep.py [--repeat 3] [--trials 300] [--fixed-cost]
20 learn-gait seeds of the paper's robot, each capped at 300 trials (the issue's workload;
--trials sets another cap, to see how the ratio grows as runs outweigh a sweep's fixed
part), into a fresh folder, through the `pdwctl` on PATH: install it as a user would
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

Two workers can only go as fast as the machine lets two processes go: this project's VMs are
sometimes given two cores' worth of time and sometimes little more than one (a second busy
process, even `yes > /dev/null`, has halved a first one's speed). So before and after each
repeat's two sweeps the benchmark also times a plain Python loop alone and two copies of it
side by side: the machine's two-process scaling at that moment (2 × one loop's time alone
over the slower of the two side by side; 2 on two free cores, 1 on one), and each repeat's
ratio is also given as a share of it.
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
    scaling: list[float] = []  # the machine's own two-process scaling, beside each repeat
    for rep in range(args.repeat):  # alternating, so that a slow minute hits both, and
        before = machine_scaling()
        for workers in (1, 2) if rep % 2 == 0 else (2, 1):  # which goes first, too
            took[workers].append(timed_sweep(pdwctl, tmp, "sweep", workers, rep))
            if args.fixed_cost:
                short[workers].append(timed_sweep(pdwctl, tmp, "short", workers, rep))
        scaling.append((before + machine_scaling()) / 2)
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
    machine = np.array(scaling)
    print(
        f"the machine's two-process scaling beside them: {', '.join(f'{x:.2f}' for x in machine)}"
        f" (median {np.median(machine):.2f}x); each repeat's ratio over it: median "
        f"{np.median(pairs / machine):.0%}, {np.min(pairs / machine):.0%}–"
        f"{np.max(pairs / machine):.0%}"
    )
    if args.fixed_cost:
        fixed_cost(took, short)


LOOP = """
import sys, time
time.sleep(max(0.0, float(sys.argv[1]) - time.time()))
t0 = time.perf_counter()
s = 0
for i in range(3_000_000):
    s += i * i
print(time.perf_counter() - t0)
"""


def loops(n: int) -> list[float]:
    """Seconds each of ``n`` copies of LOOP took, started together."""
    start = str(time.time() + 0.3)  # past the interpreters' start-up
    cmd = [sys.executable, "-c", LOOP, start]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) for _ in range(n)]
    return [float(p.communicate()[0]) for p in procs]


def machine_scaling() -> float:
    """How much more two busy processes get done than one, on this machine now: 2 × LOOP's
    time alone over the slower of two side by side (best of three each)."""
    alone = min(loops(1)[0] for _ in range(3))
    pair = min(max(loops(2)) for _ in range(3))
    return 2 * alone / pair


def timed_sweep(pdwctl: str, tmp: Path, name: str, workers: int, rep: int) -> float:
    """Wall seconds of ``pdwctl sweep`` on ``tmp/<name>.yaml`` into a fresh folder."""
    out = tmp / f"{name}-out{workers}-{rep}"
    cmd = [pdwctl, "sweep", str(tmp / f"{name}.yaml"), "-o", str(out), "--workers", str(workers)]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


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
