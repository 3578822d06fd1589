"""A fuzz campaign of the read boundaries in one fresh process, so that its peak memory is its
own (tests/results/test_fuzz_boundaries.py runs it and bounds it).

    python tests/results/fuzz_campaign.py VALID.h5 [VALID.h5 ...] --files N --yaml M --seed S

- N result files: byte mutations of the valid files in turn (half the flips in the first
  4 KiB, where HDF5 keeps its superblock and most object headers), each through one of the
  readers, so that every valid file meets every reader. Each read is clean or a
  ResultFileError.
- M YAML documents: token soups with anchors, aliases, tags, flows and YAML 1.1 words, and
  alias trees of every shape the alias guard admits, through the file loader and the
  --set value parser. Each is read or one ConfigError of one-line problems.
- Nothing may be written beside the mutated file.

Prints ``ok files=N yaml=M peak_mb=P seconds=T``; any other exception ends it with a
traceback (exit 1).
"""

from __future__ import annotations

import argparse
import contextlib
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pdwctl import results
from pdwctl.config import ConfigError, read_value, read_yaml
from pdwctl.errors import ResultFileError

READERS = (
    results.read_gait,
    results.read_fal,
    results.read_learning,
    results.read_trajectory,
    results.describe,
    results.root_attrs,
)
TOKENS = ["a", "b", ":", ": ", " ", "\n", "  ", "- ", "[", "]", "{", "}", ",", "&x", "*x",
          "&y", "*y", "!!str ", "!!int ", "!!float ", "!!timestamp ", "!!python/object ",
          "!!binary ", "'", '"', "#", "|", ">", "1", "1.5", "0x1F", "1_000", "1:30", "012",
          ".inf", "-.nan", "on", "yes", "no", "~", "null", "\t", "? ", "---", "...",
          "%YAML 1.1\n", "é", "\\u0000", "<<: *x"]  # fmt: skip


def mutate_files(valid: list[Path], count: int, rng: np.random.Generator, tmp: Path) -> None:
    blobs = [p.read_bytes() for p in valid]
    target = tmp / "m.h5"
    for k in range(count):
        data = bytearray(blobs[k % len(blobs)])
        flips = int(rng.integers(1, 9))
        head = rng.random(flips) < 0.5
        at = np.where(
            head,
            rng.integers(0, min(4096, len(data)), flips),
            rng.integers(0, len(data), flips),
        )
        for i, v in zip(at.tolist(), rng.integers(0, 256, flips).tolist(), strict=True):
            data[i] = v
        target.write_bytes(bytes(data))
        if k % 500 == 0:  # where a crash of the process happened (its file is left in tmp)
            print(f"file {k}", file=sys.stderr, flush=True)
        with contextlib.suppress(ResultFileError):  # every file through every reader in turn
            READERS[(k // len(blobs)) % len(READERS)](target)
        left = sorted(p.name for p in tmp.iterdir())
        assert left == ["m.h5"], left


def one_line(exc: ConfigError) -> None:
    assert exc.problems and all("\n" not in p for p in exc.problems), exc.problems


def yaml_documents(count: int, rng: np.random.Generator) -> None:
    trees = [(d, w) for d in range(1, 13) for w in range(1, 10) if d * w <= 50]
    for k in range(count):
        if k % 20 == 0:  # an alias tree the alias guard admits: read, or refused by size
            depth, width = trees[(k // 20) % len(trees)]
            lines = [f"a0: &a0 [{','.join(['x'] * width)}]"]
            lines += [
                f"a{i}: &a{i} [{','.join([f'*a{i - 1}'] * width)}]" for i in range(1, depth + 1)
            ]
            text = "\n".join(lines) + "\n"
        else:
            picks = rng.integers(0, len(TOKENS), int(rng.integers(0, 60)))
            text = "".join(TOKENS[i] for i in picks.tolist())
        for read in (lambda t: read_yaml(t, "x.yaml"), lambda t: read_value(t, "--set x")):
            try:
                read(text)
            except ConfigError as exc:
                one_line(exc)


def peak_mb() -> float:
    """This process's peak resident memory in MB: VmHWM, which exec resets, where getrusage's
    ru_maxrss keeps the parent's high-water mark from before the exec (pytest's, here)."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # no /proc: an upper bound


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("valid", nargs="+", type=Path)
    ap.add_argument("--files", type=int, default=1000)
    ap.add_argument("--yaml", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="pdwctl-fuzz-") as tmp:
        mutate_files(args.valid, args.files, rng, Path(tmp))
    yaml_documents(args.yaml, rng)
    peak = peak_mb()
    print(
        f"ok files={args.files} yaml={args.yaml} peak_mb={peak:.0f} "
        f"seconds={time.monotonic() - start:.1f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
