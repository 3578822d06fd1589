from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import settings

from pdwctl.config import Experiment, apply_overrides, load_experiment
from pdwctl.walker.engine import Engine

# No wall-clock deadline on property tests: hypothesis fails an example slower than 200 ms
# by default, which a first call into compiled code or a loaded CI machine can be.
settings.register_profile("pdwctl", deadline=None)
settings.load_profile("pdwctl")

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "experiments"
# analyze at a size for tests: two floor ranges, a few short walks, small bounds
SMALL_ANALYZE = [
    "--set", "analyze.walks=6", "--set", "analyze.max_steps=40",
    "--set", "analyze.ranges=[[steps, -0.02, 0.01], [steps, -0.04, 0.02]]",
    "--set", "analyze.bound_floors=2", "--set", "analyze.trial_budget=10",
    "--set", "analyze.step_steps=8",
]  # fmt: skip


def experiment(name: str, **overrides: object) -> Experiment:
    exp = load_experiment(EXPERIMENTS / f"{name}.yaml")
    return apply_overrides(exp, overrides) if overrides else exp


def engine(exp: Experiment) -> Engine:
    return exp.engine()


def result_datasets(path: Path) -> dict[str, object]:
    """Every dataset of a result file, as bytes, and every attribute but the provenance (the
    command line and the time), as its repr: two files of the same numbers compare equal."""
    out: dict[str, object] = {}
    skip = {"created", "command"}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            data = np.asarray(obj[()])
            out[name] = repr(data.tolist()).encode() if data.dtype.kind == "O" else data.tobytes()
        out.update({f"{name}@{k}": repr(v) for k, v in obj.attrs.items() if k not in skip})

    with h5py.File(path) as f:
        out.update({f"@{k}": repr(v) for k, v in f.attrs.items() if k not in skip})
        f.visititems(visit)
    return out


@pytest.fixture(scope="session")
def paper() -> Experiment:
    return experiment("paper-flat")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def learned_gait(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """reproduce's first target gait: learn-gait seed 0 on paper-flat, through the CLI."""
    from typer.testing import CliRunner

    from pdwctl.cli import app

    gait = tmp_path_factory.mktemp("gait") / "gait.h5"
    args = ["learn-gait", str(EXPERIMENTS / "paper-flat.yaml"), "--seed", "0", "-o", str(gait)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return gait


@pytest.fixture(scope="session")
def found_gait(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """find-gait on paper-flat, through the CLI: a target gait in a second (no learning)."""
    from typer.testing import CliRunner

    from pdwctl.cli import app

    gait = tmp_path_factory.mktemp("found") / "gait.h5"
    result = CliRunner().invoke(
        app, ["find-gait", str(EXPERIMENTS / "paper-flat.yaml"), "-o", str(gait)]
    )
    assert result.exit_code == 0, result.output
    return gait


@pytest.fixture(scope="session")
def walking_policy(tmp_path_factory: pytest.TempPathFactory, learned_gait: Path) -> Path:
    """A FAL policy that walks some uneven floors: reproduce's first fal-moderate run (train-fal
    seed 0 of experiments/fal-moderate.yaml, 400 trials on ±1 cm floors, on the learned gait),
    through the CLI. (The paper's setting, −4/+2 cm `steps` floors, gives a policy that walks
    none of them, which would make the deploy tests compare 0 with 0.)"""
    from typer.testing import CliRunner

    from pdwctl.cli import app

    fal = tmp_path_factory.mktemp("walking") / "fal.h5"
    exp = str(EXPERIMENTS / "fal-moderate.yaml")
    args = ["train-fal", exp, "--gait", str(learned_gait), "--seed", "0", "-o", str(fal)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return fal


@pytest.fixture(autouse=True)
def _benches_end_with_their_test():
    yield
    from bench import Bench

    for bench in Bench.running:
        bench.stop.set()
    for bench in Bench.running:
        bench.thread.join(timeout=30)  # a bound on a hung thread, not a speed
    Bench.running.clear()
