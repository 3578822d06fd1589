"""Exit codes a script can rely on: one table (errors.EXIT_CODES), printed in the README, and
every code produced by a real run of the command line."""

from __future__ import annotations

import os
import re
import sys

import pytest
from bench import Bench
from conftest import EXPERIMENTS, ROOT
from typer.testing import CliRunner

from pdwctl import errors
from pdwctl.cli import app
from pdwctl.deploy import frames as fr
from pdwctl.deploy.device import Faults, Flash

PAPER = str(EXPERIMENTS / "paper-flat.yaml")


def run(*args: str):
    return CliRunner().invoke(app, list(args))


def test_the_readme_prints_the_table():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| (\d+) \| (.+?) \|$", text, flags=re.M))
    assert {int(k) for k in rows} == set(errors.EXIT_CODES)
    for code, meaning in errors.EXIT_CODES.items():
        assert rows[str(code)] == meaning


def test_every_error_class_has_its_own_code_in_the_table():
    classes = [
        c for c in vars(errors).values() if isinstance(c, type) and c.__module__ == errors.__name__
    ]
    leaves = [
        c for c in classes if issubclass(c, errors.PdwctlError) and c is not errors.PdwctlError
    ]
    codes = {c.exit_code for c in leaves}
    assert codes <= set(errors.EXIT_CODES)
    assert errors.USAGE not in codes  # 2 is click's own, and only click's


def test_1_bad_input(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nrobot: {gravity: -1}\n")
    result = run("validate", str(bad))
    assert result.exit_code == 1 and f"{bad}:2:" in result.stderr


def test_2_usage():
    assert run("simulate").exit_code == errors.USAGE
    assert run("no-such-command").exit_code == errors.USAGE


def three_trials(tmp_path):
    """paper-flat with learn-gait capped at 3 trials (no gait that soon), as a file."""
    import yaml

    data = yaml.safe_load((EXPERIMENTS / "paper-flat.yaml").read_text())
    data["learn_gait"] = {"trials": 3}
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump(data))
    return exp, data


def test_3_learn_gait_without_a_gait_is_not_a_success(tmp_path):
    exp, _ = three_trials(tmp_path)
    out = tmp_path / "lg.h5"
    result = run("learn-gait", str(exp), "-o", str(out))
    assert result.exit_code == 3, result.output
    assert "no gait" in result.stderr and "--resume" in result.stderr
    assert out.exists()  # what was learned is kept, to resume from


def test_4_a_file_that_is_not_a_result(tmp_path):
    foreign = tmp_path / "x.h5"
    foreign.write_bytes(b"not hdf5")
    assert run("plot", str(foreign)).exit_code == 4
    assert run("simulate", PAPER, "--gait", str(tmp_path / "missing.h5")).exit_code == 4


def test_5_a_missing_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    spec = tmp_path / "s.yaml"
    spec.write_text(
        f"name: s\nexperiment: {PAPER}\ncommand: find-gait\naxes:\n  seed: [0]\n", encoding="utf-8"
    )
    result = run("sweep", str(spec), "--scheduler", "tcp://127.0.0.1:1", "-o", str(tmp_path / "o"))
    assert result.exit_code == 5 and "pdwctl[cluster]" in result.stderr


def test_6_not_an_image(tmp_path):
    img = tmp_path / "x.pdwc"
    img.write_bytes(b"PDWC" + bytes(40))
    assert run("flash", str(img), "--port", "loop://").exit_code == 6


