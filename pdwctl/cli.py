"""The ``pdwctl`` command line: parse, load, call, write, exit code; nothing else."""

from __future__ import annotations

import functools
import logging
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn, TypeVar

import typer

from . import interrupt
from .app import inputs
from .bundled import SCHEMA_PATH
from .errors import NoGaitError, PdwctlError, RunsFailedError
from .interrupt import graceful_interrupt

if TYPE_CHECKING:  # imported where used: --help need not build the experiment's models
    from . import config

app = typer.Typer(
    name="pdwctl",
    help="Simulate, teach and deploy quasi-passive dynamic walking robots.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",  # a docstring's line breaks are not kept in the help
)


def _no_flag_metavar() -> None:
    """A flag takes no value, so its help shows none (typer prints ``<bool>`` beside every
    flag, --help included)."""
    from typer import core

    shown = core.TyperOption.display_type_rich

    def display(self: Any, ctx: Any) -> str | None:
        return None if getattr(self, "is_flag", False) else shown(self, ctx)

    core.TyperOption.display_type_rich = display  # type: ignore[method-assign]


_no_flag_metavar()


def _print_version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"pdwctl {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
    quiet: Annotated[
        bool,
        typer.Option(
            "-q",
            "--quiet",
            help="Only warnings and errors; no progress bars (before or after the command).",
        ),
    ] = False,
    verbose: Annotated[
        bool,
        typer.Option(
            "-v",
            "--verbose",
            help="Say more, and show tracebacks of bugs (before or after the command).",
        ),
    ] = False,
) -> None:
    """Simulate, teach and deploy quasi-passive dynamic walking robots."""
    _set_verbosity(-1 if quiet else 1 if verbose else 0)
    _as_json[0] = False  # a command's --json sets it again


log = logging.getLogger("pdwctl")
_verbosity = [0]  # −1 quiet, 0 normal, 1 verbose: set once per invocation by _main


def _set_verbosity(level: int) -> None:
    """pdwctl's messages on stderr, through rich's logging handler on a terminal: INFO by
    default, WARNING with -q, DEBUG with -v."""
    from rich.console import Console
    from rich.logging import RichHandler

    _verbosity[0] = level
    log.handlers.clear()
    handler: logging.Handler
    if sys.stderr.isatty():
        handler = RichHandler(
            console=Console(stderr=True),
            show_time=False,
            show_path=False,
            show_level=level > 0,
            markup=False,
            highlighter=None,
        )
    else:  # a log file or a pipe: plain lines, neither wrapped nor padded
        handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(handler)
    log.setLevel({-1: logging.WARNING, 0: logging.INFO, 1: logging.DEBUG}[level])
    log.propagate = False


F = TypeVar("F", bound=Callable[..., Any])
ExpArg = Annotated[
    Path,
    typer.Argument(
        help="Experiment YAML file, or a bundled experiment's name (paper-flat, ...).",
        show_default=False,
    ),
]
OutOpt = Annotated[Path | None, typer.Option("-o", "--output", help="Result file to write.")]
SeedWorkersOpt = Annotated[int, typer.Option(min=1, help="Processes for --seeds.")]
PoolOpt = Annotated[int, typer.Option(min=1, help="Local processes (without --scheduler).")]
SchedulerOpt = Annotated[
    str | None, typer.Option(help="A Dask scheduler address, e.g. tcp://host:8786.")
]
JsonOpt = Annotated[
    bool,
    typer.Option(
        "--json", help="Print the written result as `pdwctl show --json` does; the text to stderr."
    ),
]
_as_json = [False]  # set by a command's --json: its text report goes to stderr


def _say(text: str) -> None:
    """A line of a command's report: stdout, or stderr when stdout carries --json."""
    typer.echo(text, err=_as_json[0])


def _json_result(out: Path) -> None:
    """With --json, the result just written, described, on stdout."""
    from . import results

    if _as_json[0]:
        typer.echo(_json(results.describe(out)))


SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="FIELD=VALUE",
        help="Override an experiment field for this run, by its dotted path as in sweeps "
        "(--set learn_gait.trials=500; a YAML value); repeatable.",
    ),
]


