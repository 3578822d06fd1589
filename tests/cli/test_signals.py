"""Ctrl-C through real processes: one stops cleanly with what is done (exit 130, the file
says interrupted); two still exit 130 without a traceback, and keep the old file. SIGTERM
and SIGHUP keep what Ctrl-C keeps, and exit 143 and 129."""

from __future__ import annotations

import signal

import h5py
import pytest
import yaml
from conftest import EXPERIMENTS
from signals import SIGINT, signal_when

# each stop signal and its conventional exit status (128 + the signal's number)
STOPS = [
    pytest.param(signal.SIGINT, 130, id="SIGINT"),
    pytest.param(signal.SIGTERM, 143, id="SIGTERM"),
    pytest.param(signal.SIGHUP, 129, id="SIGHUP"),
]


def long_walk(tmp_path, steps=2000):
    data = yaml.safe_load((EXPERIMENTS / "paper-flat.yaml").read_text())
    data["simulation"] = {"steps": steps}
    p = tmp_path / "walk.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(("sig", "status"), STOPS)
def test_one_stop_signal_in_simulate_keeps_the_steps_walked(tmp_path, sig, status):
    out = tmp_path / "walk.h5"
    code, _, err = signal_when(
        ["simulate", str(long_walk(tmp_path)), "-o", str(out)], b"walking", [sig]
    )
    assert code == status, err
    assert "Traceback" not in err and "interrupted after" in err
    with h5py.File(out) as f:
        g = f["trajectory"]
        assert g.attrs["interrupted"]
        assert 1 <= g.attrs["steps"] < 2000
        assert g.attrs["failure"] == ""
        assert f["events/step"][-1] <= g.attrs["steps"]


def test_two_ctrl_c_in_simulate_exit_130_and_keep_the_old_file(tmp_path):
    out = tmp_path / "walk.h5"
    out.write_bytes(b"the old file")
    code, _, err = signal_when(
        ["simulate", str(long_walk(tmp_path)), "-o", str(out)],
        b"walking",
        [SIGINT],
        then=(b"Ctrl-C again", [SIGINT]),
    )
    assert code == 130, err
    assert "Traceback" not in err
    assert out.read_bytes() == b"the old file"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize(("sig", "status"), STOPS[:2])
def test_one_stop_signal_in_evaluate_keeps_the_evaluations_done(tmp_path, sig, status):
    from typer.testing import CliRunner

    from pdwctl.cli import app

    gait = tmp_path / "gait.h5"
    made = CliRunner().invoke(
        app, ["find-gait", str(EXPERIMENTS / "paper-flat.yaml"), "-o", str(gait)]
    )
    assert made.exit_code == 0, made.output
    out = tmp_path / "eval.h5"
    code, _, err = signal_when(
        ["evaluate", "paper-uneven", "--policy", str(gait), "-o", str(out)],
        b"evaluating",
        [sig],
    )
    assert code == status, err
    assert "Traceback" not in err and "interrupted after" in err
    with h5py.File(out) as f:
        ev = f["evaluation"]
        assert ev.attrs["interrupted"]
        done = [(r, c) for r in ev for c in ev[r]]
        assert 1 <= len(done) < 9 * 2
        assert all(ev[r][c]["steps"].shape == (200,) for r, c in done)


@pytest.mark.parametrize(("sig", "status"), [STOPS[1], STOPS[2]])
def test_one_stop_signal_in_train_fal_keeps_the_trials_done(tmp_path, sig, status):
    from typer.testing import CliRunner

    from pdwctl.cli import app

    gait = tmp_path / "gait.h5"
    made = CliRunner().invoke(
        app, ["find-gait", str(EXPERIMENTS / "paper-flat.yaml"), "-o", str(gait)]
    )
    assert made.exit_code == 0, made.output
    data = yaml.safe_load((EXPERIMENTS / "paper-uneven.yaml").read_text())
    data["fal"] = {"variant": "paper", "trials": 100000, "low": -0.005, "high": 0.005}
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump(data))
    out = tmp_path / "fal.h5"
    code, _, err = signal_when(
        ["train-fal", str(exp), "--gait", str(gait), "-o", str(out)], b"best walk", [sig]
    )
    assert code == status, err
    assert "Traceback" not in err and "interrupted after" in err
    with h5py.File(out) as f:
        assert f["learning"].attrs["interrupted"]
        assert 1 <= f["learning"].attrs["trials"] < 100000
        assert f["learning/steps"].shape == (f["learning"].attrs["trials"],)
