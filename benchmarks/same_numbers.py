"""The same numbers as another revision: run simulate, find-gait, learn-gait, train-fal,
evaluate and a sweep with this checkout and with REV (built in a temporary worktree and
virtual environment), then compare the result files dataset by dataset, bit for bit.

Not a timing: a renovation's check that it changed no number (issue 32). Datasets that only
one side has are listed (a layout that grew), not failed; every dataset both have must hold
the same bytes, and every attribute both have the same value, provenance aside.

Run: python benchmarks/same_numbers.py efa37a0 [--work /tmp/same-numbers] [--this PDWCTL]
Exit 0 when every shared dataset is equal, 1 otherwise.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parents[1]
# provenance, and run_fingerprint: a hash of the resolved experiment, whose schema grows
PROVENANCE = {"created", "source_commit", "pdwctl_version", "command", "run_fingerprint"}

SWEEP = """name: same-numbers
experiment: {exp}
command: simulate
axes:
  seed: [0, 1]
  simulation.steps: [5]
"""


def commands(out: Path, experiments: Path) -> list[list[str]]:
    """The runs compared: small, each deterministic by its seed, on each revision's own
    bundled experiments (an older one may not know a newer field)."""
    exp = str(experiments / "paper-flat.yaml")
    uneven = str(experiments / "paper-uneven.yaml")
    gait, fal = str(out / "learn-gait.h5"), str(out / "fal.h5")
    return [
        ["simulate", exp, "--steps", "20", "-o", str(out / "simulate.h5")],
        ["simulate", uneven, "--steps", "20", "-o", str(out / "simulate-uneven.h5")],
        ["find-gait", exp, "-o", str(out / "find-gait.h5")],
        ["learn-gait", exp, "--seed", "0", "-o", gait],
        ["train-fal", uneven, "--gait", gait, "--set", "fal.trials=20", "-o", fal],
        ["evaluate", uneven, "--policy", fal, "--terrains", "3", "-o", str(out / "eval.h5")],
        ["sweep", str(out / "sweep.yaml"), "-o", str(out / "sweep")],
    ]


def run_all(pdwctl: Path, out: Path, experiments: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.yaml").write_text(SWEEP.format(exp=experiments / "paper-flat.yaml"))
    for args in commands(out, experiments):
        print(f"  {out.name}: pdwctl {args[0]}", flush=True)
        r = subprocess.run([str(pdwctl), "-q", *args], capture_output=True, text=True)
        if r.returncode not in (0, 3):  # 3: no gait, still a file
            print(f"    failed ({r.returncode}): {r.stderr.strip()[:300]}")


def built(rev: str, work: Path) -> Path:
    """REV's pdwctl, installed (regular install) into a venv of its own worktree."""
    tree = work / f"tree-{rev}"
    if not tree.exists():
        subprocess.run(
            ["git", "-C", str(HERE), "worktree", "add", "--detach", str(tree), rev],
            check=True,
            capture_output=True,
        )
    venv = tree / ".venv"
    if not (venv / "bin" / "pdwctl").exists():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(venv / "bin" / "pip"), "install", "-q", str(tree)], check=True)
    return venv / "bin" / "pdwctl"


def compare(a: Path, b: Path) -> tuple[list[str], list[str], int]:
    """(differences, one-sided names, datasets compared) of two result files."""
    differ, only, n = [], [], 0
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        names_a: dict[str, object] = {}
        names_b: dict[str, object] = {}
        fa.visititems(names_a.__setitem__)  # returns None: the visit goes on
        fb.visititems(names_b.__setitem__)
        for name in sorted(set(names_a) ^ set(names_b)):
            only.append(f"{name} only in {'this' if name in names_a else 'REV'}")
        for name in sorted(set(names_a) & set(names_b)):
            oa, ob = names_a[name], names_b[name]
            if isinstance(oa, h5py.Dataset) and isinstance(ob, h5py.Dataset):
                n += 1
                va, vb = oa[()], ob[()]
                same = (
                    va.dtype == vb.dtype and va.shape == vb.shape and va.tobytes() == vb.tobytes()
                    if isinstance(va, np.ndarray) and va.dtype.kind not in "OSU"
                    else np.array_equal(np.asarray(va), np.asarray(vb))
                )
                if not same:
                    differ.append(f"{name}: values differ")
            for key in set(oa.attrs) & set(ob.attrs):
                if key in PROVENANCE or key in ("DIMENSION_LIST", "REFERENCE_LIST"):
                    continue
                x, y = oa.attrs[key], ob.attrs[key]
                if not np.array_equal(np.asarray(x), np.asarray(y)):
                    differ.append(f"{name}@{key}: {x!r} != {y!r}")
        for key in set(fa.attrs) & set(fb.attrs) - PROVENANCE - {"config_yaml"}:
            if not np.array_equal(np.asarray(fa.attrs[key]), np.asarray(fb.attrs[key])):
                differ.append(f"/@{key} differs")
    return differ, only, n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("rev")
    ap.add_argument("--work", type=Path, default=Path("/tmp/same-numbers"))
    ap.add_argument("--this", type=Path, help="The pdwctl to hold to REV (default: this Python's).")
    args = ap.parse_args()
    mine = args.this or Path(sys.executable).parent / "pdwctl"
    theirs = built(args.rev, args.work)
    if not (args.work / "this").exists():  # one run of this side serves several REVs
        run_all(mine, args.work / "this", HERE / "experiments")
    run_all(theirs, args.work / args.rev, theirs.parents[2] / "experiments")
    bad = 0
    for f in sorted((args.work / "this").rglob("*.h5")):
        other = args.work / args.rev / f.relative_to(args.work / "this")
        if not other.exists():
            print(f"{f.relative_to(args.work)}: REV wrote no such file")
            continue
        differ, only, n = compare(f, other)
        bad += bool(differ)
        print(
            f"{f.relative_to(args.work / 'this')}: {n} datasets, "
            f"{'SAME' if not differ else f'{len(differ)} DIFFER'}"
            + (f"; {len(only)} one-sided ({', '.join(only[:4])}...)" if only else "")
        )
        for d in differ[:10]:
            print(f"    {d}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