def reported(fn: F) -> F:
    """Turn pdwctl's errors into their one-line messages on stderr and a non-zero exit."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except PdwctlError as exc:
            for line in str(exc).splitlines():
                typer.echo(line if ":" in line else f"pdwctl: {line}", err=True)
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            typer.echo("pdwctl: interrupted; nothing was written", err=True)
            raise typer.Exit(interrupt.exit_status()) from None
        except SystemError as exc:
            # Ctrl-C inside compiled code surfaces as a SystemError whose context is the
            # KeyboardInterrupt: the same interruption, no traceback
            if isinstance(exc.__context__ or exc.__cause__, KeyboardInterrupt):
                typer.echo("pdwctl: interrupted; nothing was written", err=True)
                raise typer.Exit(interrupt.exit_status()) from None
            _internal(exc)
        except (typer.Exit, typer.Abort, typer.TyperException):  # typer's own exits
            raise
        except BrokenPipeError as exc:
            if not _stdout_closed():  # another pipe (a worker's, say): not the reader's doing
                _internal(exc)
            _closed_pipe()
        except Exception as exc:  # a bug: one line, the traceback with -v
            _internal(exc)

    return wrapper  # type: ignore[return-value]


def _stdout_closed() -> bool:
    """Whether stdout is a pipe whose reader has gone (its write end polls as an error)."""
    import select
    import sys

    try:
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLERR)
        return any(event & select.POLLERR for _, event in poll.poll(0))
    except (OSError, ValueError, AttributeError):  # no such stream, or no poll here
        return False


def _closed_pipe() -> NoReturn:
    """The reader of stdout went away (``| head``): end quietly, as a command that SIGPIPE
    stopped, with nothing more to stdout (whose buffer Python would flush, and fail, at exit).
    Anything written to a file is whole already: no write goes through stdout."""
    import os
    import sys

    from .errors import BROKEN_PIPE

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    raise typer.Exit(BROKEN_PIPE)


def _internal(exc: BaseException) -> NoReturn:
    """A bug in pdwctl: its traceback with -v, else one line saying how to see it."""
    from .errors import INTERNAL

    if _verbosity[0] > 0:
        raise exc
    what = " ".join(str(exc).split()) or "no message"
    typer.echo(
        f"pdwctl: internal error: {type(exc).__name__}: {what}; rerun with -v for the traceback",
        err=True,
    )
    raise typer.Exit(INTERNAL) from None


def _output(
    exp: config.Experiment,
    kind: str,
    given: Path | None,
    seed: int | None = None,
    what: str = "",
) -> Path:
    """The result file to write (``results/<experiment>-<kind>.h5`` unless given), checked
    before any work starts, so a long run never ends unable to write; and the line that says
    what is starting: the experiment, its seed, ``what`` it runs on, where the result goes."""
    from . import files

    out = given if given is not None else Path("results") / f"{exp.name}-{kind}.h5"
    files.check_writable(out)
    if out.is_file():  # said before the work, so a run that would clobber can be stopped
        log.info(f"{out} exists: it is replaced when this run ends")
    elif given is not None and not out.parent.exists():  # results/ is the default's own
        log.info(f"{out.parent} does not exist: it is made when the result is written")
    seeded = "" if seed is None else f", seed {seed}"
    log.info(f"{kind}: experiment {exp.name}{seeded}{', ' + what if what else ''} -> {out}")
    _compile_notice()
    return out


def _compile_notice() -> None:
    """Say so when the physics is about to be compiled (a cold cache: the first run)."""
    from .walker import COMPILE_SECONDS, cache_is_cold

    if cache_is_cold():
        log.info(
            "compiling the physics for this machine (first run only: about "
            f"{COMPILE_SECONDS['simulate']} s, learn-gait about {COMPILE_SECONDS['learn-gait']} s, "
            f"train-fal about {COMPILE_SECONDS['train-fal']} s)"
        )


@contextmanager
def _bar(total: int | None, what: str, time_left: bool = False) -> Iterator[tuple[Any, Any]]:
    """Progress on stderr: a rich bar on a terminal; elsewhere (a log, CI) a line every few
    seconds; nothing with -q."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    if not sys.stderr.isatty():
        lines = _ProgressLines(what, total, quiet=_verbosity[0] < 0)
        yield lines, 0
        lines.finish()
        return
    clock = TimeRemainingColumn() if time_left else TimeElapsedColumn()
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        clock,
        transient=True,
        console=Console(stderr=True),  # rich's default is stdout, which a user may redirect
        disable=_verbosity[0] < 0,
    ) as bar:
        yield bar, bar.add_task(what, total=total)


class _ProgressLines:
    """rich.Progress's update/advance, as a log line at most every ``every`` seconds: what a
    bar would show, for output that is not a terminal."""

    def __init__(self, what: str, total: float | None, quiet: bool, every: float = 5.0) -> None:
        import time

        self.what, self.total, self.done, self.quiet, self.every = what, total, 0.0, quiet, every
        self.clock = time.monotonic
        self.start = self.last = self.clock()
        self.said = ""

    def update(
        self,
        _task: Any,
        completed: float | None = None,
        total: float | None = None,
        description: str | None = None,
    ) -> None:  # (total None leaves it as it was, as rich's does)
        self.done = self.done if completed is None else completed
        self.total = self.total if total is None else total
        self.what = self.what if description is None else description
        self._say()

    def advance(self, _task: Any, by: float = 1.0) -> None:
        self.done += by
        self._say()

    def _say(self, final: bool = False) -> None:
        now = self.clock()
        if self.quiet or (not final and now - self.last < self.every):
            return
        self.last = now
        of = "" if self.total is None else f"/{self.total:g}"
        self.said = f"{self.what}: {self.done:g}{of}"
        log.info(f"{self.said} ({now - self.start:.0f} s)")

    def finish(self) -> None:
        """A long task says where it ended (unless its last line said just that)."""
        of = "" if self.total is None else f"/{self.total:g}"
        if (
            self.clock() - self.start >= self.every
            and self.said != f"{self.what}: {self.done:g}{of}"
        ):
            self._say(final=True)


@contextmanager
def _step_progress(total: int, what: str) -> Iterator[Callable[[int, str], None]]:
    """Steps walked, and the failure if there is one."""
    with _bar(total, what) as (bar, task):

        def on_step(k: int, failure: str) -> None:
            label = f"{what} ({failure})" if failure else what
            bar.update(task, completed=k + 1, description=label)

        yield on_step


@app.command()
@reported
def validate(experiment: ExpArg, set_: SetOpt = None) -> None:
    """Validate an experiment and print it resolved, every default filled in."""
    exp = inputs.overridden(experiment, {}, set_)
    typer.echo(exp.to_yaml(), nl=False)


@app.command()
@reported
def schema(
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Where to write the JSON schema.")
    ] = SCHEMA_PATH,
) -> None:
    """Write the experiment JSON schema (for editors and validation elsewhere)."""
    from . import config, files

    files.check_writable(output)
    files.atomic_write(output, config.json_schema().encode("utf-8"))
    typer.echo(f"wrote {output}")


