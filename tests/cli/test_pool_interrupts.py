"""Ctrl-C across worker pools (execution.gather), through real processes and real pools of 2
workers, with the signal sent to the whole process group as a terminal's Ctrl-C is.

One Ctrl-C: the queued work is cancelled, the runs in hand stop after their trial, what is
done is written (a sweep's summary with statuses, a multi-seed file marked interrupted), the
command that resumes is printed, exit 130, no traceback, no process left. Two: an exit within
2 s of the second, and still no traceback and no process left."""

from __future__ import annotations

import re

import h5py
import pytest
import yaml
from conftest import EXPERIMENTS
from signals import SIGINT, group_gone, signal_when

SECOND_CTRL_C_EXIT_S = 2.0  # the bound: the second Ctrl-C ends at once
HANG_S = 180  # silence that only a hang explains: each of these runs for seconds


def some_done(total: int) -> re.Pattern[bytes]:
    """The progress bar once a run or seed has finished and most are still to come (a bar
    may skip a count when two finish at once)."""
    return re.compile(rb"\b[1-3]/%d\b" % total)


def _sweep_file(tmp_path, runs=8):
    exp = yaml.safe_load((EXPERIMENTS / "paper-flat.yaml").read_text())
    exp["learn_gait"] = {**exp.get("learn_gait", {}), "trials": 400}
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(exp))
    spec = {
        "name": "pool-interrupt",
        "experiment": "exp.yaml",
        "command": "learn-gait",
        "axes": {"seed": {"range": [0, runs]}},
    }
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _gone_cleanly(code: int, err: str, pid: int) -> None:
    assert code == 130, err
    assert "Traceback" not in err, err
    assert group_gone(pid), "a pool worker outlived its command"


def _statuses(summary) -> list[str]:
    import csv

    with open(summary, newline="", encoding="utf-8") as f:
        return [row["status"] for row in csv.DictReader(f)]


def one_ctrl_c(args: list[str], marker: re.Pattern[bytes] | bytes = some_done(8)) -> str:
    """``pdwctl args`` on a pty, one Ctrl-C to its group once ``marker`` shows: it must end
    with 130, no traceback and no process left. Returns what it said."""
    t: dict = {}
    code, _, err = signal_when(args, marker, [SIGINT], group=True, limit=HANG_S, timings=t)
    _gone_cleanly(code, err, t["pid"])
    return err


def test_one_ctrl_c_on_a_sweep_keeps_the_runs_done_and_its_resume_finishes_it(tmp_path):
    sweep, out = _sweep_file(tmp_path), tmp_path / "out"
    err = one_ctrl_c(["sweep", str(sweep), "-o", str(out), "--workers", "2"])
    statuses = _statuses(out / "summary.csv")
    assert len(statuses) == 8 and statuses.count("not started") >= 1, statuses
    assert set(statuses) <= {"done", "interrupted", "not started"}, statuses
    resume = re.search(r"resume with: (pdwctl sweep \S+ -o \S+)", err)
    assert resume, err
    kept = sorted(p.name for p in (out / "runs").iterdir())
    assert len(kept) == statuses.count("done") + statuses.count("interrupted")

    from typer.testing import CliRunner

    from pdwctl.cli import app

    again = CliRunner().invoke(app, resume.group(1).split()[1:])
    assert again.exit_code in (0, 3), again.output  # 3: a seed with no gait in 400 trials
    assert set(_statuses(out / "summary.csv")) <= {"done", "skipped"}
    assert f"{statuses.count('done')} skipped" in again.output


@pytest.mark.parametrize(
    ("args", "marker"),
    [
        pytest.param(["sweep", "{sweep}", "-o", "{out}"], some_done(8), id="sweep"),
        pytest.param(
            ["learn-gait", "paper-flat", "--seeds", "8", "-o", "{out}.h5"], some_done(8), id="seeds"
        ),
    ],
)
def test_two_ctrl_c_end_at_once_with_no_traceback_and_no_worker_left(tmp_path, args, marker):
    fill = {"sweep": str(_sweep_file(tmp_path)), "out": str(tmp_path / "out")}
    t: dict = {}
    code, _, err = signal_when(
        [a.format(**fill) for a in args] + ["--workers", "2"],
        marker,
        [SIGINT],
        then=(b"Ctrl-C again", [SIGINT]),
        group=True,
        limit=HANG_S,
        timings=t,
    )
    _gone_cleanly(code, err, t["pid"])
    assert t["ended"] - t["signalled"] < SECOND_CTRL_C_EXIT_S, err


def test_one_ctrl_c_on_learn_gait_seeds_writes_the_seeds_that_ran(tmp_path):
    out = tmp_path / "seeds.h5"
    err = one_ctrl_c(["learn-gait", "paper-flat", "--seeds", "8", "--workers", "2", "-o", str(out)])
    with h5py.File(out) as f:
        g = f["seeds"]
        assert g.attrs["interrupted"]
        ran = [int(s) for s in g["seed"][()]]
        left = [int(s) for s in str(g.attrs["not_started"]).split(", ") if s]
        assert left and sorted(ran + left) == sorted(set(ran + left))
        assert set(ran + left) <= set(range(8)) and len(ran) >= 1
        assert g["interrupted"].shape == (len(ran),)
    assert f"resume with: pdwctl learn-gait paper-flat --resume {out}" in err, err


def test_one_ctrl_c_on_train_fal_seeds_writes_the_seeds_that_ran(tmp_path, found_gait):
    out = tmp_path / "fal.h5"
    args = ["train-fal", "paper-uneven", "--gait", str(found_gait), "--seeds", "8"]
    err = one_ctrl_c([*args, "--workers", "2", "--set", "fal.trials=300", "-o", str(out)])
    with h5py.File(out) as f:
        g = f["learning"]
        assert g.attrs["interrupted"] and g.attrs["not_started"]
        trials = g["trials_all"][()]
        steps = g["steps_all"][()]
        assert steps.shape == (trials.size, trials.max())
        for n, row in zip(trials, steps, strict=True):  # a seed stopped early is padded
            assert (row[n:] == -1).all() and (row[:n] >= 0).all()
    assert f"--gait {found_gait} --resume {out} --set fal.trials=300" in err, err


def test_one_ctrl_c_on_reproduce_keeps_the_stage_and_says_how_to_resume(tmp_path):
    out = tmp_path / "repro"
    err = one_ctrl_c(
        ["reproduce", "--quick", "--workers", "2", "-o", str(out)], b"learn-gait: 1/3 runs"
    )
    assert f"resume with: pdwctl reproduce --quick -o {out}" in err, err
    statuses = _statuses(out / "learn-gait" / "summary.csv")
    assert "done" in statuses and set(statuses) <= {"done", "interrupted", "not started"}
    assert not (out / "REPORT.md").exists()
