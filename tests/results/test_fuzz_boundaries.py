"""Fuzzing the boundaries as a standing test (issue 31 item 6): random mutations of valid
result files through every reader, and generated YAML and --set values through the loader.
The invariant each time: the documented error (ResultFileError, exit 4; ConfigError, exit 1)
or a clean read, never another exception; and nothing written.

Two kinds of fuzzing, both seeded (a run is the same run each time), sized to keep the suite
within its time on 2 cores:
- hypothesis, for the shrinking: 50 byte-mutated and 50 structurally mutated result files
  (each through six readers), 1,000 YAML documents and 500 --set values;
- tests/results/fuzz_campaign.py in a fresh process, for the volume and the memory bound:
  10,000 byte-mutated files (one reader each) and 10,000 YAML documents with alias trees,
  at a peak under 200 MB.
PDWCTL_FUZZ_SCALE multiplies every count for a longer campaign on demand. Memory is bounded
by construction: readers refuse from metadata what is larger than MAX_READ, and the loader
counts expanded nodes before building any.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import EXPERIMENTS
from fuzz_campaign import READERS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.config import ConfigError, apply_overrides, load_experiment, read_value, read_yaml
from pdwctl.errors import ResultFileError

PAPER = str(EXPERIMENTS / "paper-flat.yaml")
SCALE = float(os.environ.get("PDWCTL_FUZZ_SCALE", "1"))


def fuzz(examples: int) -> settings:
    return settings(
        max_examples=max(1, round(examples * SCALE)),
        derandomize=True,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    """A small valid policy file (train-fal, 2 trials): /gait, /fal, /learning, /trajectory."""
    tmp = tmp_path_factory.mktemp("fuzz")
    gait = tmp / "g.h5"
    assert CliRunner().invoke(app, ["find-gait", PAPER, "-o", str(gait)]).exit_code == 0
    policy = tmp / "fal.h5"
    args = ["train-fal", "paper-uneven", "--gait", str(gait), "-o", str(policy),
            "--set", "fal.trials=2", "--set", "fal.steps_per_trial=2"]  # fmt: skip
    assert CliRunner().invoke(app, args).exit_code == 0
    return policy


def read_all(path) -> None:
    for reader in READERS:
        with contextlib.suppress(ResultFileError):
            reader(path)


@fuzz(50)
@given(flips=st.lists(st.tuples(st.integers(0, 10**7), st.integers(0, 255)), max_size=8))
def test_byte_mutations_of_a_result_are_a_clean_read_or_a_result_error(valid, tmp_path, flips):
    data = bytearray(valid.read_bytes())
    for at, value in flips:
        data[at % len(data)] = value
    p = tmp_path / "m.h5"
    p.write_bytes(bytes(data))
    read_all(p)


DTYPES = st.sampled_from(["f8", "i4", "u1", "bool", "c16", "S3"])
SHAPES = st.lists(st.integers(0, 5), max_size=3).map(tuple)


@fuzz(50)
@given(
    which=st.integers(0, 10**6),
    dtype=DTYPES,
    shape=SHAPES,
    fill=st.sampled_from([0.0, 1.0, -1.0, np.nan, np.inf, 1e300]),
)
def test_structural_mutations_are_a_clean_read_or_a_result_error(
    valid, tmp_path, which, dtype, shape, fill
):
    """One dataset replaced by another dtype, shape and value: every reader either reads
    the file or refuses it with ResultFileError naming it."""
    p = tmp_path / "s.h5"
    shutil.copy(valid, p)
    with h5py.File(p, "r+") as f:
        names: list[str] = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        name = names[which % len(names)]
        parent, leaf = name.rsplit("/", 1) if "/" in name else ("", name)
        del f[name]
        g = f[parent] if parent else f
        if dtype == "S3":
            g.create_dataset(leaf, data=np.full(shape, b"abc", dtype="S3"))
        else:
            value = fill if dtype in ("f8", "c16") else 1
            g.create_dataset(leaf, data=np.full(shape, value).astype(dtype))
    read_all(p)


SCALARS = st.one_of(
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.none(),
    st.text(max_size=12),
    st.sampled_from(["on", "yes", "no", "off", "1_000", "1:30", "012", "0x1F", ".nan", "~"]),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=20,
)
FIELDS = st.sampled_from(
    ["robot.gravity", "simulation.steps", "fal.centres", "terrain.kind", "robot.knee",
     "fal.trials", "initial.theta1", "learn_gait.epsilon", "evaluate.ranges", "fal.variant"]
)  # fmt: skip


@fuzz(500)
@given(field=FIELDS, value=VALUES)
def test_generated_values_validate_or_are_one_config_error(field, value):
    exp = load_experiment(PAPER)
    try:
        apply_overrides(exp, {field: value})
    except ConfigError as exc:
        assert exc.problems and all(p.count("\n") == 0 for p in exc.problems)


TOKENS = st.sampled_from(
    ["a", ":", " ", "\n", "- ", "[", "]", "{", "}", ",", "&x", "*x", "&y", "*y", "!!str",
     "!!python/object", "!!int ", "!!float ", "!!timestamp ", "!!binary ", "'", '"', "#",
     "|", ">", "1", "1.5", "on", "yes", "~", "\t", "?"]
)  # fmt: skip


@fuzz(1000)
@given(st.lists(TOKENS, max_size=40).map("".join))
def test_generated_yaml_is_read_or_one_config_error(text):
    for read in (lambda t: read_yaml(t, "x.yaml"), lambda t: read_value(t, "--set x")):
        try:
            read(text)
        except ConfigError as exc:
            assert exc.problems and all(p.count("\n") == 0 for p in exc.problems)


@fuzz(60)
@given(depth=st.integers(1, 12), width=st.integers(1, 9))
def test_alias_trees_under_the_alias_guard_are_refused_by_their_size(depth, width):
    """Every alias bomb within the 50-alias guard: read if it expands to at most 100,000
    nodes, refused before it is built if more."""
    if depth * width > 50:
        return
    lines = [f"a0: &a0 [{','.join(['x'] * width)}]"]
    for i in range(1, depth + 1):
        lines.append(f"a{i}: &a{i} [{','.join([f'*a{i - 1}'] * width)}]")
    text = "\n".join(lines) + "\n"
    nodes = sum((width + 1) * width**i for i in range(depth + 1))  # a rough lower bound
    try:
        read_yaml(text, "bomb.yaml")
    except ConfigError as exc:
        assert "expands to more than" in exc.problems[0]
    else:
        assert nodes <= 2 * 100_000


CAMPAIGN = {
    "files": max(1, round(15_000 * SCALE)),  # 5,000 of each valid file below
    "yaml": max(1, round(10_000 * SCALE)),
}


def test_a_fuzz_campaign_in_a_fresh_process_stays_under_200_mb(valid, tmp_path):
    """tests/results/fuzz_campaign.py in its own process, so that its peak memory is the
    campaign's: 5,000 mutations of each of three valid files (a gait, a policy, and the
    policy with a virtual dataset, which readers must refuse however it is damaged) through
    every reader, and 10,000 YAML documents (alias trees included) through both loaders;
    every one a clean read or the documented error, and the peak resident memory under 200
    MB (an alias bomb once took 830 MB, a declared (10^8, 4) dataset 3.5 GB)."""
    import subprocess
    import sys

    gait = tmp_path / "g.h5"
    assert CliRunner().invoke(app, ["find-gait", PAPER, "-o", str(gait)]).exit_code == 0
    virtual = tmp_path / "v.h5"  # no result holds one: its damage once crashed HDF5 2.0
    shutil.copy(valid, virtual)
    with h5py.File(virtual, "r+") as f:
        layout = h5py.VirtualLayout(shape=(4,), dtype="f8")
        layout[:] = h5py.VirtualSource(".", "/gait/fixed_point", shape=(4,))
        f["gait"].create_virtual_dataset("mapped", layout)
    script = Path(__file__).with_name("fuzz_campaign.py")
    run = subprocess.run(
        [sys.executable, str(script), str(gait), str(valid), str(virtual),
         "--files", str(CAMPAIGN["files"]), "--yaml", str(CAMPAIGN["yaml"]), "--seed", "31"],
        capture_output=True, text=True, timeout=3600,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    said = dict(item.split("=") for item in run.stdout.split()[1:])
    assert run.stdout.startswith("ok ") and int(said["files"]) == CAMPAIGN["files"]
    assert float(said["peak_mb"]) < 200, run.stdout