def test_7_a_failed_run(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(
        f"name: s\nexperiment: {PAPER}\ncommand: find-gait\naxes:\n  initial.theta1_dot: [-0.3]\n",
        encoding="utf-8",
    )
    assert run("sweep", str(spec), "-o", str(tmp_path / "o"), "--workers", "1").exit_code == 7


@pytest.fixture(scope="module")
def image(tmp_path_factory) -> bytes:
    tmp = tmp_path_factory.mktemp("img")
    assert run("find-gait", PAPER, "-o", str(tmp / "g.h5")).exit_code == 0
    assert run("export", str(tmp / "g.h5"), "-o", str(tmp / "g.pdwc")).exit_code == 0
    return (tmp / "g.pdwc").read_bytes()


def flash(tmp_path, bench: Bench, image: bytes, *extra: str):
    path = tmp_path / "g.pdwc"
    path.write_bytes(image)
    return run("flash", str(path), "--port", str(bench.link), "--timeout", "0.3", *extra)


def test_10_no_answer(tmp_path, image):
    result = flash(tmp_path, Bench(tmp_path, Faults(silent=True), Flash()), image, "--retries", "0")
    assert result.exit_code == 10 and "no answer" in result.stderr


class StuckBitFlash(Flash):
    """A flash whose byte 40 is stuck at 0: what is read back differs from what was written."""

    def write(self, slot: int, offset: int, data: bytes) -> None:
        if offset <= 40 < offset + len(data):
            data = bytearray(data)
            data[40 - offset] = 0
        super().write(slot, offset, bytes(data))


def test_11_verify_mismatch(tmp_path, image):
    assert image[40] != 0
    result = flash(tmp_path, Bench(tmp_path, Faults(), StuckBitFlash()), image)
    assert result.exit_code == 11 and "mismatch" in result.stderr


def test_12_version_refused(tmp_path, image):
    bench = Bench(tmp_path, Faults(), Flash())
    execute = bench.device._execute

    def old_firmware(cmd: int, p: bytes):
        return (fr.VERSION_ERR, b"") if cmd == fr.BEGIN else execute(cmd, p)

    bench.device._execute = old_firmware
    result = flash(tmp_path, bench, image)
    assert result.exit_code == 12 and "format version" in result.stderr


def test_13_device_refused(tmp_path):
    bench = Bench(tmp_path, Faults(), Flash())  # nothing flashed: TELEMETRY needs an image
    out = tmp_path / "t.h5"
    result = run("monitor", "--port", str(bench.link), "--duration", "1", "-o", str(out))
    assert result.exit_code == 13 and not out.exists()


def test_14_no_such_port(tmp_path, image):
    path = tmp_path / "g.pdwc"
    path.write_bytes(image)
    result = run("flash", str(path), "--port", str(tmp_path / "ttyNONE"))
    assert result.exit_code == 14 and "no such device" in result.stderr


def test_the_output_path_is_checked_before_the_work(tmp_path):
    """A folder, an empty name, an unwritable place: exit 1 at once, nothing learned and lost."""
    import os

    folder = tmp_path / "a-folder"
    folder.mkdir()
    for bad in (str(folder), ""):
        result = run("learn-gait", PAPER, "-o", bad)
        assert result.exit_code == 1 and "Traceback" not in result.output, result.output
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        # root writes anyway: then a place no one can write, /proc
        writable = os.access(locked, os.W_OK)
        target = "/proc/pdwctl-result.h5" if writable else str(locked / "r.h5")
        result = run("learn-gait", PAPER, "-o", target)
        assert result.exit_code == 1 and "cannot write a result here" in result.stderr
        assert "trials" not in result.stdout  # refused before learning started
    finally:
        os.chmod(locked, 0o700)


def test_an_experiment_name_cannot_leave_results(tmp_path):
    bad = tmp_path / "escape.yaml"
    bad.write_text(
        (EXPERIMENTS / "paper-flat.yaml")
        .read_text()
        .replace("name: paper-flat", "name: ../../escaped")
    )
    result = run("validate", str(bad))
    assert result.exit_code == 1 and ": name: String should match pattern" in result.stderr


@pytest.fixture(scope="module")
def gait_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("g") / "g.h5"
    assert run("find-gait", PAPER, "-o", str(out)).exit_code == 0
    return out


def spoiled(tmp_path, gait_file, how):
    import shutil

    import h5py
    import numpy as np

    p = tmp_path / "spoiled.h5"
    shutil.copy(gait_file, p)
    with h5py.File(p, "r+") as f:
        if how == "format_version abc":
            f.attrs["format_version"] = "abc"
        elif how == "no /gait/actions":
            del f["gait/actions"]
        elif how == "wrong shape":
            del f["gait/state"]
            f["gait/state"] = np.zeros((2, 4))
        elif how == "NaN gait":
            f["gait/fixed_point"][0] = np.nan
    return p


@pytest.mark.parametrize(
    "how", ["format_version abc", "no /gait/actions", "wrong shape", "NaN gait"]
)
def test_a_malformed_result_is_exit_4_with_a_message(tmp_path, gait_file, how):
    bad = spoiled(tmp_path, gait_file, how)
    for args in (
        ["simulate", PAPER, "--gait", str(bad), "-o", str(tmp_path / "s.h5")],
        ["train-fal", PAPER, "--gait", str(bad), "-o", str(tmp_path / "f.h5")],
        ["evaluate", PAPER, "--policy", str(bad), "-o", str(tmp_path / "e.h5")],
    ):
        result = run(*args)
        assert result.exit_code == 4, (how, args[0], result.output)
        assert str(bad) in result.stderr and "Traceback" not in result.output
        assert " -> " not in result.output, (args[0], "announced a run it did not start")


def test_resume_refuses_what_it_cannot_continue_exactly(tmp_path):
    import yaml

    exp, data = three_trials(tmp_path)
    part = tmp_path / "part.h5"
    assert run("learn-gait", str(exp), "-o", str(part)).exit_code == 3  # 3 trials, no gait
    out = str(tmp_path / "more.h5")
    two = run("learn-gait", str(exp), "--resume", str(part), "--seeds", "2", "-o", out)
    assert two.exit_code == 1 and "drop --seeds" in two.stderr
    at_cap = run("learn-gait", str(exp), "--resume", str(part), "-o", out)
    assert at_cap.exit_code == 1 and "raise it to continue" in at_cap.stderr
    data["robot"] = {**data.get("robot", {}), "gravity": 9.0}
    data["learn_gait"] = {"trials": 5}
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    changed = run("learn-gait", str(other), "--resume", str(part), "-o", out)
    assert changed.exit_code == 1 and "differs in robot" in changed.stderr
    gait = tmp_path / "gait.h5"
    assert run("learn-gait", PAPER, "--seed", "6", "-o", str(gait)).exit_code == 0  # 5 trials
    done = run("learn-gait", PAPER, "--resume", str(gait), "-o", out)
    assert done.exit_code == 1 and "nothing to resume" in done.stderr
    for refused in (two, at_cap, changed, done):  # refused before the run is announced
        assert " -> " not in refused.output, refused.output


def test_a_resumed_run_announces_the_seed_it_continues(tmp_path):
    import yaml

    exp, data = three_trials(tmp_path)
    part = tmp_path / "part.h5"
    assert run("learn-gait", str(exp), "--seed", "4", "-o", str(part)).exit_code == 3
    data["learn_gait"] = {"trials": 4}
    more = tmp_path / "more.yaml"
    more.write_text(yaml.safe_dump(data))
    out = tmp_path / "more.h5"
    resumed = run("learn-gait", str(more), "--resume", str(part), "-o", str(out))
    assert resumed.exit_code in (0, 3), resumed.output  # 4 trials: a gait or not
    assert f"seed 4 -> {out}" in resumed.output  # not the experiment's seed 0
    other = run("learn-gait", str(more), "--resume", str(part), "--seed", "5", "-o", str(out))
    assert other.exit_code == 1 and "continues seed 4; drop --seed" in other.stderr


def test_learn_gaits_seed_is_checked_as_the_experiments_and_kept_in_the_file(tmp_path):
    """--seed -5 was an internal error after the run was announced, and a seed past 64 bits
    one at the first write; the file's resolved experiment named the default seed, not the
    one that ran."""
    import h5py
    import yaml

    exp, _ = three_trials(tmp_path)
    for bad, says in (("-5", "greater than or equal to 0"), (str(2**64), "less than or equal")):
        result = run("learn-gait", str(exp), "--seed", bad, "-o", str(tmp_path / "x.h5"))
        assert result.exit_code == 1, result.output
        assert (
            result.stderr.startswith(f"--seed {bad}: learn_gait.seed: ") and says in result.stderr
        )
        assert " -> " not in result.output
    top = str(2**63 - 1)  # the largest: a second seed is past 64 bits
    result = run("learn-gait", str(exp), "--seed", top, "--seeds", "2", "-o", str(tmp_path / "y"))
    assert result.exit_code == 1 and "the largest a result file keeps" in result.stderr
    assert " -> " not in result.output
    out = tmp_path / "s4.h5"
    assert run("learn-gait", str(exp), "--seed", "4", "-o", str(out)).exit_code == 3
    with h5py.File(out, "r") as f:
        assert yaml.safe_load(f.attrs["config_yaml"])["learn_gait"]["seed"] == 4


def test_8_a_full_disk_keeps_the_old_file_and_leaves_no_part(tmp_path, monkeypatch):
    """Before: h5py tracebacks, then a segfault (exit 139), and a .part that kept the disk full.
    Both ways a full disk shows: too little free space, and ENOSPC while writing."""
    import errno
    import shutil
    from collections import namedtuple

    from pdwctl import results

    out = tmp_path / "sim.h5"
    assert run("simulate", PAPER, "--steps", "2", "-o", str(out)).exit_code == 0
    before = out.read_bytes()
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: usage(10**9, 10**9 - 10**5, 10**5))
    full = run("simulate", PAPER, "--steps", "2", "-o", str(out))
    assert full.exit_code == 8 and "not enough disk" in full.stderr
    monkeypatch.undo()

    def enospc(*args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results, "write_trajectory", enospc)
    failed = run("simulate", PAPER, "--steps", "2", "-o", str(out))
    assert failed.exit_code == 8 and "the old file is kept" in failed.stderr
    assert "Traceback" not in failed.output
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["sim.h5"]  # no .part left


