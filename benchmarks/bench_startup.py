"""Wall time of start-up: `pdwctl --help`, `pdwctl validate paper-flat` and `import pdwctl`,
warm (best of several runs, after one to fill the OS's file cache), each a fresh process.

Run: python benchmarks/bench_startup.py [--runs 7]
The issue's budget: `pdwctl --help` in at most 0.5 s warm.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time


def best_of(cmd: list[str], runs: int) -> tuple[float, float]:
    subprocess.run(cmd, capture_output=True, check=True)  # warm the file cache
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        times.append(time.perf_counter() - t0)
    return min(times), sorted(times)[len(times) // 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    pdwctl = shutil.which("pdwctl") or sys.exit("pdwctl is not on PATH: install it first")
    print("| command | best | median |")
    print("| --- | --- | --- |")
    for cmd in (
        [sys.executable, "-c", "pass"],
        [sys.executable, "-c", "import pdwctl"],
        [pdwctl, "--help"],
        [pdwctl, "validate", "paper-flat"],
    ):
        best, median = best_of(cmd, args.runs)
        name = " ".join(["python" if c == sys.executable else c for c in cmd]).replace(
            pdwctl, "pdwctl"
        )
        print(f"| `{name}` | {best:.3f} s | {median:.3f} s |", flush=True)


if __name__ == "__main__":
    main()