@app.command()
@reported
def simulate(
    experiment: ExpArg,
    output: OutOpt = None,
    steps: Annotated[
        int | None, typer.Option("--steps", min=1, max=100_000, help="Override steps.")
    ] = None,
    gait: Annotated[
        Path | None,
        typer.Option(help="Replay the /gait of a result file: its actions from its fixed point."),
    ] = None,
    set_: SetOpt = None,
) -> None:
    """Walk the robot and write /trajectory and /events (docs/results.md)."""
    from . import results
    from .app.commands import Simulate
    from .app.report import summary_line

    exp = inputs.simulated_experiment(experiment, gait, steps, set_)
    n = exp.simulation.steps
    out = _output(exp, "simulation", output, exp.terrain.seed)
    message = "stopping after this step; Ctrl-C again to stop at once"
    with graceful_interrupt(message) as stop, _step_progress(n, "walking") as on_step:
        done = Simulate(exp).run(on_step, lambda: stop.requested, overlap=True)
    results.check_space(out, done.value.walk.samples_t.size)
    done.write(out)
    typer.echo(f"{summary_line(done.value.outcome)} -> {out}")
    if done.interrupted:
        _interrupted(f"interrupted after {done.value.walk.steps} of {n} steps; the file holds them")


@app.command("find-gait")
@reported
def find_gait(
    experiment: ExpArg, output: OutOpt = None, set_: SetOpt = None, as_json: JsonOpt = False
) -> None:
    """Solve for the fixed point of the step map near the initial state; write /gait."""
    from .app.commands import FindGait
    from .app.report import gait_lines

    _as_json[0] = as_json
    exp = inputs.overridden(experiment, {}, set_)
    out = _output(exp, "gait", output)
    done = FindGait(exp).run()
    done.write(out)
    for line in [*gait_lines(done.value), f"-> {out}"]:
        _say(line)
    _json_result(out)