@pytest.fixture
def full_filesystem(tmp_path):
    """A real 512 KB tmpfs, filled up, where the machine lets us mount one (root, no
    container veto); otherwise the injected ENOSPC above is the test."""
    import subprocess

    mnt = tmp_path / "small"
    mnt.mkdir()
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mnt)], capture_output=True
    )
    if made.returncode != 0:
        pytest.skip("cannot mount a small filesystem here")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_8_on_a_real_full_filesystem(full_filesystem):
    import os
    import subprocess
    import sys

    old = full_filesystem / "gait.h5"
    assert run("find-gait", PAPER, "-o", str(old)).exit_code == 0
    before = old.read_bytes()
    fd = os.open(full_filesystem / "filler", os.O_WRONLY | os.O_CREAT)
    try:  # fill it to the last block
        while os.write(fd, b"\0" * 4096):
            pass
    except OSError:
        pass
    finally:
        os.close(fd)
    for args in (["find-gait", PAPER, "-o", str(old)], ["simulate", PAPER, "-o", str(old)]):
        proc = subprocess.run(  # -q: no start line, so stderr is the error alone
            [sys.executable, "-m", "pdwctl", "-q", *args], capture_output=True, text=True
        )
        assert proc.returncode == 8, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(str(old)), proc.stderr
        assert old.read_bytes() == before
        assert sorted(p.name for p in full_filesystem.iterdir()) == ["filler", "gait.h5"]


