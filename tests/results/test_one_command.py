"""One command object (app.commands) behind the CLI and the sweep runner: the same run gives
the same result file either way. Each test is a disagreement the two copies once had, run
once through the CLI and once through a sweep:

- a sweep's evaluate refused a learn-gait or find-gait policy that `pdwctl evaluate` takes;
- a sweep's evaluation file had no /evaluation@interrupted;
- the sweep's train-fal headline averaged the last 20 trials, not fal.learned_window."""

from __future__ import annotations

import csv
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np
import pytest
import yaml
from conftest import EXPERIMENTS
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.sweep import run_sweep

# what differs between two files of one run by design: when and how each was made
PROVENANCE = {"created", "command"}


def _contents(path) -> dict:
    """Every dataset's values and every attribute, by path, except the provenance and a sweep
    run's own marks (fingerprint, interrupted, headline)."""
    out = {}
    with h5py.File(path) as f:
        for k, v in f.attrs.items():
            if k not in PROVENANCE and not k.startswith(("run_", "headline/")):
                out[f"@{k}"] = v

        def visit(name, obj):
            for k, v in obj.attrs.items():
                if k not in ("DIMENSION_LIST", "REFERENCE_LIST"):
                    out[f"{name}@{k}"] = v
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]

        f.visititems(visit)
    return out


def assert_same_file(a, b) -> None:
    ca, cb = _contents(a), _contents(b)
    assert sorted(ca) == sorted(cb)
    for key in ca:
        x, y = np.asarray(ca[key]), np.asarray(cb[key])
        if x.dtype.kind in "fc":
            np.testing.assert_array_equal(x, y, err_msg=key)  # NaN equal to NaN, bit for bit
        else:
            assert x.tolist() == y.tolist(), key


def _experiment(tmp_path, changes: dict) -> object:
    data = yaml.safe_load((EXPERIMENTS / "paper-uneven.yaml").read_text())
    for dotted, value in changes.items():
        section, name = dotted.split(".")
        data.setdefault(section, {})[name] = value
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _swept(tmp_path, command: str, axes: dict, **inputs) -> tuple:
    """The one run of a sweep of ``command`` over ``axes`` (a thread: the driver's disk):
    its file and its summary row."""
    spec = {"name": "one", "experiment": "exp.yaml", "command": command, "axes": axes, **inputs}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "swept"
    with ThreadPoolExecutor(1) as pool:
        (outcome,) = run_sweep(path, out, pool)
    assert outcome.status == "done", outcome.error
    with open(out / "summary.csv", newline="", encoding="utf-8") as f:
        (row,) = list(csv.DictReader(f))
    return out / "runs" / f"{outcome.run.slug}.h5", row


@pytest.fixture
def gait(found_gait):
    return found_gait


EVALUATE = {"evaluate.terrains": 2, "evaluate.steps": 8, "evaluate.seed": 3}


def test_evaluate_of_a_gait_file_is_one_file_through_the_cli_and_a_sweep(tmp_path, gait):
    exp = _experiment(tmp_path, EVALUATE)
    cli = tmp_path / "cli.h5"
    res = CliRunner().invoke(app, ["evaluate", str(exp), "--policy", str(gait), "-o", str(cli)])
    assert res.exit_code == 0, res.output
    swept, row = _swept(tmp_path, "evaluate", {"seed": [3]}, policy=str(gait))
    assert_same_file(cli, swept)
    with h5py.File(swept) as f:
        assert f["evaluation"].attrs["interrupted"] == np.False_  # docs/results.md's promise
        for rng_name, controllers in f["evaluation"].items():
            for name, g in controllers.items():
                assert float(row[f"{rng_name}/{name}"]) == g.attrs["success_rate"]


def test_train_fal_and_evaluate_of_its_policy_are_one_file_each_way(tmp_path, gait):
    changes = {"fal.trials": 12, "fal.steps_per_trial": 6, "fal.learned_window": 5, **EVALUATE}
    exp = _experiment(tmp_path, changes)
    cli = tmp_path / "fal.h5"
    args = ["train-fal", str(exp), "--gait", str(gait), "--seed", "4", "-o", str(cli)]
    res = CliRunner().invoke(app, args)
    assert res.exit_code in (0, 130), res.output
    swept, row = _swept(tmp_path, "train-fal", {"seed": [4]}, gait=str(gait))
    assert_same_file(cli, swept)
    with h5py.File(cli) as f:  # the learned criterion's window, not a literal 20
        last = f["learning/steps"][-5:]
    assert float(row["mean_steps_last_window"]) == pytest.approx(float(np.mean(last)))

    cli_eval = tmp_path / "eval.h5"
    res = CliRunner().invoke(app, ["evaluate", str(exp), "--policy", str(cli), "-o", str(cli_eval)])
    assert res.exit_code == 0, res.output
    (tmp_path / "swept").rename(tmp_path / "swept-fal")
    swept_eval, _ = _swept(tmp_path, "evaluate", {"seed": [3]}, policy=str(cli))
    assert_same_file(cli_eval, swept_eval)
