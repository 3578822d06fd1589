"""The one checked boundary of what pdwctl reads (issue 31): result files are checked from
their metadata before data is read, the stored experiment is validated and must agree with
the tables it describes, and YAML is read by YAML 1.2's core schema with numbers that stay
numbers. Each case was silently wrong data, a hang or an internal error before."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest
from conftest import EXPERIMENTS
from typer.testing import CliRunner

from pdwctl import results
from pdwctl.cli import app
from pdwctl.config import ConfigError, apply_overrides, load_experiment, read_value, read_yaml
from pdwctl.errors import ResultFileError

PAPER = str(EXPERIMENTS / "paper-flat.yaml")


def run(*args: str):
    return CliRunner().invoke(app, list(args))


@pytest.fixture(scope="module")
def gait(tmp_path_factory):
    out = tmp_path_factory.mktemp("g") / "g.h5"
    assert run("find-gait", PAPER, "-o", str(out)).exit_code == 0
    return out


@pytest.fixture(scope="module")
def partial(tmp_path_factory):
    """An unfinished learn-gait file (3 trials, no gait): what --resume continues."""
    out = tmp_path_factory.mktemp("p") / "part.h5"
    res = run("learn-gait", PAPER, "--set", "learn_gait.trials=3", "-o", str(out))
    assert res.exit_code == 3 and out.exists(), res.output
    return out


def crafted(src, tmp_path, change):
    p = tmp_path / "crafted.h5"
    shutil.copy(src, p)
    with h5py.File(p, "r+") as f:
        change(f)
    return p


TREE = {
    "a soft-link loop": lambda f: f.create_group("loop").__setitem__(
        "self", h5py.SoftLink("/loop/self")
    ),
    "an external link": lambda f: f.__setitem__("ext", h5py.ExternalLink("/etc/passwd", "/x")),
    "a hard link to a group twice": lambda f: f.__setitem__("again", f["gait"]),
    "a reference attribute": lambda f: f["gait"].attrs.__setitem__("ref", f["gait"].ref),
    "an empty attribute": lambda f: f["gait"].attrs.__setitem__("void", h5py.Empty("f8")),
    "external raw storage": lambda f: f.create_dataset(
        "gait/raw", shape=(8,), dtype="f8", external=[("/etc/passwd", 0, 64)]
    ),
    "a virtual dataset over another file": lambda f: _virtual(f, "/etc/hostname", "/x"),
    "a virtual dataset over its own file": lambda f: _virtual(f, ".", "/gait/fixed_point"),
}


def _virtual(f, source: str, name: str) -> h5py.Dataset:
    """A virtual dataset in /gait mapping ``source``:``name`` (four numbers)."""
    layout = h5py.VirtualLayout(shape=(4,), dtype="f8")
    layout[:] = h5py.VirtualSource(source, name, shape=(4,))
    return f["gait"].create_virtual_dataset("mapped", layout)


@pytest.mark.parametrize("case", list(TREE))
def test_links_references_and_empty_attributes_are_refused_at_open(gait, tmp_path, case):
    p = crafted(gait, tmp_path, TREE[case])
    with pytest.raises(ResultFileError, match=str(p)):
        results.read_gait(p)
    res = run("show", str(p))
    assert res.exit_code == 4 and "Traceback" not in res.output, res.output
    assert len(res.stderr.strip().splitlines()) == 1


def test_a_huge_declared_dataset_is_refused_from_its_metadata(partial, tmp_path):
    """A (10⁸, 4) dataset in a small file: refused before a reader allocates 3.2 GB."""

    def grow(f):
        del f["learning/q_table"]
        f["learning"].create_dataset("q_table", shape=(10**8, 4), dtype="f8", chunks=(1024, 4))

    p = crafted(partial, tmp_path, grow)
    assert p.stat().st_size < 1_000_000
    with pytest.raises(ResultFileError, match="more than 10,000,000 values"):
        results.read_learning(p)


@pytest.mark.parametrize(
    ("data", "says"),
    [
        (np.ones((3, 6), dtype=bool), "expected real numbers"),
        (np.ones((3, 6), dtype=complex), "expected real numbers"),
        (np.array([[b"1"] * 6] * 3), "expected real numbers"),
    ],
    ids=["bool", "complex", "text"],
)
def test_gait_actions_must_be_real_numbers(gait, tmp_path, data, says):
    def swap(f):
        del f["gait/actions"]
        f["gait"].create_dataset("actions", data=data)

    with pytest.raises(ResultFileError, match=says):
        results.read_gait(crafted(gait, tmp_path, swap))


def test_fixed_length_bytes_config_reads_as_text(gait, tmp_path):
    """`show --config` wrote Python's b'…' when config_yaml was stored as fixed-length bytes."""

    def to_bytes(f):
        text = f.attrs["config_yaml"]
        f.attrs["config_yaml"] = np.bytes_(text.encode("utf-8"))

    p = crafted(gait, tmp_path, to_bytes)
    res = run("show", str(p), "--config", "-")
    assert res.exit_code == 0, res.output
    assert "b'" not in res.stdout and "robot:" in res.stdout
    assert (
        load_experiment(PAPER).robot
        == results.stored_experiment(p, results.root_attrs(p)["config_yaml"]).robot
    )