@pytest.mark.parametrize(
    "args",
    [["--seed", "999"], ["--seed", "997", "--seeds", "3"]],
    ids=["seed", "seeds"],
)
def test_1_train_fal_refuses_seeds_whose_floors_meet_the_held_out_ones(tmp_path, gait_file, args):
    r = run(
        "train-fal", "paper-uneven", "--gait", str(gait_file), "-o", str(tmp_path / "f.h5"), *args
    )
    assert r.exit_code == 1, r.output
    assert "998" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "f.h5").exists()


def test_flash_and_deploy_are_one_command_over_an_image_or_a_result(tmp_path, gait_file, image):
    """Given a result, flash exports it first (as deploy does); given an image, deploy sends it
    as it is. The dry run names what would go over the line."""
    img = tmp_path / "g.pdwc"
    img.write_bytes(image)
    said = {
        (cmd, src.suffix): run(cmd, str(src), "--port", "loop://", "--dry-run")
        for cmd in ("flash", "deploy")
        for src in (gait_file, img)
    }
    assert all(r.exit_code == 0 for r in said.values()), said
    outs = {r.stdout for r in said.values()}
    assert len(outs) == 1 and "BEGIN" in outs.pop()  # the same frames every way


def test_70_a_bug_is_one_line_and_v_shows_its_traceback(monkeypatch, tmp_path):
    """An exception pdwctl does not expect (a bug) is one line saying how to see more, and
    exit 70; with -v the traceback itself."""
    import pdwctl.app.core

    def broken(*_a, **_k):
        raise RuntimeError("an invariant broke\nover two lines")

    monkeypatch.setattr(pdwctl.app.core, "run_find_gait", broken)
    out = str(tmp_path / "g.h5")
    r = run("find-gait", PAPER, "-o", out)
    assert r.exit_code == errors.INTERNAL == 70
    lines = r.stderr.strip().splitlines()
    assert lines[-1] == (
        "pdwctl: internal error: RuntimeError: an invariant broke over two lines; "
        "rerun with -v for the traceback"
    )
    r = run("-v", "find-gait", PAPER, "-o", out)
    assert isinstance(r.exception, RuntimeError)  # raised, so the traceback prints