@app.command("learn-gait")
@reported
def learn_gait(
    experiment: ExpArg,
    output: OutOpt = None,
    seed: Annotated[int | None, typer.Option(help="Seed (default: the experiment's).")] = None,
    seeds: Annotated[int, typer.Option(min=1, help="Independent seeds from --seed on.")] = 1,
    workers: SeedWorkersOpt = 2,
    resume: Annotated[
        Path | None, typer.Option(help="Continue an interrupted run; written back (without -o).")
    ] = None,
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Stage 1: Q(λ) learns a stable gait on flat floor; writes /gait, /learning, /trajectory."""
    from .app import core as app
    from .learning.gait import learn_gait as learn

    _as_json[0] = as_json
    exp = inputs.overridden(experiment, {"learn_gait.seed": seed}, set_)
    previous, exp = inputs.resumed(resume, exp, seeds, inputs.asked_seed(exp, seed, set_))
    inputs.check_seeds(exp.learn_gait.seed, seeds)
    out = _output(exp, "learn-gait", output or resume, exp.learn_gait.seed)  # resume: in place
    one = partial(learn, exp, resume=previous)
    got = _seeded_runs(  # no trial total: learn-gait stops at its first stable gait
        None, exp.learn_gait.seed, seeds, one, partial(app.learn_many, exp, workers=workers)
    )
    best, many, gaits = _selected(exp, got, seeds, workers)
    app.write_trained(out, exp, best, app.learned_episode(exp, best), many, gaits=gaits, seeds=got)
    _finish_learn_gait(got, best, exp, experiment, out)


def _selected(
    exp: config.Experiment, got: Any, seeds: int, workers: int
) -> tuple[Any, list[Any] | None, dict[str, Any] | None]:
    """The run whose gait becomes /gait and, with several seeds, the runs for /seeds and
    /gaits (learn_gait.select), with one line per distinct gait and its measures. After a
    stop signal no gait is measured: /gait holds the first seed's gait, and /gaits is left
    out."""
    from .app.core import chosen_gait

    runs = got.runs
    if seeds == 1:
        return runs[0], None, None
    if got.interrupted:
        return next((r for r in runs if r.gait is not None), runs[0]), runs, None
    log.info(f"measuring each distinct gait on validation floors ({exp.learn_gait.select})")
    best, gaits = chosen_gait(exp, runs, workers)
    if gaits is None:  # stopped while measuring: every seed is kept, no choice is made
        got.selection_stopped = True
        return best, runs, None
    for i, (group, m) in enumerate(zip(gaits["groups"], gaits["measures"], strict=True)):
        mark = "*" if i == gaits["chosen"] else " "
        _say(
            f"{mark} gait of seeds {', '.join(str(r.seed) for r in group)}: step "
            f"{group[0].gait.step_length:.3f} m, GSN {m['gait_sensitivity_norm']:.1f} s/m, "
            f"step down {100 * m['largest_step_down']:.1f} cm, up "
            f"{100 * m['largest_step_up']:.1f} cm, search with foresight "
            f"{m['validation_walked']:.0f}/{exp.analyze.bound_floors} validation floors"
        )
    return best, runs, gaits


def _finish_learn_gait(
    got: Any, best: Any, exp: config.Experiment, experiment: Path, out: Path
) -> None:
    """After the file is written: the report, how to resume an interrupted run (exit 130), or
    exit 3 if no gait was found."""
    from .app.core import seed_rows
    from .app.report import trials_lines

    _say("\n".join(trials_lines(got.runs, seed_rows, best)))
    _json_result(out)
    if got.many and got.interrupted:
        _seeds_interrupted("learn-gait", got, experiment, out, "--seed")
    if best.interrupted:
        resume_with = f"pdwctl learn-gait {experiment} --resume {out}"
        _interrupted(f"interrupted after {best.trials} trials; resume with: {resume_with}")
    _say(f"-> {out}")
    if best.gait is None:
        raise NoGaitError(
            f"no gait: the greedy policy did not settle onto a stable gait within "
            f"{exp.learn_gait.trials} trials (learn_gait.trials); the file holds what was "
            f"learned, raise learn_gait.trials and continue with --resume {out}"
        )


def _seeds_interrupted(command: str, got: Any, experiment: Path, out: Path, option: str) -> None:
    """A multi-seed run that a stop signal cut short: what the file keeps, and the command
    that runs the seeds it lacks (each seed is independent: the same numbers as unbroken)."""
    say = got.account()
    left = got.unfinished()
    rest = ""
    if left:
        first, last = left[0], left[-1]
        rest = (
            f"; the seeds not finished run with: pdwctl {command} {experiment} {option} {first} "
            f"--seeds {last - first + 1} -o OTHER.h5"
        )
    _interrupted(f"interrupted: {say}; {out} holds the seeds that ran, marked interrupted{rest}")


def _interrupted(message: str) -> None:
    """Say what an interrupted command kept, and exit 128 + the signal (130 for Ctrl-C)."""
    typer.echo(message, err=True)
    raise typer.Exit(interrupt.exit_status())


def _seeded_runs(
    trials: int | None,
    first: int,
    seeds: int,
    one: Callable[[int, Any], Any],
    many: Callable[[list[int], Any], list[Any]],
) -> list[Any]:
    """One seed with a trial bar (``one(seed, on_trial)``), or several on a pool with a seed
    bar (``many(seeds, on_done)``): learn-gait's and train-fal's way to run. The seeds that
    ran (run.SeedRuns); ``_interrupted`` when a stop signal came before any seed ran."""
    from .app.core import SeedRuns

    if seeds == 1:
        with _trial_progress(trials) as on_trial:
            return SeedRuns([one(first, on_trial)], [])
    with _seed_progress(seeds) as on_done:
        got = many(list(range(first, first + seeds)), on_done=on_done)
    if not got.runs:
        _interrupted("interrupted before any seed ran; nothing was written")
    return got


@contextmanager
def _trial_progress(total: int | None) -> Iterator[Callable[[int, float, int, bool], None]]:
    """Trials, the best walk so far and the time left (no total: a run that stops when it
    has learned, whose cap is no promise)."""
    best = [0]
    with _bar(total, "trials", time_left=total is not None) as (bar, task):

        def on_trial(n: int, ret: float, steps: int, found: bool) -> None:
            best[0] = max(best[0], steps)
            bar.update(task, completed=n, description=f"trials (best walk {best[0]} steps)")

        yield on_trial


@contextmanager
def _seed_progress(total: int) -> Iterator[Callable[[Any], None]]:
    """Seeds finished."""
    with _bar(total, "seeds") as (bar, task):
        yield lambda _res: bar.advance(task)


@app.command("train-fal")
@reported
def train_fal(
    experiment: ExpArg,
    gait: Annotated[Path, typer.Option(help="The target gait: a learn-gait or find-gait file.")],
    output: OutOpt = None,
    seed: Annotated[int | None, typer.Option(help="Seed (default: the experiment's).")] = None,
    seeds: Annotated[int, typer.Option(min=1, help="Independent seeds from --seed on.")] = 1,
    workers: SeedWorkersOpt = 2,
    set_: SetOpt = None,
) -> None:
    """Stage 2: fuzzy advantage learning corrects the target gait on uneven floor; writes /fal."""
    from .app import core as app
    from .app.commands import Inputs, TrainFal
    from .app.report import training_floors
    from .learning import train_fal as tf

    exp = inputs.overridden(experiment, {"fal.seed": seed}, set_)
    inputs.check_seeds(exp.fal.seed, seeds, floors=True)
    target = TrainFal(exp, Inputs(gait=gait)).target  # a bad file fails before the run
    out = _output(exp, "fal", output, exp.fal.seed, training_floors(exp))
    many = partial(app.fal_many, exp, target, workers=workers)
    got = _seeded_runs(
        exp.fal.trials, exp.fal.seed, seeds, partial(tf.train_fal, exp, target), many
    )
    app.write_fal_seeds(out, exp, target, got)
    _finish_fal(exp, target, got, out, experiment, gait)


def _finish_fal(
    exp: config.Experiment, target: Any, got: Any, out: Path, experiment: Path, gait: Path
) -> None:
    """After the file is written: the report, a warning if the policy breaks the gait on flat
    floor, and exit 130 for an interrupted run."""
    from .learning.train_fal import flat_floor_check

    runs = got.runs
    _echo_fal(exp, runs, out)
    flat = flat_floor_check(exp, target, runs[0].w, runs[0].policy)
    _warn_if_it_breaks_the_gait(flat, exp)
    if got.many and got.interrupted:
        _seeds_interrupted(f"train-fal --gait {gait}", got, experiment, out, "--seed")
    if runs[0].interrupted:
        _interrupted(f"interrupted after {runs[0].trials} trials; the file holds that policy")


def _echo_fal(exp: config.Experiment, runs: list[Any], out: Path) -> None:
    """train-fal's report: every further seed in a line, then the first seed's outcome."""
    from .app.report import fal_lines

    for line in [*fal_lines(exp, runs), f"-> {out}"]:
        typer.echo(line)


def _warn_if_it_breaks_the_gait(flat: Any, exp: config.Experiment) -> None:
    """The trained policy on flat floor, where the target gait alone walks for ever."""
    if flat.steps < exp.fal.steps_per_trial:
        log.warning(
            f"warning: the trained policy falls on flat floor at step {flat.steps + 1} "
            f"({flat.failure}), where the target gait alone walks; its rules learned offsets "
            "that break the gait (train on easier floors or for more trials; see the README)"
        )


@app.command()
@reported
def evaluate(
    experiment: ExpArg,
    policy: Annotated[Path, typer.Option(help="A train-fal file (or a gait file: no FAL).")],
    output: OutOpt = None,
    terrains: Annotated[int | None, typer.Option(min=1, help="Floors per range.")] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of the held-out floors.")] = None,
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Open loop, FAL and a feedback baseline on the same held-out floors, over floor ranges."""
    from .app.commands import Evaluate, Inputs

    _as_json[0] = as_json
    exp = inputs.overridden(
        experiment, {"evaluate.terrains": terrains, "evaluate.seed": seed}, set_
    )
    command = Evaluate(exp, Inputs(policy=policy))  # a bad file fails before the announcement
    out = _output(exp, "evaluation", output, exp.evaluate.seed)
    _finish_evaluation(_evaluated(command), out)


def _finish_evaluation(done: Any, out: Path) -> None:
    """Write what was evaluated (nothing at all: exit 130 with nothing written), report it,
    and exit 130 if a stop left evaluations undone."""
    e = done.value
    if not e.table:
        _interrupted("interrupted before any evaluation finished; nothing was written")
    done.write(out)
    _echo_evaluation(e.table, e.about, out)
    if e.left:
        n = sum(len(c) for c in e.table.values())
        _interrupted(f"interrupted after {n} evaluations, {e.left} left; the file holds them")


def _evaluated(command: Any) -> Any:
    """An Evaluate command run with a bar, Ctrl-C stopping it after the (range, controller)
    in hand."""
    message = "stopping after this floor range's controller; Ctrl-C again to stop at once"
    with graceful_interrupt(message) as stop, _bar(1, "evaluating") as (bar, task):
        return command.run(
            lambda n: bar.update(task, total=n),
            lambda *_: bar.advance(task),
            lambda: stop.requested,
        )


def _echo_evaluation(table: dict, attrs: dict[str, Any], out: Path) -> None:
    """evaluate's table: a line per floor range and controller, and where it went."""
    from .app.report import evaluation_lines

    for line in [*evaluation_lines(table, attrs), f"-> {out}"]:
        _say(line)
    _json_result(out)


@app.command()
@reported
def analyze(
    result: Annotated[
        Path,
        typer.Argument(
            help="A learn-gait, find-gait or train-fal file: the gait (and policy) to measure.",
            show_default=False,
        ),
    ],
    output: OutOpt = None,
    workers: PoolOpt = 2,
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Robustness as the field measures it: gait sensitivity norm, largest single steps,
    mean first-passage times, and the search and trial bounds; writes /robustness."""
    from .app.core import analysis_experiment, read_policy, write_robustness_file

    _as_json[0] = as_json
    target, fal = read_policy(result)  # a bad file fails before the run is announced
    exp = inputs.overridden(analysis_experiment(result), {}, set_)
    out = output if output is not None else Path("results") / f"{result.stem}-robustness.h5"
    out = _output(exp, "robustness", out, exp.analyze.seed)
    table, left = _analysed(exp, (target, fal), workers)
    if not table["controllers"] and not table["bounds"]:
        _interrupted("interrupted before any measure was complete; nothing was written")
    write_robustness_file(out, exp, target, table, left, result.name)
    _echo_robustness(out)
    if left:
        _interrupted(f"interrupted with {left} jobs left; the file holds the measures done")


def _analysed(exp: config.Experiment, policy: tuple, workers: int) -> tuple[dict, int]:
    """robustness.analyze with a bar; Ctrl-C stops it after the jobs in hand."""
    from .robustness import analyze as measure

    message = "stopping after the jobs in hand; Ctrl-C again to stop at once"
    with graceful_interrupt(message) as stop, _bar(1, "analysing") as (bar, task):
        return measure(
            exp,
            *policy,
            workers,
            lambda n: bar.update(task, total=n),
            lambda _: bar.advance(task),
            lambda: stop.requested,
        )


def _echo_robustness(out: Path) -> None:
    """analyze's report: a line per controller, one per first-passage range, the bounds."""
    from .app.report import robustness_lines

    for line in [*robustness_lines(out), f"-> {out}"]:
        _say(line)
    _json_result(out)


@app.command()
@reported
def export(
    result: Annotated[Path, typer.Argument(help="A train-fal policy file or a gait file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Image (.pdwc) to write.")],
    c_header: Annotated[Path | None, typer.Option(help="Also write the tables as C.")] = None,
    calibration: Annotated[
        Path | None, typer.Option(help="A YAML deploy section (default: the file's own).")
    ] = None,
) -> None:
    """The controller image of docs/protocol.md (Q10 tables, records, CRCs)."""
    from . import config
    from .deploy.export import export_image
    from .deploy.image import c_header as header_text

    deploy = config.load_calibration(calibration) if calibration is not None else None
    image, ctrl = export_image(result, deploy)
    _checked_outputs(output, c_header)
    _atomic_write(output, image)
    typer.echo(f"wrote {output} ({len(image)} bytes, CRC-32 {image[-4:][::-1].hex()})")
    if c_header is not None:
        _atomic_write(c_header, header_text(ctrl).encode())
        typer.echo(f"wrote {c_header}")


def _checked_outputs(image: Path, header: Path | None) -> None:
    """export's image and C header: both can be written, before either is."""
    from . import files

    files.check_writable(image)
    if header is not None:
        files.check_writable(header, "--c-header")


def _atomic_write(path: Path, data: bytes) -> None:
    from . import files

    files.atomic_write(path, data)


PortOpt = Annotated[str, typer.Option("--port", help="Device path or pyserial URL.")]


BaudOpt = Annotated[int, typer.Option(help="Baud rate.")]
DryRunOpt = Annotated[
    bool, typer.Option("--dry-run", help="Open no port; print what would be sent.")
]
NoCommitOpt = Annotated[
    bool, typer.Option("--no-commit", help="Upload and verify, but do not commit.")
]
RetriesOpt = Annotated[int, typer.Option(min=0, help="Resends per request.")]
TimeoutOpt = Annotated[float, typer.Option(min=0.01, help="Reply timeout, s.")]
TraceOpt = Annotated[bool, typer.Option("--trace", help="Hex dump of every frame.")]


def _upload(
    source: Annotated[
        Path, typer.Argument(help="A controller image (.pdwc), or a result to export first.")
    ],
    port: PortOpt,
    baud: BaudOpt = 115200,
    dry_run: DryRunOpt = False,
    no_commit: NoCommitOpt = False,
    retries: RetriesOpt = 5,
    timeout: TimeoutOpt = 1.0,
    trace: TraceOpt = False,
) -> None:
    """flash and deploy: one command under two names, an image sent as it is and a train-fal
    policy or gait file exported first."""
    from .app.deploy import image_or_export

    data = image_or_export(source)
    _flash_bytes(data, port, baud, dry_run, no_commit, retries, timeout, trace)


flash = app.command(
    "flash",
    help="Flash an image over the serial line: HELLO, BEGIN, DATA, END, READ-back, COMMIT.",
)(reported(_upload))
deploy = app.command("deploy", help="Export a result's controller and flash it.")(reported(_upload))


def _flash_bytes(
    image: bytes,
    port: str,
    baud: int,
    dry_run: bool,
    no_commit: bool,
    retries: int,
    timeout: float,
    trace: bool,
) -> None:
    from .app import deploy

    if dry_run:
        for line in deploy.dry_run_lines(image, port, baud, no_commit, trace):
            typer.echo(line)
        return
    say = (lambda line: typer.echo(line, err=True)) if trace else None
    host = deploy.connect(port, baud, timeout, retries, say)
    with _bar(len(image), "flashing") as (bar, task):
        res = host.flash(
            image,
            commit=not no_commit,
            progress=lambda done, total: bar.update(task, completed=done),
        )
    typer.echo(deploy.flashed_line(res))


@app.command()
@reported
def emulate(
    link: Annotated[Path, typer.Option(help="Where to symlink the pty's slave (use as --port).")],
    flash_file: Annotated[
        Path | None, typer.Option("--flash", help="Keep the flash in this file (power cycles).")
    ] = None,
    drop: Annotated[
        list[int] | None, typer.Option(min=1, help="Drop the reply to request K (from 1).")
    ] = None,
    corrupt: Annotated[
        list[int] | None, typer.Option(min=1, help="Corrupt the reply to request K (from 1).")
    ] = None,
    delay: Annotated[float, typer.Option(min=0.0, max=60.0, help="Delay every reply, s.")] = 0.0,
    cut_after: Annotated[
        int | None, typer.Option(min=0, help="Cut the line after N bytes.")
    ] = None,
    silent: Annotated[bool, typer.Option(help="Never answer.")] = False,
    duration: Annotated[float | None, typer.Option(min=0.001, help="Stop after S seconds.")] = None,
    experiment: Annotated[
        Path | None, typer.Option(help="The robot TELEMETRY walks (default: paper-flat).")
    ] = None,
    speed: Annotated[
        float,
        typer.Option(
            min=0.01, max=1000.0, help="TELEMETRY's device time per wall-clock second (≤ 1000)."
        ),
    ] = 1.0,
    firmware: Annotated[
        bool,
        typer.Option(
            "--firmware",
            help="Run the C firmware (pdwctl/deploy/firmware, built once with the system C "
            "compiler) as the device, behind the same faults, instead of the Python device.",
        ),
    ] = False,
) -> None:
    """The device side of docs/protocol.md on a pseudo-terminal, with fault injection."""
    from .app.deploy import emulate as serve

    faults = (set(drop or ()), set(corrupt or ()), delay, cut_after, silent)
    say = partial(typer.echo, err=True)
    serve(link, faults, flash_file, duration, experiment, speed, firmware, say)


@app.command()
@reported
def monitor(
    port: PortOpt,
    duration: Annotated[
        float,
        typer.Option(min=0.001, help="Seconds of telemetry to record, by the device's clock."),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="HDF5 file to write.")],
    period: Annotated[int, typer.Option(min=1, max=65535, help="Frame period, ms.")] = 10,
    experiment: Annotated[
        Path | None,
        typer.Option(
            help="The robot, for `plot`'s simulation beside the record (default: paper-flat)."
        ),
    ] = None,
    baud: BaudOpt = 115200,
    timeout: TimeoutOpt = 1.0,
    retries: RetriesOpt = 5,
    wait: Annotated[
        float,
        typer.Option(
            min=0.01, help="Longest silence between frames, s (before the first, at least 30)."
        ),
    ] = 5.0,
) -> None:
    """Record the device's TELEMETRY stream, and the image it runs, into HDF5 (kind
    telemetry). Exit 15 if the device sends no frame."""
    from . import config, files
    from .app.core import write_telemetry_file
    from .app.deploy import connect

    exp = config.load_experiment(experiment or config.bundled_experiment("paper-flat"))
    files.check_writable(output)
    host = connect(port, baud, timeout, retries)
    image = host.active_image()
    records, problems = _recorded(host, period, duration, wait)
    write_telemetry_file(output, exp, records, image)
    _echo_monitor(records, problems, period, duration, wait, output)


def _recorded(host: Any, period: int, duration: float, wait: float) -> tuple[list, list]:
    """The parsed frames of a recording, with a bar by the device's clock, and its problems."""
    from .deploy.host import monitor as record
    from .deploy.telemetry import parse

    with _bar(max(1, round(duration * 10)), "recording (0 frames)") as (bar, task):

        def on_frames(count: int, seconds: float) -> None:
            bar.update(
                task, completed=round(seconds * 10), description=f"recording ({count} frames)"
            )

        payloads, problems = record(host, period, duration, on_frames, wait)
    return [parse(p) for p in payloads], problems


def _echo_monitor(
    records: list, problems: list, period: int, duration: float, wait: float, output: Path
) -> None:
    """monitor's report: what went wrong, a stream that stopped early, what was written."""
    span = (records[-1]["time_ms"] - records[0]["time_ms"] + period) / 1000
    for problem in problems:
        log.warning(f"warning: {problem}; the {len(records)} frames received are kept")
    if span < duration - 1e-9:
        log.warning(
            f"warning: the stream stopped after {span:g} s of the {duration:g} s asked for "
            f"(no frame for {wait:g} s)"
        )
    typer.echo(f"{len(records)} telemetry frames, {span:g} s -> {output}")
    if any(p.startswith("interrupted") for p in problems):  # the record is kept, but cut short
        raise typer.Exit(interrupt.exit_status())


@app.command()
@reported
def sweep(
    sweep_file: Annotated[
        Path, typer.Argument(help="A sweep YAML file, or a bundled sweep's name.")
    ],
    outdir: Annotated[Path | None, typer.Option("-o", "--outdir", help="Result folder.")] = None,
    workers: PoolOpt = 2,
    scheduler: SchedulerOpt = None,
) -> None:
    """Run every combination of a sweep's axes; skip runs already complete (resume)."""
    from .sweep import run_sweep, runs_of

    sweep_file, spec, out = _sweep_target(sweep_file, outdir)
    resume_with = f"pdwctl sweep {sweep_file} -o {out}"
    with _sweep_progress(len(runs_of(spec)), f"sweep {spec.name}") as (on_done, counts):
        outcomes = _on_pool(
            lambda ex: run_sweep(sweep_file, out, ex, on_done, counts["announce"]),
            (workers, scheduler),
            f"the runs finished are kept in {out}/runs",
            resume_with,
        )
    _echo_sweep(counts, outcomes, out, resume_with)


def _sweep_target(given: Path, outdir: Path | None) -> tuple[Path, Any, Path]:
    """The sweep file (a path, or a bundled sweep's name), its validated spec, and its
    result folder (``results/sweeps/<name>`` unless given), checked before any run."""
    from .bundled import sweep_file
    from .files import check_folder
    from .sweep import load_sweep

    path = sweep_file(given)
    spec = load_sweep(path)
    out = outdir or Path("results") / "sweeps" / spec.name
    check_folder(out)
    return path, spec, out


def _on_pool(work: Callable[[Any], Any], where: tuple, kept: str, resume_with: str) -> Any:
    """``work(executor)`` on the executor of ``where`` (workers, scheduler) under the
    interrupt contract (execution.gather). A pipeline the first Ctrl-C cut short
    (StoppedError), or a second Ctrl-C, says what is ``kept`` and how to resume, and exits
    128 + the signal."""
    from .execution import StoppedError, executor

    try:
        with executor(*where) as ex:
            return work(ex)
    except StoppedError:
        _interrupted(f"interrupted; {kept}; resume with: {resume_with}")
    except KeyboardInterrupt:  # a second Ctrl-C: at once
        _interrupted(f"stopped at once; {kept}; resume with: {resume_with}")


@contextmanager
def _sweep_progress(total: int, name: str) -> Iterator[tuple[Callable[[Any], None], dict]]:
    """A bar over the runs, a line for each run that failed or was interrupted, and the
    counts of every outcome; ``counts["announce"]`` says the run count once the runs have
    validated, before the first starts."""
    counts: dict[str, Any] = {"done": 0, "skipped": 0, "failed": 0, "interrupted": 0}
    counts["replaced"] = 0
    counts["announce"] = lambda n: log.info(f"{name}: {n} runs")
    with _bar(total, "runs") as (bar, task):

        def on_done(o: Any) -> None:
            counts[o.status] += 1
            counts["replaced"] += o.error.startswith("replaced")
            bar.advance(task)
            if o.status == "failed":
                typer.echo(f"run {o.run.slug} failed: {o.error}", err=True)
            if o.status == "interrupted":
                typer.echo(f"run {o.run.slug} was interrupted: a re-run redoes it", err=True)

        yield on_done, counts


def _echo_sweep(counts: dict[str, int], outcomes: list, out: Path, resume_with: str) -> None:
    """The sweep's closing line, and its exit code: 7 when a run failed, 130 interrupted
    (with the command that resumes)."""
    counts["not started"] = sum(o.status == "not started" for o in outcomes)
    replaced = f" ({counts['replaced']} replaced stale or interrupted results)"
    cut = [f", {counts[k]} {k}" for k in ("interrupted", "not started") if counts[k]]
    typer.echo(
        f"{counts['done']} done{replaced if counts['replaced'] else ''}, {counts['skipped']} "
        f"skipped (already complete), {counts['failed']} failed"
        + "".join(cut)
        + f" -> {out}/summary.csv"
    )
    if counts["failed"]:
        raise typer.Exit(RunsFailedError.exit_code)
    if cut:
        _interrupted(f"interrupted; resume with: {resume_with}")


@app.command()
@reported
def reproduce(
    quick: Annotated[bool, typer.Option("--quick", help="A reduced run of a few minutes.")] = False,
    outdir: Annotated[Path | None, typer.Option("-o", "--outdir", help="Where to put it.")] = None,
    workers: PoolOpt = 2,
    scheduler: SchedulerOpt = None,
) -> None:
    """The paper's pipeline (learn-gait, train-fal, evaluate) and REPORT.md beside its claims."""
    from . import files
    from .reproduce import reproduce as run_all

    out = outdir or Path("results") / ("reproduction-quick" if quick else "reproduction")
    files.check_folder(out)
    resume_with = f"pdwctl reproduce{' --quick' if quick else ''} -o {out}"
    _compile_notice()
    report = _on_pool(
        lambda ex: run_all(out, ex, quick, on_progress=log.info),
        (workers, scheduler),
        f"the runs finished are kept in {out}",
        resume_with,
    )
    typer.echo(f"wrote {report}")


@app.command()
@reported
def show(
    result: Annotated[Path, typer.Argument(help="A pdwctl result file.")],
    config_out: Annotated[
        Path | None,
        typer.Option(
            "--config", help="Write the resolved experiment to this YAML file (- for stdout)."
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="The same, as JSON.")] = False,
) -> None:
    """What a result is: its kind, provenance (version, commit, seed, created), every group's
    headline attributes and datasets, and the experiment it ran (docs/results.md)."""
    from . import results

    described = results.describe(result)
    if config_out is not None:
        _write_config(described, config_out)
    elif as_json:
        typer.echo(_json(described))
    else:
        _echo_description(described)


def _write_config(described: dict[str, Any], out: Path) -> None:
    """The resolved experiment a result holds, as YAML: the run can be repeated from it."""
    from . import config

    text = described["config_yaml"]
    if not text:
        raise config.ConfigError([f"{described['file']}: holds no experiment (config_yaml)"])
    if str(out) == "-":
        typer.echo(text, nl=False)
        return
    _atomic_write(out, text.encode("utf-8"))
    typer.echo(f"wrote {out}: repeat the run with `{_repeat_with(described, out)}`", err=True)


def _repeat_with(described: dict[str, Any], experiment: Path) -> str:
    """The command that repeats a result's run from its experiment written to
    ``experiment``: the command the file records, with the input files it named."""
    argv = str(described["provenance"].get("command", "")).split()
    names = typer.main.get_command(app).commands  # type: ignore[attr-defined]
    at = next((i for i, a in enumerate(argv) if a in names), None)
    if at is None:  # a file from elsewhere, or made by a sweep
        return f"pdwctl COMMAND {experiment}"
    inputs = [
        f"{a} {argv[i + 1]}"
        for i, a in enumerate(argv[:-1])
        if i > at and a in ("--gait", "--policy", "--seed")
    ]
    return " ".join(["pdwctl", argv[at], str(experiment), *inputs])


def _json(value: Any) -> str:
    """JSON for scripts: non-finite numbers become null (strict JSON has no NaN)."""
    import json
    import math

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(value), indent=2, ensure_ascii=False)