def test_a_stored_experiment_that_does_not_validate_names_the_file(gait, tmp_path):
    def spoil(f):
        f.attrs["config_yaml"] = f.attrs["config_yaml"].replace("gravity: 9.81", "gravity: -1")

    p = crafted(gait, tmp_path, spoil)
    res = run("export", str(p), "-o", str(tmp_path / "x.pdwc"))
    assert res.exit_code == 4, res.output
    assert str(p) in res.stderr and "stored experiment" in res.stderr


@pytest.fixture(scope="module")
def policy(tmp_path_factory, gait):
    out = tmp_path_factory.mktemp("f") / "fal.h5"
    res = run(
        "train-fal", "paper-uneven", "--gait", str(gait), "-o", str(out),
        "--set", "fal.trials=2", "--set", "fal.steps_per_trial=3",
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return out


def _reverse_centres(f):
    c = f["fal/centres"][()]
    f["fal/centres"][...] = c[:, ::-1]


def _double_tables(f):
    for name in ("phi_hip", "k_hip", "phi_knee"):
        w = f[f"fal/advantages/{name}"][()]
        del f[f"fal/advantages/{name}"]
        f["fal/advantages"].create_dataset(name, data=np.vstack([w, w]))


@pytest.mark.parametrize(
    ("change", "says"),
    [(_reverse_centres, "must increase"), (_double_tables, "162 rules")],
    ids=["reversed centres", "162-row tables"],
)
def test_evaluate_refuses_a_policy_that_export_refuses(policy, tmp_path, change, says):
    p = crafted(policy, tmp_path, change)
    res = run("evaluate", "paper-uneven", "--policy", str(p), "--terrains", "1")
    assert res.exit_code == 4 and says in res.stderr, res.output
    assert run("export", str(p), "-o", str(tmp_path / "x.pdwc")).exit_code != 0


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (
            lambda f: (
                f["learning"].__delitem__("q_table"),
                f["learning"].create_dataset("q_table", data=np.zeros((1, 24))),
            ),
            "q_table is 1×24",
        ),
        (lambda f: f["learning"].attrs.__setitem__("rng_state", "{}"), "generator state"),
        (lambda f: f["learning"].attrs.__setitem__("rng_state", "null"), "generator state"),
    ],
    ids=["1×24 table", "rng_state {}", "rng_state null"],
)
def test_resume_refuses_a_state_it_cannot_continue_exactly(partial, tmp_path, change, says):
    p = crafted(partial, tmp_path, change)
    res = run("learn-gait", PAPER, "--resume", str(p), "--set", "learn_gait.trials=6",
              "-o", str(tmp_path / "r.h5"))  # fmt: skip
    assert res.exit_code == 4 and says in res.stderr, res.output