def test_set_overrides_a_field_for_one_run_and_names_itself_when_wrong():
    r = run("validate", PAPER, "--set", "learn_gait.trials=77", "--set", "robot.gravity=9.7")
    assert r.exit_code == 0 and "trials: 77" in r.stdout and "gravity: 9.7" in r.stdout
    r = run("validate", PAPER, "--set", "robot.gravity=-3")
    assert r.exit_code == 1
    assert r.stderr.startswith("--set robot.gravity=-3: robot.gravity: Input should be greater")
    assert run("validate", PAPER, "--set", "no-equals-sign").exit_code == 1


def test_a_run_says_what_starts_and_quiet_keeps_it_to_warnings(tmp_path):
    out = str(tmp_path / "s.h5")
    r = run("simulate", PAPER, "--steps", "1", "-o", out)
    assert r.exit_code == 0 and f"simulation: experiment paper-flat, seed 0 -> {out}" in r.stderr
    r = run("-q", "simulate", PAPER, "--steps", "1", "-o", out)
    assert r.exit_code == 0 and r.stderr == ""


def test_progress_without_a_terminal_is_a_line_every_few_seconds():
    from pdwctl import terminal

    now = [0.0]
    said: list[str] = []
    lines = terminal.ProgressLines("trials", 100, quiet=False, every=5.0)
    lines.clock = lambda: now[0]
    lines.start = lines.last = 0.0
    real = terminal.log.info
    terminal.log.info = said.append  # type: ignore[method-assign]
    try:
        for k in range(1, 101):
            now[0] = 0.2 * k  # 20 s in all
            lines.update(None, completed=k)
        lines.finish()
    finally:
        terminal.log.info = real  # type: ignore[method-assign]
    assert said == [f"trials: {k}/100 ({k // 5} s)" for k in (25, 50, 75, 100)]  # no repeat


def test_every_option_has_help_and_flags_show_no_metavar():
    from typer.main import get_command

    cmd = get_command(app)
    for name, sub in cmd.commands.items():
        for p in sub.params:
            if p.name != "help":
                assert getattr(p, "help", None), f"{name} {p.name}: no help text"
    r = run("train-fal", "--help")
    assert "<bool>" not in r.stdout and "[default: 2]" in r.stdout


@pytest.fixture(scope="module")
def walk_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("w") / "walk.h5"
    assert run("simulate", PAPER, "--steps", "2", "-o", str(out)).exit_code == 0
    return out


WRONG_KIND = {  # the arguments (F a folder, f a file, G a gait, W a walk, U under f), the error
    "export -o folder": ("export G -o F", "is a folder; -o wants a file path"),
    "export --c-header folder": ("export G -o I --c-header F", "is a folder; --c-header wants"),
    "animate -o folder": ("animate W -o F", "is a folder; -o wants a file path"),
    "plot -o file": ("plot G -o f", "is a file; -o wants a folder"),
    "sweep -o file": ("sweep S -o f", "is a file; -o wants a folder"),
    "reproduce -o file": ("reproduce --quick -o f", "is a file; -o wants a folder"),
    "emulate --link folder": ("emulate --link F --duration 1", "is a folder; it wants a new"),
    "emulate --link file": ("emulate --link f --duration 1", "is a file, not a link"),
    "schema -o folder": ("schema -o F", "is a folder; -o wants a file path"),
    "schema -o under a file": ("schema -o U", "file.txt is a file, not a folder"),
    "learn-gait -o under a file": ("learn-gait EXP -o U", "file.txt is a file, not a folder"),
    "plot -o under a file": ("plot G -o U", "file.txt is a file, not a folder"),
}


@pytest.mark.parametrize("case", list(WRONG_KIND))
def test_an_output_of_the_wrong_kind_is_exit_1_before_anything_is_written(
    tmp_path, gait_file, walk_file, case
):
    """A folder where a file goes, a file where a folder goes: one line naming the option, exit
    1, and nothing written. Before: internal errors (exit 70) from export, plot, sweep and
    reproduce, after export had written its image or animate had drawn every frame; and
    emulate's --link deleted a file that stood at that path."""
    folder, file = tmp_path / "folder", tmp_path / "file.txt"
    folder.mkdir()
    file.write_text("the user's")
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"name: s\nexperiment: {PAPER}\ncommand: simulate\naxes: {{seed: [0]}}\n")
    image = tmp_path / "c.pdwc"
    names = {"F": folder, "f": file, "G": gait_file, "W": walk_file, "S": sweep, "I": image}
    names |= {"U": file / "x.h5", "EXP": PAPER}  # U: a path under a file
    args, says = WRONG_KIND[case]
    result = run(*(str(names.get(a, a)) for a in args.split()))
    assert result.exit_code == 1, result.output
    assert says in result.stderr and "Traceback" not in result.output, result.output
    assert not image.exists()  # export's image waits until the header can be written too
    assert file.read_text() == "the user's" and list(folder.iterdir()) == []


