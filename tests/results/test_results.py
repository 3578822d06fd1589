"""Result files follow docs/results.md, are written atomically and are reproducible."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import EXPERIMENTS
from typer.testing import CliRunner

from pdwctl import files, results
from pdwctl.cli import app
from pdwctl.config import parse_experiment
from pdwctl.errors import WriteError

PAPER = str(EXPERIMENTS / "paper-flat.yaml")


@pytest.fixture(scope="module")
def sim_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "walk.h5"
    result = CliRunner().invoke(app, ["simulate", PAPER, "--steps", "3", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("3 steps, ")
    return out


def test_simulation_file_follows_the_contract(sim_file):
    with h5py.File(sim_file) as f:
        for key in (
            "format_version",
            "pdwctl_version",
            "kind",
            "command",
            "created",
            "seed",
            "config_yaml",
        ):
            assert key in f.attrs
        assert f.attrs["kind"] == "simulation"
        assert f.attrs["format_version"] == 1
        parse_experiment(f.attrs["config_yaml"])  # the run can be repeated from the file
        g = f["trajectory"]
        n = g["t"].shape[0]
        for name, cols in (
            ("q", 6),
            ("qd", 6),
            ("actuators", 6),
            ("foothold", 2),
            ("ground_force", 2),
        ):
            assert g[name].shape == (n, cols)
        for name in ("phase", "stance_leg"):
            assert g[name].shape == (n,)
        assert set(np.unique(g["phase"][()])) == {1, 2, 3}
        assert np.min(np.diff(g["t"][()])) >= 0
        assert n / g["t"][-1] >= 200  # the default record rate
        t = g["t"][()]
        for k, when in enumerate(f["events"]["t"][()]):  # both ends of every phase, exactly
            hits = np.flatnonzero(t == when)
            assert hits.size, f"no sample at event {k}, t = {when}"
            np.testing.assert_array_equal(g["q"][hits[0]], f["events"]["q_minus"][k])
        assert g.attrs["steps"] == 3 and g.attrs["failure"] == ""
        assert g.attrs["distance"] > 0.9
        assert g.attrs["cost_of_transport"] > 0
        e = f["events"]
        kinds = e["kind"][()].tolist()
        assert kinds == [b"M", b"F", b"C"] * 3
        for name in ("q_minus", "qd_minus", "q_plus", "qd_plus"):
            assert e[name].shape == (9, 6)
        c = kinds.index(b"C")
        # q_plus of C is in the new stance leg's labels
        assert e["q_plus"][c, 2] == pytest.approx(e["q_minus"][c, 3])
        assert e["q_plus"][c, 3] == pytest.approx(e["q_minus"][c, 2])


def test_same_experiment_same_numbers(sim_file, tmp_path):
    again = tmp_path / "again.h5"
    CliRunner().invoke(app, ["simulate", PAPER, "--steps", "3", "-o", str(again)])
    with h5py.File(sim_file) as a, h5py.File(again) as b:
        for name in ("t", "q", "qd", "ground_force"):
            np.testing.assert_array_equal(a["trajectory"][name][()], b["trajectory"][name][()])


def test_a_recorded_compass_step_takes_at_most_40_kb_at_the_defaults(tmp_path):
    # the 1 kHz default wrote 163 kB a step: a 10,000-step walk was 1.6 GB
    sizes = {}
    for steps in (10, 30):
        out = tmp_path / f"c{steps}.h5"
        result = CliRunner().invoke(
            app, ["simulate", "compass-gait", "--steps", str(steps), "-o", str(out)]
        )
        assert result.exit_code == 0, result.output
        sizes[steps] = out.stat().st_size
    per_step = (sizes[30] - sizes[10]) / 20
    assert 10_000 < per_step <= 40_000


def test_failed_write_leaves_nothing_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "r.h5"
    target.write_bytes(b"precious")
    with pytest.raises(RuntimeError), results.result_file(target, "simulation", 0, "x: 1") as f:
        f.create_dataset("a", data=[1])
        raise RuntimeError("crash half-way")
    assert target.read_bytes() == b"precious"
    assert list(tmp_path.iterdir()) == [target]


def test_find_gait_writes_gait_group(tmp_path):
    out = tmp_path / "gait.h5"
    result = CliRunner().invoke(app, ["find-gait", PAPER, "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "stable" in result.stdout
    with h5py.File(out) as f:
        g = f["gait"]
        assert g["state"].shape == (3, 4)
        assert g["actions"].shape == (3, 6)
        assert g["fixed_point"].shape == (4,)
        assert g["multipliers"].dtype.kind == "c"
        for key in ("step_length", "step_period", "speed", "cost_of_transport"):
            assert key in g.attrs
        assert g.attrs["speed"] == pytest.approx(g.attrs["step_length"] / g.attrs["step_period"])


def test_find_gait_without_a_gait_says_so(tmp_path):
    text = (
        (EXPERIMENTS / "paper-flat.yaml")
        .read_text()
        .replace("theta1_dot: -1.56", "theta1_dot: -0.3")
    )
    p = tmp_path / "nogait.yaml"
    p.write_text(text)
    result = CliRunner().invoke(app, ["find-gait", str(p), "-o", str(tmp_path / "g.h5")])
    assert result.exit_code == 3
    assert "falls_backward" in result.stderr
    assert not (tmp_path / "g.h5").exists()


def test_plot_and_animate(sim_file, tmp_path):
    runner = CliRunner()
    out = tmp_path / "figs"
    result = runner.invoke(app, ["plot", str(sim_file), "-o", str(out)])
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["hip_angles.png", "hip_phase_portrait.png", "knee_angles.png"]
    gif = tmp_path / "walk.gif"
    result = runner.invoke(app, ["animate", str(sim_file), "-o", str(gif), "--fps", "10"])
    assert result.exit_code == 0, result.output
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames >= 10


def test_plot_refuses_a_foreign_file(tmp_path):
    p = tmp_path / "x.h5"
    with h5py.File(p, "w") as f:
        f["a"] = 1
    result = CliRunner().invoke(app, ["plot", str(p)])
    assert result.exit_code == 4  # not 2: that is click's usage error
    assert "not a pdwctl result" in result.stderr


def test_atomic_writes_use_unique_temporary_names_and_leave_none(tmp_path, monkeypatch):
    """export, --c-header, REPORT.md and the sweep summary shared one fixed temporary name."""
    import os

    names = []
    real = os.replace

    def spy(src, dst):
        names.append(os.path.basename(src))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    for _ in range(2):
        files.atomic_write(tmp_path / "a.bin", b"x")
    assert len(set(names)) == 2 and (tmp_path / "a.bin").read_bytes() == b"x"

    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(WriteError, match=r"a.bin: could not write it \(No space left on dev"):
        files.atomic_write(tmp_path / "a.bin", b"y")
    assert (tmp_path / "a.bin").read_bytes() == b"x"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]


def test_plot_and_animate_leave_no_partial_files_or_empty_folders(sim_file, tmp_path, monkeypatch):
    """animate left .X.gif.part.gif on error while saying nothing was written; plot made its
    folder before finding it had nothing to draw."""
    from matplotlib.animation import FuncAnimation

    foreign = tmp_path / "x.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["format_version"] = 1
        f["a"] = 1
    figs = tmp_path / "figs"
    assert CliRunner().invoke(app, ["plot", str(foreign), "-o", str(figs)]).exit_code == 4
    assert not figs.exists()

    def broken(self, *args, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(FuncAnimation, "save", broken)
    gifs = tmp_path / "gifs"
    gifs.mkdir()
    result = CliRunner().invoke(app, ["animate", str(sim_file), "-o", str(gifs / "w.gif")])
    assert result.exit_code == 8 and "w.gif: could not write it" in result.stderr
    assert list(gifs.iterdir()) == []
    import gc

    del result  # its traceback holds the unsaved animation, which goes now, under this
    gc.collect()  # test's warning filters (animate's own filter is this test's alone)


def test_an_animation_that_cannot_be_written_is_one_line_of_error(sim_file, tmp_path):
    """After the one-line error, matplotlib warned at exit that the animation 'was deleted
    without rendering anything' (four more lines). The disk fills while the GIF is saved (a
    path that cannot take a file is refused before any frame is drawn, exit 1)."""
    out = tmp_path / "walk.gif"
    full_disk = (
        "import sys\n"
        "from matplotlib.animation import FuncAnimation\n"
        "def save(self, *args, **kw):\n"
        "    raise OSError(28, 'No space left on device')\n"
        "FuncAnimation.save = save\n"
        "from pdwctl.cli import main\n"
        "sys.argv = ['pdwctl', *sys.argv[1:]]\n"
        "main()\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", full_disk, "animate", str(sim_file), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 8, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{out}: could not write it ("), lines


def test_a_killed_writers_temporary_is_removed_by_the_next_write(tmp_path):
    """SIGKILL leaves the temporary (no finally runs); the next write of the same file removes
    it, and leaves a live writer's alone."""
    import os
    import signal
    import subprocess
    import sys

    target = tmp_path / "run.h5"
    target.write_bytes(b"old")
    code = (
        "import sys, time\n"
        "from pdwctl import files\n"
        f"with files.replacing({str(target)!r}) as tmp:\n"
        "    tmp.write_bytes(b'half')\n"
        "    print(tmp, flush=True)\n"
        "    time.sleep(600)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    left = Path(child.stdout.readline().strip())
    assert left.exists()
    live = tmp_path / f".run.h5.{os.getpid()}.abc.part"  # a live writer's (ours)
    live.write_bytes(b"")
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert left.exists() and target.read_bytes() == b"old"  # the kill left it

    with files.replacing(target) as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    assert not left.exists()
    assert live.exists()


def test_show_tells_what_a_result_is_and_gives_back_the_experiment_to_repeat_it(sim_file, tmp_path):
    import json

    r = CliRunner().invoke(app, ["show", str(sim_file)])
    assert r.exit_code == 0, r.output
    assert "simulation result" in r.stdout and "/trajectory" in r.stdout
    assert "steps = 3" in r.stdout
    r = CliRunner().invoke(app, ["show", str(sim_file), "--json"])
    d = json.loads(r.stdout)
    assert d["provenance"]["kind"] == "simulation" and d["provenance"]["seed"] == 0
    assert d["groups"]["trajectory"]["datasets"]["q"]["shape"][1] == 6
    # the experiment the file holds repeats the run, number for number
    exp = tmp_path / "again.yaml"
    assert CliRunner().invoke(app, ["show", str(sim_file), "--config", str(exp)]).exit_code == 0
    again = tmp_path / "again.h5"
    r = CliRunner().invoke(app, ["simulate", str(exp), "--steps", "3", "-o", str(again)])
    assert r.exit_code == 0, r.output
    with h5py.File(sim_file) as a, h5py.File(again) as b:
        np.testing.assert_array_equal(a["trajectory/q"][()], b["trajectory/q"][()])


def test_show_refuses_what_is_not_a_result(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5")
    r = CliRunner().invoke(app, ["show", str(junk)])
    assert r.exit_code == 4 and "not an HDF5 file" in r.stderr


@pytest.mark.parametrize(
    ("args", "kind"),
    [(["find-gait", PAPER], "gait"), (["learn-gait", "compass-gait"], "gait")],
    ids=["find-gait", "learn-gait"],
)
def test_json_puts_the_written_result_on_stdout_and_the_report_on_stderr(tmp_path, args, kind):
    import json

    out = tmp_path / "r.h5"
    r = CliRunner().invoke(app, [*args, "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)  # stdout is the JSON alone
    assert d["file"] == str(out) and d["provenance"]["kind"] == kind
    assert "stable" in d["groups"]["gait"]["attributes"]
    assert "fixed point s*" in r.stderr


def test_plot_draws_a_gait_files_limit_cycle_and_a_sweeps_figures_against_its_axis(tmp_path):
    gait = tmp_path / "g.h5"
    assert CliRunner().invoke(app, ["find-gait", "compass-gait", "-o", str(gait)]).exit_code == 0
    r = CliRunner().invoke(app, ["plot", str(gait), "-o", str(tmp_path / "g")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "g" / "limit_cycle.png").stat().st_size > 10_000
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(
        f"name: s\nexperiment: {PAPER}\ncommand: simulate\naxes: {{simulation.steps: [1, 2, 3]}}\n"
    )
    assert CliRunner().invoke(app, ["sweep", str(sweep), "-o", str(tmp_path / "sw")]).exit_code == 0
    summary = tmp_path / "sw" / "summary.h5"
    r = CliRunner().invoke(app, ["plot", str(summary), "-o", str(tmp_path / "swf")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "swf" / "sweep.png").stat().st_size > 10_000


def test_figure_captions_name_the_run_and_how_it_ended(sim_file, tmp_path):
    from pdwctl.plots import caption
    from pdwctl.walker.terrain import FloorRange

    assert caption(sim_file) == "paper-flat, seed 0: walked 3 steps"
    out = tmp_path / "off.h5"
    args = ["simulate", PAPER, "--set", "robot.foot.half_angle=0.2", "-o", str(out)]
    assert CliRunner().invoke(app, args).exit_code == 0
    assert caption(out) == "paper-flat, seed 0: off foot at step 1"
    assert FloorRange("uniform", -0.01, 0.01).label == "±1 cm (uniform)"
    assert FloorRange.from_name("steps_-0.04_0.02").label == "−4/+2 cm (steps)"


def test_a_file_of_several_seeds_says_which(found_gait, tmp_path):
    """Multi-seed files and sweep summaries said "seed 0" (issue 33): their root `seeds`
    holds every seed they are of, and `show` names them."""
    fal = tmp_path / "fal.h5"
    args = ["train-fal", str(EXPERIMENTS / "paper-uneven.yaml"), "--gait", str(found_gait)]
    r = CliRunner().invoke(
        app, [*args, "--seeds", "2", "--workers", "1", "--set", "fal.trials=2", "-o", str(fal)]
    )
    assert r.exit_code == 0, r.output
    sweep = tmp_path / "s.yaml"
    sweep.write_text(
        f"name: s\nexperiment: {PAPER}\ncommand: simulate\n"
        "axes: {seed: [3, 4], simulation.steps: [1, 2]}\n"
    )
    r = CliRunner().invoke(app, ["sweep", str(sweep), "-o", str(tmp_path / "sw"), "--workers", "1"])
    assert r.exit_code == 0, r.output
    summary = tmp_path / "sw" / "summary.h5"
    for path, seeds, shown in ((fal, [0, 1], "seeds 0–1"), (summary, [3, 4], "seeds 3–4")):
        assert list(results.root_attrs(path)["seeds"]) == seeds
        assert shown in CliRunner().invoke(app, ["show", str(path)]).stdout
    single = tmp_path / "one.h5"
    r = CliRunner().invoke(app, ["simulate", PAPER, "--steps", "1", "-o", str(single)])
    assert r.exit_code == 0, r.output
    assert "seeds" not in results.root_attrs(single)
    assert "seed 0," in CliRunner().invoke(app, ["show", str(single)]).stdout
