"""What a user waits for in `pdwctl simulate`: the compass gait through the CLI with the
1 kHz recording, per step (N = 220 minus N = 20, so start-up and compilation cancel), beside
a hand-written compiled Dormand–Prince step of the closed-form compass at 1e-9, same run.

Run: python benchmarks/bench_simulate_cli.py [--runs 9]
The issue's bar: the CLI's per-step cost within 10× of the hand-written step.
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

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import closed_form_compass as cf  # noqa: E402


def cli_seconds(pdwctl: str, steps: int, out: Path, runs: int) -> list[float]:
    cmd = [pdwctl, "simulate", "compass-gait", "--steps", str(steps), "-o", str(out)]
    subprocess.run(cmd, capture_output=True, check=True)  # compile / load the cache
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        times.append(time.perf_counter() - t0)
    return times


def hand_written_us(repeat: int = 500) -> float:
    s0 = np.array([0.2186689, -0.3233889, -1.0918271, -0.3771805])  # the fixed point
    p = cf.goswami_parameters()
    cf.walk_step(s0.copy(), p, 1e-9, 1e-10, 0.05)
    ts = []
    for _ in range(repeat):
        s = s0.copy()
        t0 = time.perf_counter()
        cf.walk_step(s, p, 1e-9, 1e-10, 0.05)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=9)
    args = ap.parse_args()
    pdwctl = shutil.which("pdwctl") or sys.exit("pdwctl is not on PATH: install it first")
    with tempfile.TemporaryDirectory() as tmp:
        shorts = cli_seconds(pdwctl, 20, Path(tmp) / "a.h5", args.runs)
        longs = cli_seconds(pdwctl, 220, Path(tmp) / "b.h5", args.runs)
    hand = hand_written_us()
    # the write goes through the page cache to disk, so runs spread: best and median both
    for name, pick in (("best", min), ("median", np.median)):
        short, long = float(pick(shorts)), float(pick(longs))
        per_step = (long - short) / 200 * 1e6
        print(
            f"{name} of {args.runs}: 20 steps {short:.2f} s, 220 steps {long:.2f} s; per step "
            f"through the CLI {per_step:.0f} µs, hand-written compiled step {hand:.1f} µs, "
            f"ratio {per_step / hand:.1f} (bar: 10)"
        )


if __name__ == "__main__":
    main()
