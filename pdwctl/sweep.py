"""Many runs on an executor: a local process pool, or an existing Dask cluster.

A sweep file names a base experiment, a command and axes (``seed`` or any experiment field
by its dotted path, each a list or a range). Every combination is one task. On a local pool
each worker writes its own run file; on a cluster, whose workers may not share this disk, the
tasks return their results and the driver writes them. Either way a file is written
atomically, so a complete file means a finished run. Every run file carries a fingerprint of
its command, resolved experiment, axis values and input files: a re-run skips a run only when
that fingerprint matches and the run was not interrupted; a stale or interrupted result is
run again. A failed run is recorded with its error.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import re
import traceback
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from . import files, results
from .app.commands import COMMANDS, Inputs
from .config import ConfigError, Experiment, Strict, apply_overrides, dump_yaml, load_experiment
from .errors import PdwctlError
from .execution import gather

# The experiment field that a sweep's ``seed`` axis sets: the one each command's --seed sets
# (its command object's seed_field). find-gait draws nothing at random: there the axis only
# labels the runs.
SEED_FIELD = {c.name: c.seed_field for c in COMMANDS.values() if c.seed_field is not None}
CommandName = Literal[tuple(COMMANDS)]  # type: ignore[valid-type]

MAX_RUNS = 100_000  # runs in one sweep: beyond it, a typo in a range rather than a plan
SLUG = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")  # a sweep's name: one folder's name


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


class SweepFile(Strict):
    """A grid of runs of one command over one base experiment."""

    name: str = Field(
        description="Short name of the sweep, and its folder under results/sweeps: letters, "
        "digits, '.', '_' and '-', starting with a letter or digit, at most 100 characters.",
    )
    experiment: str = Field(description="Base experiment file, relative to the sweep file.")
    command: CommandName = Field(description="What every run does.")
    gait: str | None = Field(None, description="train-fal: the target gait file.")
    policy: str | None = Field(None, description="evaluate: the policy file.")
    axes: dict[str, Any] = Field(
        description="Axis → values: a list, or {range: [start, stop, step]}. 'seed' is the "
        "command's seed; any other key is an experiment field by its dotted path."
    )

    @field_validator("name")
    @classmethod
    def _slug(cls, name: str) -> str:
        if not SLUG.fullmatch(name):
            raise ValueError(
                f"{name[:40]!r} is not a sweep name: letters, digits, '.', '_' and '-', "
                "starting with a letter or digit, at most 100 characters (it names a folder)"
            )
        return name

    @field_validator("axes")
    @classmethod
    def _ranges(cls, axes: dict[str, Any]) -> dict[str, list[Any]]:
        out = {}
        for key, values in axes.items():
            if isinstance(values, dict):
                bounds = values.get("range")
                if (
                    set(values) != {"range"}
                    or not isinstance(bounds, list)
                    or not 2 <= len(bounds) <= 3
                    or not all(_number(b) for b in bounds)
                ):
                    raise ValueError(
                        f"axis {key}: a range is {{range: [start, stop, step]}} of numbers"
                    )
                start, stop, *step = bounds
                by = step[0] if step else 1
                if not all(np.isfinite([start, stop, by])) or by == 0:
                    raise ValueError(
                        f"axis {key}: a range's start, stop and step must be finite numbers, "
                        "and its step not 0"
                    )
                count = int(np.ceil((stop - start) / by))
                if count > MAX_RUNS:
                    raise ValueError(
                        f"axis {key}: the range has {count} values; a sweep has at most "
                        f"{MAX_RUNS} runs"
                    )
                values = np.arange(start, stop, by).tolist()
            if not isinstance(values, list):
                raise ValueError(f"axis {key}: a list of values, or {{range: [start, stop, step]}}")
            if not values:
                raise ValueError(f"axis {key}: no values")
            out[key] = values
        return out

    @model_validator(mode="after")
    def _runs(self) -> SweepFile:
        runs = int(np.prod([len(v) for v in self.axes.values()], dtype=object))
        if runs > MAX_RUNS:
            raise ValueError(f"axes: {runs} runs; a sweep has at most {MAX_RUNS}")
        seeded = SEED_FIELD.get(self.command)
        if "seed" in self.axes and seeded in self.axes:
            raise ValueError(
                f"axes: 'seed' and '{seeded}' both set {self.command}'s seed (the seed axis is "
                f"{seeded}); keep one"
            )
        return self


@dataclass(frozen=True)
class Run:
    index: int
    values: dict[str, Any]

    @property
    def slug(self) -> str:
        parts = [f"{k}={v}" for k, v in self.values.items()]
        return f"{self.index:04d}_" + re.sub(r"[^A-Za-z0-9=._-]+", "-", "_".join(parts))


@dataclass
class Outcome:
    run: Run
    status: str  # "done", "skipped", "failed"
    headline: dict[str, Any] = field(default_factory=dict)
    error: str = ""


def load_sweep(path: Path) -> SweepFile:
    """A sweep file, read as safely as an experiment (config.read_yaml) and validated."""
    from .config import read_text, read_yaml, validation_problems

    data, marks = read_yaml(read_text(path, "the sweep"), str(path), "sweep")
    if isinstance(data, dict) and "robot" in data and "axes" not in data:
        raise ConfigError(  # rather than three missing fields and a dozen unknown ones
            [
                f"{path}: an experiment, not a sweep file: a sweep names an experiment, a "
                "command and axes (README: Sweeps and the reproduction)"
            ]
        )
    try:
        return SweepFile.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(validation_problems(exc, marks, str(path))) from None


def axis_marks(path: Path, top: tuple[str, ...] = ()) -> dict[str, str]:
    """``file:line:column`` of each axis key of a sweep file (and of the ``top``-level keys
    named), for its error messages."""
    from .config import _marks, compose_yaml

    marks = _marks(compose_yaml(path.read_text(encoding="utf-8")))
    axes = {k[1]: v for k, v in marks.items() if len(k) == 2 and k[0] == "axes"}
    named = {k[0]: v for k, v in marks.items() if len(k) == 1 and k[0] in top}
    return {key: f"{path}:{line}:{col}" for key, (line, col) in {**axes, **named}.items()}


def run_overrides(command: str, values: dict[str, Any]) -> dict[str, Any]:
    """A run's axis values as experiment overrides, ``seed`` as its command's seed field."""
    overrides = {k: v for k, v in values.items() if k != "seed"}
    if "seed" in values and command in SEED_FIELD:
        overrides[SEED_FIELD[command]] = values["seed"]
    return overrides


def checked_experiments(sweep_path: Path, sweep: SweepFile, exp: Experiment) -> dict[int, str]:
    """Every run's resolved experiment as YAML (its seed included), by run index; or, before
    any run starts, ConfigError naming the axis (file:line:column), the field and the value."""
    where = axis_marks(sweep_path)
    if "seed" in sweep.axes and sweep.command in SEED_FIELD:  # its errors point at the axis
        where[SEED_FIELD[sweep.command]] = where.get("seed", str(sweep_path))
    problems: list[str] = []
    resolved: dict[int, str] = {}
    seen: dict[str, str] = {}  # runs of the same values share one resolution
    for run in runs_of(sweep):
        overrides = run_overrides(sweep.command, run.values)
        key = json.dumps(overrides, sort_keys=True, default=str)
        try:
            if key not in seen:
                seen[key] = apply_overrides(exp, overrides, where).to_yaml()
            resolved[run.index] = seen[key]
        except ConfigError as exc:
            problems.extend(p for p in exc.problems if p not in problems)
    if problems:
        raise ConfigError(problems)
    return resolved


def runs_of(sweep: SweepFile) -> list[Run]:
    keys = list(sweep.axes)
    combos = itertools.product(*(sweep.axes[k] for k in keys))
    return [Run(i, dict(zip(keys, c, strict=True))) for i, c in enumerate(combos)]


def task(
    command: str, exp_yaml: str, values: dict[str, Any], gait: str | None, policy: str | None
) -> dict[str, Any]:
    """One run, in a worker, through the command's object (app.commands): returns what the
    driver writes (no file I/O but reading inputs)."""
    from .config import parse_experiment

    exp = parse_experiment(exp_yaml, "sweep")
    overrides = run_overrides(command, values)
    if overrides:
        exp = apply_overrides(exp, overrides)
    done = COMMANDS[command](exp, Inputs(gait=gait, policy=policy)).run()
    return {"done": done, "headline": done.headline, "interrupted": done.interrupted}


def task_writing(
    path: str | None, print_: str, command: str, exp_yaml: str, values: dict[str, Any], *inputs: Any
) -> dict[str, Any]:
    """``task``, then (``path`` given: a local pool, whose workers share the driver's disk) the
    run file written in the worker, so that writing runs in parallel and only the headline
    travels back; else the whole result goes back for the driver to write (a cluster)."""
    res = task(command, exp_yaml, values, *inputs)
    res["fingerprint"] = print_
    if path is None:
        return res
    write_run(Path(path), res)
    return {"written": True, "headline": res["headline"], "interrupted": res["interrupted"]}


def write_run(path: Path, res: dict[str, Any]) -> None:
    """The driver's writer: one result file per run, through its command's own writer, with
    the run's marks (fingerprint, interrupted, headline)."""
    marks = (res.get("fingerprint", ""), bool(res["interrupted"]), res["headline"])
    res["done"].write(path, marks)


def fingerprint(command: str, resolved_yaml: str, values: dict[str, Any], inputs: dict) -> str:
    """What makes a run's result valid: its command, its resolved experiment, its axis values
    and the bytes of its input files (a regenerated gait is a new input)."""
    h = hashlib.sha256()
    spec = {"command": command, "experiment": resolved_yaml, "values": values}
    h.update(json.dumps(spec, sort_keys=True, default=str).encode())
    for name, path in sorted(inputs.items()):
        if path is not None:
            h.update(name.encode())
            h.update(Path(path).read_bytes())
    return h.hexdigest()


def run_state(path: Path, expected: str) -> str:
    """``complete`` (a finished run of this very fingerprint), ``missing``, ``stale`` (another
    experiment, command or input) or ``interrupted`` (stopped before its end)."""
    try:
        attrs = results.root_attrs(path)
    except results.ResultFileError:
        return "missing"
    if str(attrs.get("run_fingerprint", "")) != expected:
        return "stale"
    return "interrupted" if bool(attrs.get("run_interrupted", False)) else "complete"


def run_sweep(
    sweep_path: Path,
    outdir: Path,
    executor: Executor,
    on_done: Callable[[Outcome], None] | None = None,
    on_start: Callable[[int], None] | None = None,
) -> list[Outcome]:
    """Every run not already complete in ``outdir``, then the summary HDF5 and CSV;
    ``on_start`` is told the run count once every run's experiment has validated."""
    sweep = load_sweep(sweep_path)
    base = sweep_path.parent
    if not (base / sweep.experiment).is_file():
        where = axis_marks(sweep_path, ("experiment",)).get("experiment", str(sweep_path))
        raise ConfigError(
            [
                f"{where}: experiment: {sweep.experiment}: no such file (paths are relative to "
                "the sweep file's folder)"
            ]
        )
    exp: Experiment = load_experiment(base / sweep.experiment)
    gait = str(base / sweep.gait) if sweep.gait else None
    policy = str(base / sweep.policy) if sweep.policy else None
    needs = COMMANDS[sweep.command].needs  # the input file the command cannot run without
    if needs is not None and {"gait": gait, "policy": policy}[needs] is None:
        raise ConfigError([f"{sweep_path}: {needs}: {sweep.command} needs a {needs} file"])
    resolved = checked_experiments(sweep_path, sweep, exp)
    base_yaml = exp.to_yaml()
    runs = runs_of(sweep)
    if on_start is not None:
        on_start(len(runs))
    (outdir / "runs").mkdir(parents=True, exist_ok=True)
    local = isinstance(executor, ProcessPoolExecutor)  # workers on this machine's disk
    outcomes: dict[int, Outcome] = {}
    calls: list[tuple[Any, tuple]] = []
    submitted: list[Run] = []
    prints: dict[int, str] = {}
    replaced: dict[int, str] = {}
    for run in runs:
        path = outdir / "runs" / f"{run.slug}.h5"
        prints[run.index] = fingerprint(
            sweep.command, resolved[run.index], run.values, {"gait": gait, "policy": policy}
        )
        state = run_state(path, prints[run.index])
        if state == "complete":
            outcomes[run.index] = Outcome(run, "skipped", _headline(path))
            if on_done:
                on_done(outcomes[run.index])
            continue
        if state in ("stale", "interrupted"):
            replaced[run.index] = state
        to = str(path) if local else None
        args = (to, prints[run.index], sweep.command, base_yaml, run.values, gait, policy)
        calls.append((task_writing, args))
        submitted.append(run)

    def finished(i: int, fut: Any) -> None:
        run = submitted[i]
        try:
            res = fut.result()
            if not res.get("written"):
                write_run(outdir / "runs" / f"{run.slug}.h5", res)
            status = "interrupted" if res.get("interrupted") else "done"
            outcomes[run.index] = Outcome(run, status, res["headline"])
            if run.index in replaced:
                outcomes[run.index].error = f"replaced a {replaced[run.index]} result"
        except Exception as exc:  # a failed run is recorded, the others go on
            # a user's error is its message (as the CLI prints it); anything else is a bug,
            # named by its type
            msg = (
                str(exc)
                if isinstance(exc, PdwctlError)
                else "".join(traceback.format_exception_only(type(exc), exc)).strip()
            )
            outcomes[run.index] = Outcome(run, "failed", error=msg)
        if on_done:
            on_done(outcomes[run.index])

    got = gather(executor, calls, finished)
    for i in got.not_started:  # a stop signal came first: a re-run does them
        outcomes[submitted[i].index] = Outcome(submitted[i], "not started")
    ordered = [outcomes[r.index] for r in runs]
    write_summary(outdir, sweep, ordered)
    return ordered


def _headline(path: Path) -> dict[str, Any]:
    attrs = results.root_attrs(path)
    return {k[len("headline/") :]: v for k, v in attrs.items() if k.startswith("headline/")}


def write_summary(outdir: Path, sweep: SweepFile, outcomes: list[Outcome]) -> None:
    keys = sorted({k for o in outcomes for k in o.headline})
    axes = list(sweep.axes)
    rows = []
    for o in outcomes:
        row = {
            "run": o.run.slug,
            "status": o.status,
            "error": o.error,
            **{a: o.run.values[a] for a in axes},
            **{k: results.plain(o.headline.get(k, "")) for k in keys},
        }
        rows.append(row)
    fields = ["run", *axes, "status", *keys, "error"]
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=fields)
    w.writeheader()
    w.writerows(rows)
    files.atomic_write(outdir / "summary.csv", text.getvalue().encode("utf-8"))
    columns = {
        "run": [r["run"] for r in rows],
        "status": [r["status"] for r in rows],
        "error": [r["error"] for r in rows],
        **{f"axes/{a}": [r[a] for r in rows] for a in axes},
        **{f"headline/{k}": [r[k] for r in rows] for k in keys},
    }
    results.write_sweep_summary(
        outdir / "summary.h5",
        dump_yaml(sweep.model_dump(mode="json")),
        columns,
    )