def test_resume_refuses_a_seed_given_by_set_as_by_seed(partial, tmp_path):
    out = str(tmp_path / "r.h5")
    base = ["learn-gait", PAPER, "--resume", str(partial), "-o", out]
    by_set = run(*base, "--set", "learn_gait.seed=3", "--set", "learn_gait.trials=6")
    by_seed = run(*base, "--seed", "3", "--set", "learn_gait.trials=6")
    for res in (by_set, by_seed):
        assert res.exit_code == 1 and "continues seed 0" in res.stderr, res.output
    assert not (tmp_path / "r.h5").exists()


def test_a_set_given_twice_is_refused():
    res = run("validate", PAPER, "--set", "robot.gravity=9.8", "--set", "robot.gravity=9.7")
    assert res.exit_code == 1 and "set twice" in res.stderr


@pytest.mark.parametrize("word", ["on", "yes", "y", "off", "no"])
def test_yaml_1_1_booleans_are_text_and_no_number(word):
    data, _ = read_yaml(f"a: {word}\n", "x.yaml")
    assert data == {"a": word}
    with pytest.raises(ConfigError, match="expected a number"):
        apply_overrides(load_experiment(PAPER), {"robot.gravity": data["a"]})


@pytest.mark.parametrize(
    ("text", "value"),
    [("012", 12), ("1e3", 1000.0), ("1_000", "1_000"), ("1:30", "1:30"), ("0x1F", 31)],
)
def test_numbers_are_read_by_the_core_schema(text, value):
    assert read_yaml(f"a: {text}\n", "x.yaml")[0]["a"] == value


@pytest.mark.parametrize("value", ["9.81", True, "1e1"])
def test_text_and_booleans_are_not_coerced_to_numbers(value):
    with pytest.raises(ConfigError, match="expected a number"):
        apply_overrides(load_experiment(PAPER), {"robot.gravity": value})


def test_a_trajectory_longer_than_its_experiment_records_is_refused_unread(tmp_path):
    walk = tmp_path / "w.h5"
    assert run("simulate", PAPER, "-o", str(walk)).exit_code == 0
    assert results.read_trajectory(walk)["q"].shape[1] == 6

    def grow(f):
        for name, cols in (("t", ()), ("q", (6,))):
            del f[f"trajectory/{name}"]
            f["trajectory"].create_dataset(
                name, shape=(10**8, *cols), dtype="f8", chunks=(4096, *cols)
            )

    p = crafted(walk, tmp_path, grow)
    with pytest.raises(ResultFileError, match="declares 100,000,000 samples"):
        results.read_trajectory(p)
    res = run("animate", str(p), "-o", str(tmp_path / "a.gif"))
    assert res.exit_code == 4, res.output


def _emptied(f):
    for name in ("t", "q", "qd", "phase", "stance_leg", "foothold"):
        d = f[f"trajectory/{name}"]
        shape, dtype = (0, *d.shape[1:]), d.dtype
        del f[f"trajectory/{name}"]
        f["trajectory"].create_dataset(name, shape=shape, dtype=dtype)


def _time_reversed(f):
    f["trajectory/t"][...] = f["trajectory/t"][()][::-1]


def _phase_7(f):
    f["trajectory/phase"][0] = 7


def _nan_q(f):
    f["trajectory/q"][3, 2] = np.nan


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (_emptied, "holds no samples"),
        (_time_reversed, "time runs backwards"),
        (_phase_7, "a phase other than 1, 2, 3"),
        (_nan_q, "NaN or infinity"),
    ],
    ids=["empty", "time reversed", "phase 7", "NaN"],
)
@pytest.mark.parametrize("command", ["animate", "plot"])
def test_a_trajectory_that_is_no_walk_is_refused_by_animate_and_plot(
    tmp_path, change, says, command
):
    """animate of an empty trajectory was exit 70 (IndexError), and plot drew empty axes."""
    walk = tmp_path / "w.h5"
    assert run("simulate", PAPER, "--steps", "2", "-o", str(walk)).exit_code == 0
    p = crafted(walk, tmp_path, change)
    out = tmp_path / ("a.gif" if command == "animate" else "figs")
    res = run(command, str(p), "-o", str(out))
    assert res.exit_code == 4, res.output
    message = res.stderr.strip()
    assert len(message.splitlines()) == 1 and message.startswith(f"{p}: /trajectory")
    assert says in message and not out.exists()


