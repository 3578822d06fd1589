"""Experiment files: validation errors as file:line:column: field: message, and the schema."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import EXPERIMENTS, ROOT
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.config import json_schema, load_experiment, parse_experiment
from pdwctl.errors import ConfigError

GOOD = (EXPERIMENTS / "paper-flat.yaml").read_text()


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "exp.yaml"
    p.write_text(text)
    return p


def line(text: str, needle: str) -> int:
    """The 1-based line on which ``needle`` first stands in ``text``."""
    return text[: text.index(needle)].count("\n") + 1


G = line(GOOD, "gravity: 9.81")  # the lines the messages must name, found, not hard-coded
BAD = {
    "unknown field": (
        GOOD.replace("gravity: 9.81", "gravity: 9.81\n  gravty: 9.8"),
        f":{G + 1}:3: robot.gravty: unknown field",
    ),
    "wrong type": (
        GOOD.replace("theta1: 0.345", "theta1: fast"),
        f":{line(GOOD, 'theta1: 0.345')}:3: initial.theta1: expected a number, not 'fast'",
    ),
    "negative mass": (
        GOOD.replace("thigh: {mass: 0.5", "thigh: {mass: -0.5"),
        f":{line(GOOD, 'thigh: {mass')}:11: robot.thigh.mass: Input should be greater than or "
        "equal to 0",
    ),
    "malformed yaml": (GOOD.replace("phase2: [9.54", "phase2: [[9.54"), ": yaml: "),
    "missing field": (
        GOOD.replace("  theta1_dot: -1.56\n", ""),
        f":{line(GOOD, 'initial:')}:1: initial.theta1_dot: required field is missing",
    ),
    "a key given twice": (
        GOOD + "name: other\n",
        f":{GOOD.count(chr(10)) + 1}:1: name: given twice (lines {line(GOOD, 'name:')} and "
        f"{GOOD.count(chr(10)) + 1})",
    ),
    "a nested key given twice": (
        GOOD.replace("gravity: 9.81", "gravity: 9.81\n  gravity: 3.0"),
        f":{G + 1}:3: robot.gravity: given twice (lines {G} and {G + 1})",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_experiment_gives_one_line_per_problem(tmp_path, case):
    text, expected = BAD[case]
    p = write(tmp_path, text)
    result = CliRunner().invoke(app, ["validate", str(p)])
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(str(p) + ":")
    assert expected in lines[0]
    assert "Traceback" not in result.output


def test_missing_file(tmp_path):
    result = CliRunner().invoke(app, ["validate", str(tmp_path / "nope.yaml")])
    assert result.exit_code == 1
    assert (
        result.stderr.strip()
        == f"{tmp_path / 'nope.yaml'}: cannot read the experiment: no such file"
    )


@pytest.mark.parametrize("case", [*sorted(BAD), "missing file"])
def test_errors_through_a_real_process(tmp_path, case):
    if case == "missing file":
        p, expected = tmp_path / "nope.yaml", ": cannot read the experiment: no such file"
    else:
        p, expected = write(tmp_path, BAD[case][0]), BAD[case][1]
    proc = subprocess.run(
        [sys.executable, "-m", "pdwctl", "validate", str(p)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and lines[0].startswith(str(p))
    assert proc.stdout == ""


def test_several_problems_each_get_a_line(tmp_path):
    text = GOOD.replace("theta1: 0.345", "theta1: fast").replace("gravity: 9.81", "gravity: -1")
    with pytest.raises(ConfigError) as err:
        parse_experiment(text, "x.yaml")
    assert len(err.value.problems) == 2


def test_validate_prints_the_resolved_experiment():
    result = CliRunner().invoke(app, ["validate", str(EXPERIMENTS / "paper-flat.yaml")])
    assert result.exit_code == 0
    resolved = parse_experiment(result.stdout, "resolved")
    assert resolved == load_experiment(EXPERIMENTS / "paper-flat.yaml")
    assert "hip_height_min" in result.stdout  # defaults are filled in


@pytest.mark.parametrize("path", sorted(EXPERIMENTS.glob("*.yaml")), ids=lambda p: p.stem)
def test_bundled_experiments_validate(path):
    load_experiment(path)


def test_committed_schema_is_current():
    committed = ROOT / "schemas" / "experiment.schema.json"
    assert committed.read_text() == json_schema(), "run `pdwctl schema` and commit it"
    schema = json.loads(committed.read_text())
    mass = schema["$defs"]["LinkConfig"]["properties"]["mass"]
    assert "kg" in mass["description"]


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("theta1: 0.345", "theta1: .nan", "initial.theta1"),
        ("gravity: 9.81", "gravity: .inf", "robot.gravity"),
        ("thigh: {mass: 0.5", "thigh: {mass: .inf", "robot.thigh.mass"),
        ("phase2: [9.54", "phase2: [.nan", "actions.phase2.0"),
    ],
)
def test_every_number_is_finite(tmp_path, old, new, field):
    assert old in GOOD
    with pytest.raises(ConfigError) as err:
        parse_experiment(GOOD.replace(old, new), "x.yaml")
    assert any(f": {field}: " in p and "finite" in p for p in err.value.problems), err.value


def test_floor_ranges_run_from_low_to_high():
    with pytest.raises(ConfigError, match=r"fal: .*low \(0.02\) must not exceed high"):
        parse_experiment(GOOD + "fal: {low: 0.02, high: -0.04}\n", "x.yaml")
    with pytest.raises(ConfigError, match=r"ranges\[0\] \(steps\): low"):
        parse_experiment(GOOD + "evaluate: {ranges: [[steps, 0.01, -0.01]]}\n", "x.yaml")


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ("failure: {step_time_limit: 1.0e+308}\n", "failure.step_time_limit"),
        ("simulation: {steps: 15, record_rate: 1.0e+12}", "simulation.record_rate"),
        ("simulation: {steps: 1000000000}", "simulation.steps"),
        ("simulation: {steps: 50000}", "(root)"),  # within its range, but the record is not
    ],
)
def test_values_that_would_crash_later_are_refused_now(extra, field):
    text = (
        GOOD.replace("simulation: {steps: 15}", extra) if extra.startswith("sim") else GOOD + extra
    )
    assert text != GOOD
    with pytest.raises(ConfigError) as err:
        parse_experiment(text, "x.yaml")
    assert any(f": {field}: " in p for p in err.value.problems), err.value


def test_a_massless_leg_is_refused():
    text = GOOD.replace(
        "shin: {mass: 0.5, length: 0.3, inertia: 0.004}",
        "shin: {mass: 0, length: 0.3, inertia: 0}",
    ).replace("foot: {mass: 0.1", "foot: {mass: 0")
    assert "shin: {mass: 0," in text and "foot: {mass: 0," in text
    with pytest.raises(ConfigError, match="every leg segment needs mass or inertia"):
        parse_experiment(text, "x.yaml")


def test_steps_on_the_command_line_are_checked_like_the_file():
    result = CliRunner().invoke(app, ["simulate", "paper-flat", "--steps", "100000"])
    assert result.exit_code == 1 and result.stderr.startswith("--steps: simulation.steps:")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "a: &a [x,x,x,x,x,x,x,x,x]\n"
            + "".join(
                f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n"
                for p, c in zip("abcdefgh", "bcdefghi", strict=True)
            ),
            "expands to more than 100,000 nodes",
        ),
        (  # under the 50-alias guard: 5 levels of 9 aliases, 9⁵ = 59,049 lists of 9 each
            "a: &a [x,x,x,x,x,x,x,x,x]\n"
            + "".join(
                f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n"
                for p, c in zip("abcde", "bcdef", strict=True)
            ),
            "expands to more than 100,000 nodes",
        ),
        ("a: &a [1, *a]\n", "alias *a refers to itself"),
        ("a: [" + ",".join(["*x"] * 51) + "]\nx: &x 1\n", "more than 50 aliases"),
        ("a: " + "[" * 3000 + "]" * 3000 + "\n", "nested deeper than 64 levels"),
    ],
    ids=[
        "billion laughs",
        "bomb under the alias guard",
        "self reference",
        "51 aliases",
        "3000 brackets",
    ],
)
def test_yaml_that_would_expand_or_nest_without_bound_is_refused_at_once(text, message):
    """Before the guard: validate held a 1.5 KB alias file past 40 s at 1.3 GB; the other two
    raised RecursionError."""
    import re

    with pytest.raises(ConfigError, match=re.escape(message)):
        parse_experiment(text, "x.yaml")


def test_a_config_error_crosses_a_process_boundary_whole():
    """Sweep and --seeds workers raise ConfigError in a child; unpickled in the driver it must
    keep its lines (it was rebuilt from its message, one character per line)."""
    import pickle

    err = pickle.loads(pickle.dumps(ConfigError(["a.yaml:1:1: x: bad", "a.yaml:2:1: y: bad"])))
    assert err.problems == ["a.yaml:1:1: x: bad", "a.yaml:2:1: y: bad"]
    assert str(err) == "a.yaml:1:1: x: bad\na.yaml:2:1: y: bad"


def test_bundled_experiments_point_editors_at_the_schema():
    """The first line names the JSON schema (yaml-language-server), by a path that resolves
    both in a checkout and in the wheel (experiments/ and schemas/ sit side by side in both)."""
    from pdwctl import bundled

    for name in bundled.experiment_names():
        path = bundled.experiment(name)
        first = path.read_text(encoding="utf-8").splitlines()[0]
        assert first.startswith("# yaml-language-server: $schema="), name
        schema = (path.parent / first.split("$schema=", 1)[1]).resolve()
        assert schema == bundled.schema().resolve() and schema.is_file(), name


@pytest.mark.parametrize("name", sorted(p.stem for p in EXPERIMENTS.glob("*.yaml")))
def test_libyaml_reads_and_writes_an_experiment_as_the_pure_python_yaml_does(name):
    """Experiments are read and dumped by libyaml when PyYAML has it: the data, every key's
    line and column, and the resolved experiment's text must be those of the pure-Python
    parser and emitter, or a run's fingerprint and its messages would depend on the build."""
    import yaml

    from pdwctl import config

    text = (EXPERIMENTS / f"{name}.yaml").read_text()
    fast_data, fast_node = config._compose(text, "x", config.SafeLoader)
    slow_data, slow_node = config._compose(text, "x", yaml.SafeLoader)
    assert fast_data == slow_data
    assert config._marks(fast_node) == config._marks(slow_node)
    data = load_experiment(EXPERIMENTS / f"{name}.yaml").model_dump(mode="json")
    assert config.dump_yaml(data) == yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