def _echo_description(d: dict[str, Any]) -> None:
    """show's text: provenance, then each group's attributes and datasets."""
    prov = d["provenance"]
    typer.echo(f"{d['file']}: {prov.get('kind', '?')} result")
    typer.echo(
        f"  pdwctl {prov.get('pdwctl_version', '?')}, commit {prov.get('source_commit', '-')}, "
        f"seed {prov.get('seed', '?')}, created {prov.get('created', '?')}"
    )
    typer.echo(f"  command: {prov.get('command', '?')}")
    for name, group in sorted(d["groups"].items()):
        if not name:
            continue
        typer.echo(f"/{name}")
        for key, value in group["attributes"].items():
            typer.echo(
                f"  {key} = {value:.6g}" if isinstance(value, float) else f"  {key} = {value}"
            )
        for key, ds in group["datasets"].items():
            units = f" [{ds['units']}]" if "units" in ds else ""
            typer.echo(f"  {key} {tuple(ds['shape'])} {ds['dtype']}{units}")
    lines = d["config_yaml"].count("\n")
    typer.echo(f"experiment: {lines} lines of YAML (--config FILE writes it)")


@app.command()
def ports() -> None:
    """List serial ports."""
    from serial.tools import list_ports

    found = list(list_ports.comports())
    for p in found:
        typer.echo(f"{p.device}\t{p.description}")
    if not found:
        typer.echo("no serial ports found", err=True)


