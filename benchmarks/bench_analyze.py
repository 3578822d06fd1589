"""Wall time of `pdwctl analyze` on a gait file, as a user runs it: the command in a fresh
process, two workers, the default measures (GSN, largest single steps, mean first-passage
times over 200 walks of up to 1,000 steps on 3 floor ranges, the search and trial bounds on
10 floors). The issue's budget: at most 90 s on 2 cores.

Run: python benchmarks/bench_analyze.py GAIT [--repeat N]   (GAIT: a learn-gait file)
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gait", type=Path, help="the gait to analyse (a learn-gait file)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    exe = shutil.which("pdwctl") or sys.exit("pdwctl is not on PATH")
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            out = Path(tmp) / f"r{i}.h5"
            t0 = time.perf_counter()
            cmd = [exe, "-q", "analyze", str(args.gait), "-o", str(out)]
            subprocess.run([*cmd, "--workers", str(args.workers)], check=True)
            times.append(time.perf_counter() - t0)
            print(f"run {i + 1}: {times[-1]:.1f} s", flush=True)
    print(f"analyze, {args.workers} workers: best {min(times):.1f} s, worst {max(times):.1f} s")


if __name__ == "__main__":
    main()
