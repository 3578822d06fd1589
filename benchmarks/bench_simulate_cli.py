"""What a user waits for in `pdwctl simulate`: the compass gait through the CLI with the
default recording, per step (N = 220 minus N = 20, so start-up and compilation cancel; --long
sets the longer run), beside a hand-written compiled Dormand–Prince step of the closed-form
compass at 1e-9, same run.

Run: python benchmarks/bench_simulate_cli.py [--runs 25] [--in-process-runs 40] [--long 220]
The issue's bar: the CLI's per-step cost within 10× of the hand-written step. Measured
with the command run in this process (the typer app, from argument parsing to the renamed
file) and then as a `pdwctl` process a run, each way twice: each run writing a new file, and
each run replacing the same file (--files picks one). The long run goes first in every other
pair. Each is reported by the median of the pairs' ratios, with quartiles and a bootstrap
95 % interval of that median: each pair's per-step cost over the mean step of 1,500
hand-written steps walked right after that pair (this VM's speed has doubled and halved
within minutes, and a ratio taken in one moment cancels it); and best against best: the
fastest 220-step run minus the fastest 20-step run, over the fastest hand-written step.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import closed_form_compass as cf  # noqa: E402

Pairs = list[tuple[float, float, float]]


SHORT = 20  # steps of the short run of a pair
LONG = [220]  # steps of the long one (--long)


def cli_pairs(pdwctl: str, folder: Path, runs: int, new_file: bool) -> Pairs:
    """``timed_pairs`` of ``pdwctl simulate`` processes."""

    def run(steps: int, out: Path) -> float:
        cmd = [pdwctl, "simulate", "compass-gait", "--steps", str(steps), "-o", str(out)]
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        return time.perf_counter() - t0

    return timed_pairs(run, folder, runs, new_file)


def command_pairs(folder: Path, runs: int, new_file: bool) -> Pairs:
    """``timed_pairs`` of the command run in this process (the typer app called with the
    same arguments, its output captured): the CLI's whole path from argument parsing to the
    renamed file, without the interpreter's and numba's start-up, whose ±100 ms per process
    is wider than the 200 steps' cost."""
    from pdwctl.cli import app

    def run(steps: int, out: Path) -> float:
        args = ["simulate", "compass-gait", "--steps", str(steps), "-o", str(out)]
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            t0 = time.perf_counter()
            app(args, standalone_mode=False)
            return time.perf_counter() - t0

    return timed_pairs(run, folder, runs, new_file)


def timed_pairs(
    run: Callable[[int, Path], float], folder: Path, runs: int, new_file: bool
) -> Pairs:
    """(20 steps, 220 steps) wall times of ``run(steps, output)``, the two runs of each pair
    back to back, and the hand-written step (µs, ``hand_written_walk_us``) timed right after
    them: this VM's speed drifts over seconds (page faults, writeback, neighbours), and a
    pair shares its moment. ``new_file``: each run writes a file of its own (a first run);
    else every run replaces the same file (a rerun: ext4 then writes the new file's data out
    at the rename, its auto_da_alloc, about 20 ms for the 220 steps' 38 MB)."""
    n_long = LONG[0]
    run(SHORT, folder / "warm.h5")  # compile / load the cache
    run(n_long, folder / "warm.h5")  # and the helper threads' first blocks
    pairs = []
    for i in range(runs):
        outs = [folder / (f"walk-{i}-{n}.h5" if new_file else "walk.h5") for n in (SHORT, n_long)]
        if i % 2:  # every other pair the long run first: the second of two back-to-back
            long = run(n_long, outs[1])  # runs reads a few % slower, 70 ms of a process's
            short = run(SHORT, outs[0])  # 1.8 s, as much as the 200 steps themselves
        else:
            short, long = run(SHORT, outs[0]), run(n_long, outs[1])
        pairs.append((short, long, hand_written_walk_us()))
        if new_file:
            for out in outs:
                out.unlink()
    return pairs


