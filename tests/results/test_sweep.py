"""Sweeps: local pool and Dask cluster agree; resume skips complete runs; failures recorded."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import EXPERIMENTS
from typer.testing import CliRunner

from pdwctl.cli import app


def sweep_file(tmp: Path, command: str, axes: dict, **base_fields) -> Path:
    exp = yaml.safe_load((EXPERIMENTS / "paper-flat.yaml").read_text())
    exp.update(base_fields)
    (tmp / "base.yaml").write_text(yaml.safe_dump(exp))
    p = tmp / "sweep.yaml"
    p.write_text(
        yaml.safe_dump({"name": "t", "experiment": "base.yaml", "command": command, "axes": axes})
    )
    return p


def rows(outdir: Path) -> list[dict]:
    with (outdir / "summary.csv").open() as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


@pytest.mark.slow
def test_learn_gait_seeds_agree_on_the_local_pool_and_a_cluster(tmp_path, cluster):
    spec = sweep_file(
        tmp_path, "learn-gait", {"seed": {"range": [0, 20]}}, learn_gait={"trials": 200}
    )
    runner = CliRunner()
    local = runner.invoke(app, ["sweep", str(spec), "-o", str(tmp_path / "local")])
    assert local.exit_code == 0, local.output
    dask = runner.invoke(
        app,
        [
            "sweep",
            str(spec),
            "-o",
            str(tmp_path / "dask"),
            "--scheduler",
            cluster.scheduler_address,
        ],
    )
    assert dask.exit_code == 0, dask.output
    a, b = rows(tmp_path / "local"), rows(tmp_path / "dask")
    assert len(a) == 20
    for ra, rb in zip(a, b, strict=True):
        assert (ra["seed"], ra["trials_to_gait"], ra["max_multiplier"]) == (
            rb["seed"],
            rb["trials_to_gait"],
            rb["max_multiplier"],
        )
    assert any(r["found"] == "True" for r in a)


def test_a_rerun_finishes_only_the_missing_runs(tmp_path):
    spec = sweep_file(tmp_path, "find-gait", {"actuators.hip_damping": [0.05, 0.1, 0.15, 0.2]})
    out = tmp_path / "out"
    runner = CliRunner()
    first = runner.invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert first.exit_code == 0 and first.stdout.startswith("4 done, 0 skipped")
    files = sorted((out / "runs").glob("*.h5"))
    assert len(files) == 4
    for f in files[1:3]:  # as if the sweep had been killed before these finished
        f.unlink()
    (out / "runs" / ".0003_partial.h5.part").write_bytes(b"half-written")
    again = runner.invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert again.exit_code == 0 and again.stdout.startswith("2 done, 2 skipped")
    assert {r["status"] for r in rows(out)} == {"done", "skipped"}


def test_a_failed_run_is_recorded_and_the_others_finish(tmp_path):
    spec = sweep_file(tmp_path, "find-gait", {"initial.theta1_dot": [-1.56, -0.3]})
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert result.exit_code == 7
    status = {r["initial.theta1_dot"]: (r["status"], r["error"]) for r in rows(out)}
    assert status["-1.56"][0] == "done"
    assert status["-0.3"][0] == "failed" and "falls_backward" in status["-0.3"][1]
    assert (out / "summary.h5").exists()


@pytest.mark.slow
def test_a_killed_sweep_resumes_with_only_the_missing_runs(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from conftest import ROOT

    spec = sweep_file(
        tmp_path, "find-gait", {"initial.theta1": [0.30, 0.31, 0.32, 0.33, 0.34, 0.35, 0.36, 0.37]}
    )
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pdwctl", "sweep", str(spec), "-o", str(out), "--workers", "1"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "runs").glob("*.h5"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its pool workers, as a crash would
    proc.wait()
    finished = len(list((out / "runs").glob("*.h5")))
    assert 2 <= finished < 8
    again = CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert again.exit_code == 0
    assert again.stdout.startswith(f"{8 - finished} done, {finished} skipped")


def test_a_typo_in_an_axis_is_refused_before_any_run(tmp_path):
    spec = sweep_file(tmp_path, "simulate", {"robot.trnk.mass": [0.5]})
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert result.exit_code == 1, result.output
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in result.output
    assert line.startswith(f"{spec}:") and "robot.trnk.mass: no experiment field robot.trnk" in line
    assert not out.exists()


def test_a_bad_axis_value_is_refused_with_its_place_not_run(tmp_path):
    spec = sweep_file(tmp_path, "find-gait", {"robot.trunk.mass": [0.5, -1]})
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert result.exit_code == 1
    assert (
        "robot.trunk.mass: Input should be greater than or equal to 0 (value -1)" in result.stderr
    )
    assert result.stderr.startswith(f"{spec}:")  # file:line:column of the axis
    assert not (out / "summary.csv").exists()


def test_integer_axes_stay_integers_and_names_use_the_whole_path(tmp_path):
    import h5py

    spec = sweep_file(tmp_path, "find-gait", {"seed": {"range": [0, 2]}, "robot.trunk.mass": [0.5]})
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (out / "runs").glob("*.h5"))
    # (the helper's YAML sorts the axes: robot.trunk.mass comes first)
    assert names == ["0000_robot.trunk.mass=0.5_seed=0.h5", "0001_robot.trunk.mass=0.5_seed=1.h5"]
    assert [r["seed"] for r in rows(out)] == ["0", "1"]
    with h5py.File(out / "summary.h5") as f:
        seed = f["sweep/axes/seed"]
        assert seed.dtype.kind == "i" and seed[()].tolist() == [0, 1]
        assert f["sweep/axes/robot.trunk.mass"][()].tolist() == [0.5, 0.5]
        run = f["sweep/run"]
        assert h5py.check_string_dtype(run.dtype).encoding == "utf-8"
        assert run.asstr()[0] == "0000_robot.trunk.mass=0.5_seed=0"


def test_a_changed_experiment_or_command_redoes_the_run_instead_of_keeping_it(tmp_path):
    import h5py

    spec = sweep_file(tmp_path, "simulate", {"seed": [0]})
    out = tmp_path / "out"
    runner = CliRunner()
    assert runner.invoke(app, ["sweep", str(spec), "-o", str(out)]).exit_code == 0
    again = runner.invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert again.stdout.startswith("0 done, 1 skipped")  # the same sweep: nothing to redo
    base = yaml.safe_load((tmp_path / "base.yaml").read_text())
    base["robot"]["gravity"] = 3.0
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    changed = runner.invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert changed.exit_code == 0
    assert changed.stdout.startswith("1 done (1 replaced stale or interrupted results), 0 skipped")
    (run,) = (out / "runs").glob("*.h5")
    with h5py.File(run) as f:
        assert "gravity: 3.0" in f.attrs["config_yaml"]
    other = sweep_file(tmp_path, "find-gait", {"seed": [0]})  # another command (and g 9.81)
    result = runner.invoke(app, ["sweep", str(other), "-o", str(out)])
    assert result.stdout.startswith("1 done (1 replaced"), result.output
    with h5py.File(run) as f:
        assert f.attrs["kind"] == "gait"


def test_an_interrupted_run_is_not_complete(tmp_path, monkeypatch):
    """A run whose learner stopped on Ctrl-C is recorded as interrupted, not done, and a re-run
    does it again."""
    from concurrent.futures import ThreadPoolExecutor

    from pdwctl.learning import gait
    from pdwctl.sweep import run_sweep

    spec = sweep_file(tmp_path, "learn-gait", {"seed": [0, 1]}, learn_gait={"trials": 3})
    out = tmp_path / "out"
    real = gait.learn_gait

    def stopped(exp, seed, *args, **kw):
        r = real(exp, seed, *args, **kw)
        r.interrupted = seed == 1  # as if Ctrl-C had reached this run's worker
        return r

    monkeypatch.setattr(gait, "learn_gait", stopped)
    with ThreadPoolExecutor(1) as pool:
        first = run_sweep(spec, out, pool)
    assert [o.status for o in first] == ["done", "interrupted"]
    assert [r["status"] for r in rows(out)] == ["done", "interrupted"]
    monkeypatch.setattr(gait, "learn_gait", real)
    with ThreadPoolExecutor(1) as pool:
        second = run_sweep(spec, out, pool)
    assert [o.status for o in second] == ["skipped", "done"]


@pytest.mark.slow
def test_pool_workers_do_not_outlive_a_killed_driver(tmp_path):
    """SIGKILL to the sweep's driver alone: its pool workers end too (they used to wait for
    ever, 170 MB each)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    import uuid

    from conftest import ROOT

    spec = sweep_file(tmp_path, "learn-gait", {"seed": list(range(8))})
    mark = uuid.uuid4().hex
    proc = subprocess.Popen(
        [sys.executable, "-m", "pdwctl", "sweep", str(spec), "-o", str(tmp_path / "o")],
        cwd=ROOT,
        env={**os.environ, "PDWCTL_TEST_MARK": mark},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def marked() -> list[int]:
        pids = []
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                with open(f"/proc/{pid}/environ", "rb") as fh:
                    if f"PDWCTL_TEST_MARK={mark}".encode() in fh.read():
                        pids.append(int(pid))
            except OSError:
                continue
        return [p for p in pids if p != proc.pid]

    while len(marked()) < 2 and proc.poll() is None:  # the driver and its two workers are up
        time.sleep(0.1)
    assert proc.poll() is None and marked()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 60  # a bound on waiting, not a speed being measured
    while marked() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert marked() == []


@pytest.mark.parametrize(
    "address, says", [("not an address", "not an address"), ("tcp://127.0.0.1:1", "no scheduler")]
)
def test_a_scheduler_that_is_not_there_is_exit_16_in_one_line(tmp_path, address, says):
    """Both were internal errors (exit 70): distributed's ValueError and its connect timeout.
    Each in its own process: a Client that failed on a bad address leaves distributed's
    state broken for the next Client in that process (a CLI process makes one)."""
    import os
    import subprocess
    import sys

    spec = sweep_file(tmp_path, "simulate", {"seed": [0]})
    out = tmp_path / "out"
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}
    cmd = [sys.executable, "-m", "pdwctl", "sweep", str(spec), "-o", str(out)]
    result = subprocess.run([*cmd, "--scheduler", address], capture_output=True, text=True, env=env)
    assert result.returncode == 16, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"--scheduler {address}: {says}"), lines
    assert not (out / "summary.csv").exists()


