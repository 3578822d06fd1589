"""What each command does between its inputs and its report, for the CLI: the multi-seed
runs of learn-gait and train-fal, analyze, the sweep and reproduce on a pool, show, export,
the figures. Each ends in a ``Finished``: the lines of the report, the warnings, and what
a stop signal left (``RunInterruptedError``, exit 128 + the signal) or the error to raise after the
report. The CLI shows it; nothing here prints or knows the terminal."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import NoGaitError, PdwctlError, RunInterruptedError

if TYPE_CHECKING:  # imported where used: the CLI's start need not build the models
    from ..config import Experiment

log = logging.getLogger("pdwctl")


@dataclass
class Finished:
    """A command's end, once its file is written: the report's ``lines`` (``json`` is the
    file to describe with --json), ``warnings`` for the log, then the stop signal's message
    (``stopped``: exit 128 + the signal), an ``error`` raised after the report, or a bare
    exit ``code``."""

    lines: list[str]
    json: Path | None = None
    warnings: list[str] = field(default_factory=list)
    stopped: str | None = None
    error: PdwctlError | None = None
    code: int = 0


def output(
    exp: Experiment,
    kind: str,
    given: Path | None,
    seed: int | None = None,
    what: str = "",
    stem: str | None = None,
) -> Path:
    """The result file to write (``results/<stem>-<kind>.h5`` unless given, ``stem``
    inputs.run_stem's, else the experiment's name), checked
    before any work starts, so a long run never ends unable to write; and the line that says
    what is starting: the experiment, its seed, ``what`` it runs on, where the result goes."""
    from .. import files

    out = given if given is not None else Path("results") / f"{stem or exp.name}-{kind}.h5"
    files.check_writable(out)
    if out.is_file():  # said before the work, so a run that would clobber can be stopped
        log.info(f"{out} exists: it is replaced when this run ends")
    elif given is not None and not out.parent.exists():  # results/ is the default's own
        log.info(f"{out.parent} does not exist: it is made when the result is written")
    seeded = "" if seed is None else f", seed {seed}"
    log.info(f"{kind}: experiment {exp.name}{seeded}{', ' + what if what else ''} -> {out}")
    compile_notice()
    return out


def compile_notice() -> None:
    """Say so when the physics is about to be compiled (a cold cache: the first run)."""
    from ..walker import COMPILE_SECONDS, cache_is_cold

    if cache_is_cold():
        log.info(
            "compiling the physics for this machine (first run only: about "
            f"{COMPILE_SECONDS['simulate']} s, learn-gait about {COMPILE_SECONDS['learn-gait']} s, "
            f"train-fal about {COMPILE_SECONDS['train-fal']} s)"
        )


def described(path: Path) -> dict[str, Any]:
    """What a result file is (``pdwctl show``; --json's document)."""
    from .. import results

    return results.describe(path)


def write_schema(out: Path) -> None:
    """The experiment JSON schema, written whole."""
    from .. import config, files

    files.check_writable(out)
    files.atomic_write(out, config.json_schema().encode("utf-8"))


def simulated(done: Any, out: Path, steps: int) -> Finished:
    """simulate after its walk: the file written, the summary line, and what a stop kept."""
    from .report import summary_line

    done.write(out)
    finished = Finished([f"{summary_line(done.value.outcome)} -> {out}"])
    if done.interrupted:
        walked = done.value.walk.steps
        finished.stopped = f"interrupted after {walked} of {steps} steps; the file holds them"
    return finished


# --- learn-gait and train-fal: one seed with a trial bar, or several on a pool


def seeded(
    first: int,
    seeds: int,
    one: Callable[[int, Any], Any],
    many: Callable[..., Any],
    on_trial: Callable[..., None] | None,
    on_seed: Callable[[Any], None] | None,
) -> Any:
    """One seed (``one(seed, on_trial)``), or several on a pool (``many(seeds, on_done)``):
    the seeds that ran (core.SeedRuns). RunInterruptedError when a stop signal came before any
    seed ran."""
    from .core import SeedRuns

    if seeds == 1:
        return SeedRuns([one(first, on_trial)], [])
    got = many(list(range(first, first + seeds)), on_done=on_seed)
    if not got.runs:
        raise RunInterruptedError("interrupted before any seed ran; nothing was written")
    return got


def learn_gait_runs(
    exp: Experiment, seeds: int, workers: int, previous: Any, on_trial: Any, on_seed: Any
) -> Any:
    """learn-gait's seeds, continuing ``previous`` (--resume) if given: one seed's run, or a
    multi-seed file's (core.SeedsResume: its kept seeds as they are, the rest run)."""
    from ..learning.gait import learn_gait
    from .core import SeedsResume, learn_many, resume_many

    many = partial(learn_many, exp, workers=workers)
    if isinstance(previous, SeedsResume):
        return resume_many(previous, many, on_done=on_seed)
    one = partial(learn_gait, exp, resume=previous)
    return seeded(exp.learn_gait.seed, seeds, one, many, on_trial, on_seed)


def learned_gait(
    exp: Experiment, got: Any, workers: int, experiment: Path, out: Path, sets: Any = None
) -> Finished:
    """learn-gait after its runs: the gait chosen (learn_gait.select), the file written, the
    report, how to resume an interrupted run, or NoGaitError if no gait was found."""
    from . import report
    from .core import learned_episode, seed_rows, write_trained

    best, many, gaits, lines = _selected(exp, got, workers)
    write_trained(out, exp, best, learned_episode(exp, best), many, gaits=gaits, seeds=got)
    lines += report.trials_lines(got.runs, seed_rows, best)
    done = Finished(lines, json=out)
    if got.many and got.interrupted:
        resume_with = f"pdwctl learn-gait {experiment} --resume {out}{_sets(sets)}"
        done.stopped = seeds_interrupted(got, out, resume_with)
    elif best.interrupted:
        resume_with = f"pdwctl learn-gait {experiment} --resume {out}{_sets(sets)}"
        done.stopped = f"interrupted after {best.trials} trials; resume with: {resume_with}"
    else:
        done.lines.append(f"-> {out}")
    if best.gait is None:
        done.error = NoGaitError(
            f"no gait: the greedy policy did not settle onto a stable gait within "
            f"{exp.learn_gait.trials} trials (learn_gait.trials); the file holds what was "
            f"learned, raise learn_gait.trials and continue with --resume {out}"
        )
    return done


def _selected(
    exp: Experiment, got: Any, workers: int
) -> tuple[Any, list[Any] | None, dict[str, Any] | None, list[str]]:
    """The run whose gait becomes /gait and, with several seeds, the runs for /seeds and
    /gaits (learn_gait.select), with one line per distinct gait and its measures. After a
    stop signal no gait is measured: /gait holds the first seed's gait, and /gaits is left
    out."""
    from . import report
    from .core import chosen_gait

    runs = got.runs
    if not got.many:
        return runs[0], None, None, []
    if got.interrupted:
        return next((r for r in runs if r.gait is not None), runs[0]), runs, None, []
    log.info(f"measuring each distinct gait on validation floors ({exp.learn_gait.select})")
    best, gaits = chosen_gait(exp, runs, workers)
    if gaits is None:  # stopped while measuring: every seed is kept, no choice is made
        got.selection_stopped = True
        return best, runs, None, []
    return best, runs, gaits, report.chosen_gait_lines(exp, gaits)


def _sets(sets: list[str] | None) -> str:
    """The ``--set`` options of a run, as a command that repeats it takes them (quoted)."""
    import shlex

    return "".join(f" --set {shlex.quote(s)}" for s in sets or [])


def seeds_interrupted(got: Any, out: Path, resume_with: str) -> str:
    """A multi-seed run that a stop signal cut short: what the file keeps, and the command
    that finishes it (--resume: the seeds in hand continue, the others start)."""
    return (
        f"interrupted: {got.account()}; {out} holds the seeds that ran, marked interrupted; "
        f"resume with: {resume_with}"
    )


def fal_runs(
    exp: Experiment,
    target: Any,
    seeds: int,
    workers: int,
    on_trial: Any,
    on_seed: Any,
    previous: Any = None,
) -> Any:
    """train-fal's seeds on the target gait, continuing ``previous`` (--resume) if given:
    one seed's run, or a multi-seed file's (core.SeedsResume)."""
    from ..learning.train_fal import train_fal
    from .core import SeedsResume, fal_many, resume_many

    many = partial(fal_many, exp, target, workers=workers)
    if isinstance(previous, SeedsResume):
        return resume_many(previous, many, on_done=on_seed)
    one = partial(train_fal, exp, target, resume=previous)
    return seeded(exp.fal.seed, seeds, one, many, on_trial, on_seed)


def trained_fal(
    exp: Experiment,
    target: Any,
    got: Any,
    out: Path,
    experiment: Path,
    gait: Path,
    sets: Any = None,
) -> Finished:
    """train-fal after its runs: the file written, the report, a warning if the policy breaks
    the gait on flat floor, and what an interrupted run kept."""
    from ..learning.train_fal import flat_floor_check
    from . import report
    from .core import write_fal_seeds

    write_fal_seeds(out, exp, target, got)
    runs = got.runs
    done = Finished([*report.fal_lines(exp, runs), f"-> {out}"])
    flat = flat_floor_check(exp, target, runs[0].w, runs[0].policy)
    if flat.steps < exp.fal.steps_per_trial:  # where the target gait alone walks for ever
        done.warnings.append(
            f"warning: the trained policy falls on flat floor at step {flat.steps + 1} "
            f"({flat.failure}), where the target gait alone walks; its rules learned offsets "
            "that break the gait (train on easier floors or for more trials; see the README)"
        )
    again = f"pdwctl train-fal {experiment} --gait {gait} --resume {out}{_sets(sets)}"
    if got.many and got.interrupted:
        done.stopped = seeds_interrupted(got, out, again)
    elif runs[0].interrupted:
        held = f"the file holds that policy; resume with: {again}"
        done.stopped = f"interrupted after {runs[0].trials} trials; {held}"
    return done


# --- evaluate, analyze


def evaluated(done: Any, out: Path) -> Finished:
    """evaluate after its run: what was evaluated written (nothing at all: RunInterruptedError, with
    nothing written), its table, and what a stop left undone."""
    from . import report

    e = done.value
    if not e.table:
        raise RunInterruptedError("interrupted before any evaluation finished; nothing was written")
    done.write(out)
    finished = Finished([*report.evaluation_lines(e.table, e.about), f"-> {out}"], json=out)
    if e.left:
        n = sum(len(c) for c in e.table.values())
        finished.stopped = f"interrupted after {n} evaluations, {e.left} left; the file holds them"
    return finished


def analysis_inputs(result: Path, sets: list[str] | None) -> tuple[Experiment, tuple, Path]:
    """analyze's policy (target gait, FAL or None), its experiment (the file's own, with
    --set) and its default result file, ``results/<RESULT's stem>-robustness.h5``."""
    from .. import results
    from .core import analysis_experiment
    from .inputs import overridden, run_stem

    policy = results.read_policy(result)  # a bad file fails before the run is announced
    exp = overridden(analysis_experiment(result), {}, sets)
    return exp, policy, Path("results") / f"{run_stem(result, sets)}-robustness.h5"


def analyze(
    exp: Experiment,
    policy: tuple,
    workers: int,
    on_total: Callable[[int], None],
    on_done: Callable[[Any], None],
    stop: Callable[[], bool],
) -> tuple[dict, int]:
    """The robustness measures (robustness.analyze) as jobs on a pool."""
    from ..robustness import analyze as measure

    return measure(exp, *policy, workers, on_total, on_done, stop)


def analysed(
    exp: Experiment, policy: tuple, table: dict, left: int, result: Path, out: Path
) -> Finished:
    """analyze after its jobs: /robustness written (nothing done: RunInterruptedError, with nothing
    written), its lines, and what a stop left."""
    from . import report
    from .core import write_robustness_file

    if not table["controllers"] and not table["bounds"]:
        nothing = "interrupted before any measure was complete; nothing was written"
        raise RunInterruptedError(nothing)
    write_robustness_file(out, exp, policy[0], table, left, result.name)
    done = Finished([*report.robustness_lines(out), f"-> {out}"], json=out)
    if left:
        done.stopped = f"interrupted with {left} jobs left; the file holds the measures done"
    return done


# --- the sweep and reproduce, on a pool


def on_pool(work: Callable[[Any], Any], where: tuple, kept: str, resume_with: str) -> Any:
    """``work(executor)`` on the executor of ``where`` (workers, scheduler) under the
    interrupt contract (execution.gather). A pipeline the first Ctrl-C cut short
    (StoppedError), or a second Ctrl-C, is RunInterruptedError, saying what is ``kept`` and how to
    resume."""
    from ..execution import StoppedError, executor

    try:
        with executor(*where) as ex:
            return work(ex)
    except StoppedError:
        raise RunInterruptedError(f"interrupted; {kept}; resume with: {resume_with}") from None
    except KeyboardInterrupt:  # a second Ctrl-C: at once
        raise RunInterruptedError(f"stopped at once; {kept}; resume with: {resume_with}") from None


def sweep_target(given: Path, outdir: Path | None) -> tuple[Path, Any, Path, int]:
    """The sweep file (a path, or a bundled sweep's name), its validated spec, its result
    folder (``results/sweeps/<name>`` unless given, checked before any run) and run count."""
    from ..bundled import sweep_file
    from ..files import check_folder
    from ..sweep import load_sweep, runs_of

    path = sweep_file(given)
    spec = load_sweep(path)
    out = outdir or Path("results") / "sweeps" / spec.name
    check_folder(out)
    return path, spec, out, len(runs_of(spec))


def sweep(
    path: Path, out: Path, where: tuple, on_done: Callable[[Any], None], announce: Callable
) -> tuple[list, str]:
    """Every run of a sweep on the executor of ``where``; the outcomes, and the command that
    resumes it."""
    from ..sweep import run_sweep

    resume_with = f"pdwctl sweep {path} -o {out}"
    outcomes = on_pool(
        lambda ex: run_sweep(path, out, ex, on_done, announce),
        where,
        f"the runs finished are kept in {out}/runs",
        resume_with,
    )
    return outcomes, resume_with


def swept(counts: dict[str, int], outcomes: list, out: Path, resume_with: str) -> Finished:
    """The sweep's closing line, and its exit: 7 when a run failed, 128 + the signal when
    runs were interrupted or not started (with the command that resumes)."""
    from ..errors import RunsFailedError

    counts["not started"] = sum(o.status == "not started" for o in outcomes)
    replaced = f" ({counts['replaced']} replaced stale or interrupted results)"
    cut = [f", {counts[k]} {k}" for k in ("interrupted", "not started") if counts[k]]
    line = (
        f"{counts['done']} done{replaced if counts['replaced'] else ''}, {counts['skipped']} "
        f"skipped (already complete), {counts['failed']} failed"
        + "".join(cut)
        + f" -> {out}/summary.csv"
    )
    done = Finished([line])
    if counts["failed"]:
        done.code = RunsFailedError.exit_code
    elif cut:
        done.stopped = f"interrupted; resume with: {resume_with}"
    return done


def reproduction_folder(quick: bool) -> Path:
    """Where reproduce writes unless told: ``results/reproduce[-quick]``, never the
    repository's committed results/reproduction/ (that is written only when asked, with
    ``-o results/reproduction``)."""
    return Path("results") / ("reproduce-quick" if quick else "reproduce")


def reproduce(quick: bool, outdir: Path | None, where: tuple) -> Path:
    """The paper's pipeline into ``outdir`` (``reproduction_folder`` unless given); the
    report it wrote."""
    from .. import files
    from ..reproduce import reproduce as run_all

    out = outdir or reproduction_folder(quick)
    files.check_folder(out)
    resume_with = f"pdwctl reproduce{' --quick' if quick else ''} -o {out}"
    compile_notice()
    return on_pool(
        lambda ex: run_all(out, ex, quick, on_progress=log.info),
        where,
        f"the runs finished are kept in {out}",
        resume_with,
    )


# --- show, export, figures


def write_config(described: dict[str, Any], out: Path) -> str | None:
    """The resolved experiment a result holds, written as YAML to ``out``, or returned for
    stdout (``-``): the text for stdout, None when written."""
    from .. import config, files

    text = described["config_yaml"]
    if not text:
        raise config.ConfigError([f"{described['file']}: holds no experiment (config_yaml)"])
    if str(out) == "-":
        return text
    files.atomic_write(out, text.encode("utf-8"))
    return None


def export(
    result: Path, output: Path, c_header: Path | None, calibration: Path | None
) -> list[str]:
    """A result's controller image (and its tables as C), both checked writable before
    either is written; the lines that say what was written."""
    from .. import config, files
    from ..deploy.export import export_image
    from ..deploy.image import c_header as header_text

    deploy = config.load_calibration(calibration) if calibration is not None else None
    image, ctrl = export_image(result, deploy)
    files.check_writable(output)
    if c_header is not None:
        files.check_writable(c_header, "--c-header")
    files.atomic_write(output, image)
    lines = [f"wrote {output} ({len(image)} bytes, CRC-32 {image[-4:][::-1].hex()})"]
    if c_header is not None:
        files.atomic_write(c_header, header_text(ctrl).encode())
        lines.append(f"wrote {c_header}")
    return lines


def plot(result: Path, outdir: Path | None) -> list[Path]:
    """Every figure a result supports, into ``outdir`` (default: RESULT's stem)."""
    from .. import plots

    return plots.plot_result(result, outdir or result.with_suffix(""))


def animate(result: Path, output: Path | None, fps: int, on_frame: Callable) -> Path:
    """A GIF of the stick figure walking (default: RESULT with .gif)."""
    from .. import plots

    return plots.animate_result(result, output or result.with_suffix(".gif"), fps, on_frame)