@app.command()
@reported
def plot(
    result: Annotated[Path, typer.Argument(help="A pdwctl result file.")],
    outdir: Annotated[
        Path | None, typer.Option("-o", "--outdir", help="Figure folder [default: RESULT's stem].")
    ] = None,
) -> None:
    """Every figure a result supports: Figs. 6–8, learning curves (Fig. 11), success by floor
    range, telemetry."""
    from . import plots

    for path in plots.plot_result(result, outdir or result.with_suffix("")):
        typer.echo(f"wrote {path}")


@app.command()
@reported
def animate(
    result: Annotated[Path, typer.Argument(help="A result file with /trajectory.")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="GIF to write.")] = None,
    fps: Annotated[int, typer.Option(min=1, max=100, help="Frames per second.")] = 25,
) -> None:
    """A GIF of the stick figure walking over its terrain."""
    from . import plots

    with _bar(1, "drawing frames") as (bar, task):
        frame = lambda i, n: bar.update(task, completed=i + 1, total=n)  # noqa: E731
        out = plots.animate_result(result, output or result.with_suffix(".gif"), fps, frame)
    typer.echo(f"wrote {out}")


GLOBAL_FLAGS = ("-v", "--verbose", "-q", "--quiet")  # _main's flags: taken anywhere


def _globals_first(args: list[str]) -> list[str]:
    """``args`` with the global flags that follow the command moved before it, so that
    ``pdwctl find-gait paper-flat -q`` is ``pdwctl -q find-gait paper-flat``. A token that
    is an option's value (``-o -q``: a file named ``-q``) or follows ``--`` stays."""
    group = typer.main.get_command(app)
    at = next((i for i, a in enumerate(args) if not a.startswith("-")), None)
    command = group.commands.get(args[at]) if at is not None else None  # type: ignore[attr-defined]
    if command is None:
        return args
    takes_value = {
        name
        for param in command.params
        if param.param_type_name == "option" and not param.is_flag and not param.count
        for name in param.opts + param.secondary_opts
    }
    moved, kept, i = [], args[: at + 1], at + 1
    while i < len(args):
        a = args[i]
        if a == "--":
            kept.extend(args[i:])
            break
        if a in GLOBAL_FLAGS:
            moved.append(a)
        else:
            kept.append(a)
            if a in takes_value and i + 1 < len(args):  # its value, whatever it looks like
                kept.append(args[i + 1])
                i += 1
        i += 1
    return moved + kept


def main() -> None:
    interrupt.terminate_as_interrupt()
    app(args=_globals_first(sys.argv[1:]))


if __name__ == "__main__":
    main()