def test_an_experiment_given_as_a_sweep_and_a_sweep_as_an_experiment_say_so(tmp_path):
    """Each had printed a dozen lines of missing and unknown fields."""
    spec = sweep_file(tmp_path, "simulate", {"seed": [0]})
    runner = CliRunner()
    for args, says in (
        (["sweep", str(EXPERIMENTS / "paper-flat.yaml")], "an experiment, not a sweep file"),
        (["validate", str(spec)], "a sweep file (experiment, command, axes), not an experiment"),
        (["simulate", str(spec)], f"`pdwctl sweep {spec}` runs it"),
    ):
        result = runner.invoke(app, args)
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 1 and len(lines) == 1 and says in lines[0], result.output


def test_the_seed_axis_sets_each_commands_own_seed_and_the_file_records_it(tmp_path):
    """simulate's seed axis had been a label only: every run walked terrain.seed's floor (the
    base's), so a sweep over seeds repeated one walk under different names; learn-gait's run
    files named the base's seed in their resolved experiment."""
    import h5py

    spec = tmp_path / "s.yaml"
    spec.write_text(
        f"name: s\nexperiment: {EXPERIMENTS / 'paper-uneven.yaml'}\ncommand: simulate\n"
        "axes: {seed: [3, 4], simulation.steps: [3]}\n"
    )
    out = tmp_path / "out"
    assert CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out)]).exit_code == 0
    walks = []
    for seed, run in zip((3, 4), sorted((out / "runs").glob("*.h5")), strict=True):
        with h5py.File(run) as f:
            assert f.attrs["seed"] == seed
            assert yaml.safe_load(f.attrs["config_yaml"])["terrain"]["seed"] == seed
            walks.append(f["trajectory/q"][()])
    assert walks[0].shape != walks[1].shape or not np.array_equal(*walks)  # two floors
    bad = sweep_file(tmp_path, "learn-gait", {"seed": [0, -1]})  # checked as learn_gait.seed
    result = CliRunner().invoke(app, ["sweep", str(bad), "-o", str(tmp_path / "b")])
    assert result.exit_code == 1, result.output
    assert "learn_gait.seed: Input should be greater than or equal to 0 (value -1)" in result.stderr
    assert result.stderr.startswith(f"{bad}:")  # the seed axis's place
    assert not (tmp_path / "b" / "summary.csv").exists()