def test_train_fal_seeds_that_would_meet_the_held_out_floors_are_refused_first(tmp_path, gait_file):
    out = tmp_path / "f.h5"
    result = run(
        "train-fal",
        PAPER,
        "--gait",
        str(gait_file),
        "--seed",
        "997",
        "--seeds",
        "3",
        "-o",
        str(out),
    )
    assert result.exit_code == 1 and "the last seed, 999, is past 998" in result.stderr
    assert " -> " not in result.output and not out.exists()


@pytest.mark.parametrize(
    "args, code",
    [
        ("plot D", 4),
        ("export D -o c.pdwc", 4),
        ("flash D --port P", 1),
        ("deploy D --port P", 1),
        ("train-fal EXP --gait D", 4),
        ("evaluate EXP --policy D", 4),
        ("learn-gait EXP --resume D", 4),
        ("validate D", 1),
    ],
)
def test_a_folder_given_as_an_input_file_is_one_line(tmp_path, args, code):
    """flash and deploy ended in an internal error; the result readers printed HDF5's
    message over two lines."""
    folder = tmp_path / "a-folder"
    folder.mkdir()
    names = {"D": folder, "EXP": PAPER, "P": tmp_path / "tty"}
    result = run(*(str(names.get(a, a)) for a in args.split()))
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{folder}: "), lines


def _fifo(tmp_path):
    p = tmp_path / "fifo"
    os.mkfifo(p)
    return str(p)


def _socket(tmp_path):
    import socket

    p = tmp_path / "sock"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    s.close()
    return str(p)


NOT_A_TARGET = {
    "a character device": (lambda tmp: "/dev/null", "is a character device, not a regular file"),
    "a FIFO": (_fifo, "is a FIFO, not a regular file"),
    "a socket": (_socket, "is a socket, not a regular file"),
    "a 240-byte name": (lambda tmp: str(tmp / ("n" * 237 + ".h5")), "the name is 240 bytes"),
    "a name that fills NAME_MAX with its temporary": (
        lambda tmp: str(tmp / ("é" * 115 + ".h5")),  # 233 bytes: fits alone, not with .part
        "the name is 233 bytes",
    ),
    "a path beyond PATH_MAX": (
        lambda tmp: str(tmp / "/".join(["d" * 200] * 21) / "r.h5"),
        "the path is",
    ),
    "a non-UTF-8 name": (lambda tmp: str(tmp / "r\udcff.h5"), "not valid UTF-8"),
}