def hand_written_walk_us(steps: int = 1500) -> float:
    """Mean µs a step of ``steps`` hand-written steps walked one after another, timed as one
    block as the CLI's 200 steps are: on this VM a neighbour can slow a 50 ms stretch by half
    while single 30 µs steps still find quiet moments, so the fastest single step flatters
    the hand-written side in a slow minute."""
    s = np.array([0.2186689, -0.3233889, -1.0918271, -0.3771805])  # the fixed point
    p = cf.goswami_parameters()
    cf.walk_step(s.copy(), p, 1e-9, 1e-10, 0.05)
    t0 = time.perf_counter()
    for _ in range(steps):
        cf.walk_step(s, p, 1e-9, 1e-10, 0.05)  # a stable gait: every step the same work
    return (time.perf_counter() - t0) / steps * 1e6


def hand_written_us(repeat: int = 500) -> tuple[float, float]:
    """Median and fastest of ``repeat`` steps, µs."""
    s0 = np.array([0.2186689, -0.3233889, -1.0918271, -0.3771805])  # the fixed point
    p = cf.goswami_parameters()
    cf.walk_step(s0.copy(), p, 1e-9, 1e-10, 0.05)
    ts = []
    for _ in range(repeat):
        s = s0.copy()
        t0 = time.perf_counter()
        cf.walk_step(s, p, 1e-9, 1e-10, 0.05)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e6), float(np.min(ts) * 1e6)


def median_interval(x: np.ndarray, draws: int = 10_000, seed: int = 0) -> tuple[float, float]:
    """95 % bootstrap interval of the median of ``x`` (percentiles of resampled medians)."""
    rng = np.random.default_rng(seed)
    medians = np.median(rng.choice(x, size=(draws, x.size)), axis=1)
    return float(np.percentile(medians, 2.5)), float(np.percentile(medians, 97.5))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=25, help="pairs of pdwctl processes")
    ap.add_argument("--in-process-runs", type=int, default=40, help="pairs in this process")
    ap.add_argument("--files", choices=["new", "replaced", "both"], default="both")
    ap.add_argument("--long", type=int, default=220, help="steps of a pair's long run")
    args = ap.parse_args()
    LONG[0] = args.long
    ways = {"new": (True,), "replaced": (False,), "both": (True, False)}[args.files]
    pdwctl = shutil.which("pdwctl") or sys.exit("pdwctl is not on PATH: install it first")
    for in_process in (True, False):
        if not (args.in_process_runs if in_process else args.runs):
            continue  # --runs 0: that way not measured
        for new_file in ways:
            with tempfile.TemporaryDirectory() as tmp:
                if in_process:
                    pairs = command_pairs(Path(tmp), args.in_process_runs, new_file)
                else:
                    pairs = cli_pairs(pdwctl, Path(tmp), args.runs, new_file)
            report(pairs, in_process, new_file)


def report(pairs: Pairs, in_process: bool, new_file: bool) -> None:
    extra = LONG[0] - SHORT
    per_step = np.array([(long - short) / extra * 1e6 for short, long, _ in pairs])
    ratios = per_step / np.array([hand for *_, hand in pairs])
    q1, med, q3 = np.percentile(ratios, [25, 50, 75])
    lo, hi = median_interval(ratios)
    short, long = (float(np.median([p[i] for p in pairs])) for i in (0, 1))
    where = "the command in this process" if in_process else "pdwctl, a process a run"
    print(
        f"{where}, {'new files' if new_file else 'replacing a file'}, {len(pairs)} pairs: "
        f"{SHORT} steps {short:.3f} s, {LONG[0]} steps {long:.3f} s (medians); per step "
        f"{np.median(per_step):.0f} µs, hand-written compiled step "
        f"{np.median([p[2] for p in pairs]):.1f} µs (medians): ratio {med:.1f} by the "
        f"median of the pairs' ratios (quartiles {q1:.1f}–{q3:.1f}; 95 % interval of the "
        f"median {lo:.1f}–{hi:.1f}; bar 10)"
    )
    if len(pairs) > 1:
        first, second = (np.median(ratios[k::2]) for k in (0, 1))
        print(f"  short run first {first:.1f}, long run first {second:.1f} (medians)")
    best = (min(p[1] for p in pairs) - min(p[0] for p in pairs)) / extra * 1e6
    hand_best = hand_written_us()[1]
    print(
        f"  best against best: per step {best:.0f} µs (fastest {LONG[0]}-step run minus "
        f"fastest {SHORT}-step run), hand-written {hand_best:.1f} µs (fastest): ratio "
        f"{best / hand_best:.1f}"
    )


if __name__ == "__main__":
    main()
