"""Sweep throughput with 1 and 2 local workers (runs per minute).

Run: python benchmarks/bench_sweep.py
20 learn-gait seeds of the paper's robot, each capped at 300 trials, into a fresh folder,
through the `pdwctl` on PATH: install it as a user would (`pip install .`, which compiles the
modules' bytecode; an editable install under PYTHONDONTWRITEBYTECODE compiles every module
from source in every worker, about 0.15 s a process).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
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
    took = {}
    for workers in (1, 2):
        out = tmp / f"out{workers}"
        t0 = time.perf_counter()
        subprocess.run(
            [
                pdwctl,
                "sweep",
                str(tmp / "sweep.yaml"),
                "-o",
                str(out),
                "--workers",
                str(workers),
            ],
            check=True,
            capture_output=True,
        )
        dt = time.perf_counter() - t0
        took[workers] = dt
        print(f"{workers} worker(s): 20 runs in {dt:.1f} s = {20 / dt * 60:.1f} runs/min")
    print(f"two workers: {took[1] / took[2]:.2f}x one worker (bar: 1.8x)")


if __name__ == "__main__":
    main()