@pytest.mark.parametrize("case", list(NOT_A_TARGET))
@pytest.mark.parametrize("command", ["simulate", "learn-gait"])
def test_an_output_pdwctl_cannot_write_whole_is_refused_before_the_work(tmp_path, case, command):
    """A device node, FIFO or socket is never replaced by a result (as root, -o /dev/null
    replaced /dev/null); names too long with their temporary, or not UTF-8, once failed
    after the run. All are one line, exit 1, before any work, and nothing is made."""
    make, says = NOT_A_TARGET[case]
    target = make(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    result = run(command, PAPER, "-o", target)
    assert result.exit_code == 1, result.output
    assert says in result.stderr and "Traceback" not in result.output, result.output
    assert "steps" not in result.stdout and "trials" not in result.stdout  # no work done
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert len(result.stderr.strip().splitlines()) == 1
    if case == "a character device":
        assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_a_refused_command_leaves_no_folder_behind(tmp_path, gait_file):
    """The output check probes the nearest existing folder and makes none: export, refused
    for its --c-header after -o was checked, once left the empty folders of its -o."""
    folder = tmp_path / "a-folder"
    folder.mkdir()
    out = tmp_path / "new" / "deeper" / "x.pdwc"
    result = run("export", str(gait_file), "-o", str(out), "--c-header", str(folder))
    assert result.exit_code == 1 and "--c-header" in result.stderr, result.output
    assert not (tmp_path / "new").exists()


def test_a_result_is_still_written_into_folders_it_makes(tmp_path):
    out = tmp_path / "new" / "deeper" / "walk.h5"
    assert run("simulate", PAPER, "-o", str(out)).exit_code == 0 and out.is_file()


@pytest.mark.parametrize("what", ["/dev/zero", "fifo"])
def test_an_experiment_that_is_no_regular_file_is_one_line_not_a_hang(tmp_path, what):
    """validate /dev/zero ate memory; a FIFO blocked for ever (show and --gait too)."""
    path = what if what.startswith("/") else _fifo(tmp_path)
    result = run("validate", path)
    assert result.exit_code == 1 and "not a regular file" in result.stderr, result.output
    result = run("show", path)
    assert result.exit_code == 4 and "not a regular file" in result.stderr, result.output


@pytest.mark.parametrize(
    ("content", "says"),
    [
        (b"", "empty.pdwc: not a controller image (no PDWC magic)"),
        (b"XXXXgarbage", "empty.pdwc: not a controller image (no PDWC magic)"),
        (b"PDWC\x01\x00", "empty.pdwc: truncated: 6 bytes"),
    ],
    ids=["empty", "bad magic", "truncated"],
)
def test_a_broken_image_is_an_image_error_naming_its_file(tmp_path, content, says):
    """An empty or bad-magic .pdwc was reported as "not an HDF5 file" (exit 4), and image
    errors named no file."""
    path = tmp_path / "empty.pdwc"
    path.write_bytes(content)
    result = run("flash", str(path), "--port", str(tmp_path / "tty"), "--dry-run")
    assert result.exit_code == 6, result.output
    assert result.stderr.strip().endswith(says.split(": ", 1)[1]) or says in result.stderr
    assert str(path) in result.stderr and "HDF5" not in result.stderr


def test_a_closed_pipe_ends_quietly_with_141(tmp_path):
    """`pdwctl show FILE | head -1` was exit 70, "internal error: BrokenPipeError"."""
    import subprocess
    import sys

    gait = tmp_path / "g.h5"
    assert run("find-gait", PAPER, "-o", str(gait)).exit_code == 0
    proc = subprocess.Popen(
        [sys.executable, "-m", "pdwctl", "show", str(gait)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # the reader went away before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == errors.BROKEN_PIPE == 141, err
    assert err == ""


def test_global_flags_work_after_the_command_but_an_options_value_stays_its_value(tmp_path):
    """`-q` and `-v` worked only before the command (issue 33, Unix manners). After it they
    are the same flags; a token that is an option's value (`-o -q`) is still that value."""
    import subprocess
    import sys

    def pdwctl(*args):
        return subprocess.run(
            [sys.executable, "-m", "pdwctl", *args], capture_output=True, text=True, cwd=tmp_path
        )

    loud = pdwctl("find-gait", PAPER, "-o", "a.h5")
    quiet = pdwctl("find-gait", PAPER, "-o", "b.h5", "-q")
    assert loud.returncode == quiet.returncode == 0, loud.stderr + quiet.stderr
    assert "gait: experiment paper-flat" in loud.stderr and quiet.stderr == ""
    assert quiet.stdout.replace("b.h5", "a.h5") == loud.stdout
    named = pdwctl("find-gait", PAPER, "-o", "-q")
    assert named.returncode == 0, named.stderr
    assert (tmp_path / "-q").is_file() and "gait: experiment" in named.stderr


def test_a_run_that_replaces_a_file_says_so_before_the_work():
    """Default names clobbered silently (issue 33): a run whose output exists says so on
    stderr when it starts, beside the start line (-q keeps both back, as it does the rest)."""
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        args = [sys.executable, "-m", "pdwctl", "find-gait", PAPER, "-o", "g.h5"]
        fresh = subprocess.run(args, capture_output=True, text=True, cwd=tmp)
        again = subprocess.run(args, capture_output=True, text=True, cwd=tmp)
    assert fresh.returncode == again.returncode == 0, fresh.stderr + again.stderr
    notice = "g.h5 exists: it is replaced when this run ends"
    assert notice not in fresh.stderr
    assert again.stderr.splitlines().count(notice) == 1, again.stderr


def test_an_output_folder_that_does_not_exist_is_named_before_the_work(tmp_path):
    """`-o` made missing folders silently, even at the filesystem root (issue 33): the run
    says which folder it will make, when it starts; a refused run makes none."""
    out = tmp_path / "new" / "sub" / "g.h5"
    result = run("find-gait", PAPER, "-o", str(out))
    assert result.exit_code == 0, result.output
    assert f"{out.parent} does not exist: it is made when the result is written" in result.stderr
    refused = run("find-gait", PAPER, "-o", str(tmp_path / "other" / "g.h5"), "--set", "x=1")
    assert refused.exit_code == 1 and not (tmp_path / "other").exists()


def test_show_config_names_the_command_that_repeats_the_run(tmp_path):
    """`show --config` said "repeat the run with `pdwctl <command> FILE`", a literal
    placeholder (issue 33): it names the file's own command and its input files."""
    import subprocess
    import sys

    def pdwctl(*args):
        run = subprocess.run(
            [sys.executable, "-m", "pdwctl", "-q", *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert run.returncode == 0, run.stderr
        return run

    pdwctl("find-gait", PAPER, "-o", "g.h5")
    pdwctl("train-fal", "paper-uneven", "--gait", "g.h5", "--set", "fal.trials=1", "-o", "f.h5")
    said = pdwctl("show", "f.h5", "--config", "again.yaml").stderr.strip()
    assert said == "wrote again.yaml: repeat the run with `pdwctl train-fal again.yaml --gait g.h5`"
    pdwctl("train-fal", "again.yaml", "--gait", "g.h5", "-o", "f2.h5")  # the command it said
    import h5py

    with h5py.File(tmp_path / "f.h5") as a, h5py.File(tmp_path / "f2.h5") as b:
        assert a["learning/return"][()].tolist() == b["learning/return"][()].tolist()
        assert a.attrs["config_yaml"] == b.attrs["config_yaml"]


@pytest.mark.parametrize(
    "args",
    [["evaluate", "compass-gait", "--policy"], ["train-fal", "compass-gait", "--gait"]],
    ids=["evaluate", "train-fal"],
)
def test_a_gait_of_another_robot_is_refused_naming_what_differs(found_gait, tmp_path, args):
    """Evaluating a paper-robot policy on compass-gait ran without a word (issue 33): the
    file's stored experiment is compared with the run's robot, before any work."""
    result = run(*args, str(found_gait), "-o", str(tmp_path / "x.h5"))
    assert result.exit_code == 1, result.output
    (line,) = result.stderr.strip().splitlines()
    assert "made for another robot (paper-flat)" in line and "robot.trunk" in line
    assert not (tmp_path / "x.h5").exists()


def test_default_names_keep_runs_that_differ_apart(tmp_path, monkeypatch):
    """`--set terrain.kind=steps`, another `--seed` or an edited copy of an experiment wrote
    over the baseline's default result (issue 33): the default name now carries the file's
    stem, every --set and the seed asked for; a plain run keeps its name."""
    monkeypatch.chdir(tmp_path)
    copy = tmp_path / "my-flat.yaml"
    copy.write_text((EXPERIMENTS / "paper-flat.yaml").read_text())  # name: paper-flat inside
    for args in (
        ["simulate", "paper-flat", "--steps", "1"],
        ["simulate", "paper-flat", "--steps", "1", "--set", "terrain.kind=steps"],
        ["simulate", str(copy), "--steps", "1"],
        ["find-gait", "paper-flat", "--set", "simulation.rtol=1e-9"],
    ):
        result = run(*args)
        assert result.exit_code in (0, 3), result.output
    made = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert made == [
        "my-flat-simulation.h5",
        "paper-flat-simulation.h5",
        "paper-flat-simulation.rtol=1e-9-gait.h5",
        "paper-flat-terrain.kind=steps-simulation.h5",
    ]


def test_a_default_name_stays_a_name():
    from pdwctl.app.inputs import LONGEST_STEM, run_stem

    assert run_stem("experiments/paper-flat.yaml") == "paper-flat"
    assert run_stem("paper-flat", ["a.b=[1, 2]"], seed=3) == "paper-flat-a.b=_1,_2_-seed=3"
    long = run_stem("paper-flat", [f"x.y{i}=1" for i in range(40)])
    assert len(long) == LONGEST_STEM and "/" not in long
    assert long != run_stem("paper-flat", [f"x.y{i}=1" for i in range(41)])  # the hash