@pytest.mark.parametrize(
    "text", ["a: !!int abc", "a: !!int", "a: !!float x", "a: !!timestamp 1x", "a: !!binary é"]
)
def test_an_explicit_tag_on_text_it_cannot_read_is_a_config_error(text):
    """Found by tests/results/fuzz_campaign.py: `!!int` on other text was a ValueError (exit
    70), `!!timestamp` an AttributeError."""
    for read in (lambda t: read_yaml(t, "x.yaml"), lambda t: read_value(t, "--set x")):
        with pytest.raises(ConfigError) as exc:
            read(text)
        assert len(exc.value.problems) == 1 and "\n" not in exc.value.problems[0]


def test_a_string_attribute_whose_type_bits_flipped_is_refused_not_a_crash(gait, tmp_path):
    """Found by tests/results/fuzz_campaign.py (seed 7): one flipped byte in the datatype
    message of a variable-length string attribute makes it a sequence of bytes, and reading
    it killed the process (SIGSEGV in HDF5). The tree check refuses it from its type."""
    import subprocess
    import sys

    data = bytearray(gait.read_bytes())
    vlen_string = b"\x19\x01\x01\x00\x10\x00\x00\x00"  # version 1, VLEN; string, UTF-8; 16 B
    at = data.find(vlen_string)
    assert at > 0
    data[at + 1] = 0x79  # the flip the campaign found
    bad = tmp_path / "flipped.h5"
    bad.write_bytes(bytes(data))
    code = (
        "import sys\nfrom pdwctl import results\nfrom pdwctl.errors import ResultFileError\n"
        "try:\n    results.describe(sys.argv[1])\nexcept ResultFileError as e:\n    print(e)\n"
    )
    run = subprocess.run([sys.executable, "-c", code, str(bad)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr  # -11 before
    assert "holds a sequence of uint8, not numbers or text" in run.stdout


def _read_in_a_fresh_process(path) -> str:
    """Three readers of ``path`` in a fresh process with a time limit, so that a hang or a
    crash of HDF5 fails the test and not the worker; what they refused with, a line each."""
    import subprocess
    import sys

    code = (
        "import sys\nfrom pdwctl import results\nfrom pdwctl.errors import ResultFileError\n"
        "for read in (results.describe, results.root_attrs, results.read_gait):\n"
        "    try:\n        read(sys.argv[1])\n    except ResultFileError as e:\n"
        "        print(e)\n"
    )
    ran = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120
    )
    assert ran.returncode == 0, (ran.returncode, ran.stderr)
    return ran.stdout


def test_a_global_heap_that_hdf5_would_read_for_ever_is_refused(gait, tmp_path):
    """Found by tests/results/fuzz_campaign.py (seed 31, 10,000 files): a global heap
    collection whose free-space object has size 0 leaves HDF5's parser on the same byte for
    ever (a read of one text attribute ran for 30 minutes). The heaps are walked from the
    bytes before HDF5 opens the file. In a fresh process with a time limit: without the
    check this test would hang, not fail."""
    import struct

    data = bytearray(gait.read_bytes())
    at = data.find(b"GCOL")
    size = struct.unpack_from("<Q", data, at + 8)[0]
    q = at + 16
    while struct.unpack_from("<H", data, q)[0] != 0:  # to the free-space object, index 0
        q += 16 + -(-struct.unpack_from("<Q", data, q + 8)[0] // 8) * 8
        assert q < at + size
    data[q + 8 : q + 16] = struct.pack("<Q", 0)
    bad = tmp_path / "heap.h5"
    bad.write_bytes(bytes(data))
    said = _read_in_a_fresh_process(bad)
    assert said.count("a damaged global heap") == 3, said


def test_a_damaged_virtual_dataset_is_refused_before_hdf5_decodes_it(gait, tmp_path):
    """A virtual dataset whose mapping has one changed byte crashed HDF5 2.0 (SIGSEGV when
    the dataset was opened, before any check of its storage could refuse it): its layout is
    refused from the bytes before HDF5 opens the file. In a fresh process, so that a crash
    fails this test and not the worker."""

    p = crafted(gait, tmp_path, lambda f: _virtual(f, ".", "/gait/fixed_point"))
    data = bytearray(p.read_bytes())
    name = data.rfind(b"/gait/fixed_point\x00")  # the mapping's source dataset, on the heap
    assert name > data.rfind(b"GCOL") > 0
    selection = name + len(b"/gait/fixed_point\x00")  # the source selection's encoding
    data[selection + 33] = 0x82  # one byte of it: HDF5 2.0 crashed decoding it
    p.write_bytes(bytes(data))
    said = _read_in_a_fresh_process(p)
    assert said.count("a virtual dataset's layout at byte") == 3, said


@pytest.mark.parametrize("kind", ["group", "dataset"])
def test_a_name_that_is_not_utf8_is_refused_not_an_internal_error(gait, tmp_path, kind):
    """Found by tests/results/fuzz_campaign.py (seed 3, 1,000 files): a flipped byte in a
    link name made it invalid UTF-8; h5py's visitors then hand the name over as bytes, and
    describe's str methods raised TypeError (exit 70)."""

    def rename(f):
        if kind == "group":
            f.create_group(b"gait/\xffx")
        else:
            f.create_dataset(b"\xfe\xff", data=np.zeros(2))

    p = crafted(gait, tmp_path, rename)
    for reader in (results.describe, results.root_attrs, results.read_gait):
        with pytest.raises(ResultFileError, match="is not a UTF-8 name"):
            reader(p)


@pytest.mark.parametrize("where", ["attribute", "dataset"])
def test_a_long_double_is_refused_not_a_recursion(gait, tmp_path, where):
    """Found by tests/results/fuzz_campaign.py (seed 7, after 3,500 files): flipped type
    bits made an attribute a long double, whose .item() is itself, and describe recursed
    until RecursionError (exit 70)."""

    def widen(f):
        if where == "attribute":
            f["gait"].attrs["x"] = np.longdouble(1.5)
        else:
            f["gait"].create_dataset("x", data=np.ones(3, dtype=np.longdouble))

    p = crafted(gait, tmp_path, widen)
    for reader in (results.describe, results.root_attrs, results.read_gait):
        with pytest.raises(ResultFileError, match="float128, not numbers or text"):
            reader(p)


def test_a_string_that_declares_gigabytes_is_refused_within_the_memory_bound(gait, tmp_path):
    """Found by tests/results/fuzz_campaign.py (seed 7, 10,200 files): a variable-length
    string whose stored length was damaged declares 3 GB, and HDF5 allocated them (a 4 GB
    peak) before it found the heap object shorter. Reads run under a bound on the memory
    they may map (results._memory_bound): the allocation fails, HDF5 says so, exit 4."""
    import struct
    import subprocess
    import sys
    from pathlib import Path

    data = bytearray(gait.read_bytes())
    heaps = [i for i in range(len(data)) if data.startswith(b"GCOL", i)]
    ids = [data.find(struct.pack("<IQ", 4, g)) for g in heaps]  # a 4-byte string, "gait"
    at = next(i for i in ids if i >= 0)
    data[at : at + 4] = struct.pack("<I", 3_000_000_000)
    bad = tmp_path / "long.h5"
    bad.write_bytes(bytes(data))
    campaign = Path(__file__).with_name("fuzz_campaign.py").parent
    code = (
        f"import sys\nsys.path.insert(0, {str(campaign)!r})\nimport fuzz_campaign\n"
        "from pdwctl import results\nfrom pdwctl.errors import ResultFileError\n"
        "try:\n    results.describe(sys.argv[1])\nexcept ResultFileError as e:\n    print(e)\n"
        "print('peak', fuzz_campaign.peak_mb())\n"
    )
    run = subprocess.run([sys.executable, "-c", code, str(bad)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    said, peak = run.stdout.strip().rsplit("\n", 1)
    assert said.startswith(f"{bad}: damaged result file") and "allocation failed" in said
    assert float(peak.split()[1]) < 200, run.stdout
