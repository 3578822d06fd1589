"""The ``pdwctl`` command line: the commands' declarations, what they show, and how an error
becomes a message and an exit code. The work is the application layer's (``pdwctl.app``);
the display is ``terminal``'s."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, NoReturn, TypeVar

import typer

from . import interrupt, terminal
from .app import flows, inputs
from .bundled import SCHEMA_PATH
from .errors import PdwctlError, RunInterruptedError
from .interrupt import graceful_interrupt
from .terminal import log, say

app = typer.Typer(
    name="pdwctl",
    help="Simulate, teach and deploy quasi-passive dynamic walking robots.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",  # a docstring's line breaks are not kept in the help
)


terminal.no_flag_metavar()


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
    terminal.set_verbosity(-1 if quiet else 1 if verbose else 0)
    terminal.as_json[0] = False  # a command's --json sets it again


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


def _json_result(out: Path | None) -> None:
    """With --json, the result just written, described, on stdout."""
    if terminal.as_json[0] and out is not None:
        typer.echo(terminal.json_text(flows.described(out)))


SeedOpt = Annotated[int | None, typer.Option(help="Seed (default: the experiment's).")]
SeedsOpt = Annotated[int, typer.Option(min=1, help="Independent seeds from --seed on.")]
ResumeOpt = Annotated[
    Path | None, typer.Option(help="Continue an interrupted run; written back (without -o).")
]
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
        except RunInterruptedError as exc:  # what a stop signal kept, said as it is
            typer.echo(str(exc), err=True)
            raise typer.Exit(interrupt.exit_status()) from None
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
            if (
                not terminal.stdout_closed()
            ):  # another pipe (a worker's, say): not the reader's doing
                _internal(exc)
            terminal.closed_pipe()
        except Exception as exc:  # a bug: one line, the traceback with -v
            _internal(exc)

    return wrapper  # type: ignore[return-value]


def _internal(exc: BaseException) -> NoReturn:
    """A bug in pdwctl: its traceback with -v, else one line saying how to see it."""
    from .errors import INTERNAL

    if terminal.verbosity[0] > 0:
        raise exc
    what = " ".join(str(exc).split()) or "no message"
    typer.echo(
        f"pdwctl: internal error: {type(exc).__name__}: {what}; rerun with -v for the traceback",
        err=True,
    )
    raise typer.Exit(INTERNAL) from None


def _finish(done: flows.Finished) -> None:
    """A command's end: its report, its warnings, --json's description, then what a stop
    signal left (exit 128 + the signal), the error to raise or its exit code."""
    for line in done.lines:
        say(line)
    for warning in done.warnings:
        log.warning(warning)
    _json_result(done.json)
    if done.stopped:
        raise RunInterruptedError(done.stopped)
    if done.error is not None:
        raise done.error
    if done.code:
        raise typer.Exit(done.code)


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
    flows.write_schema(output)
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
    from .app.commands import Simulate

    exp = inputs.simulated_experiment(experiment, gait, steps, set_)
    stem = inputs.run_stem(experiment, set_, gait=gait.stem if gait else None)
    out = flows.output(exp, "simulation", output, exp.terrain.seed, stem=stem)
    n, message = exp.simulation.steps, "stopping after this step; Ctrl-C again to stop at once"
    with graceful_interrupt(message) as stop, terminal.step_progress(n, "walking") as on_step:
        done = Simulate(exp).run(on_step, lambda: stop.requested, overlap=True)
    _finish(flows.simulated(done, out, n))


@app.command("find-gait")
@reported
def find_gait(
    experiment: ExpArg, output: OutOpt = None, set_: SetOpt = None, as_json: JsonOpt = False
) -> None:
    """Solve for the fixed point of the step map near the initial state; write /gait."""
    from .app.commands import FindGait
    from .app.report import gait_lines

    terminal.as_json[0] = as_json
    exp = inputs.overridden(experiment, {}, set_)
    out = flows.output(exp, "gait", output, stem=inputs.run_stem(experiment, set_))
    done = FindGait(exp).run()
    done.write(out)
    _finish(flows.Finished([*gait_lines(done.value), f"-> {out}"], json=out))


@app.command("learn-gait")
@reported
def learn_gait(
    experiment: ExpArg,
    output: OutOpt = None,
    seed: SeedOpt = None,
    seeds: SeedsOpt = 1,
    workers: SeedWorkersOpt = 2,
    resume: ResumeOpt = None,
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Stage 1: Q(λ) learns a stable gait on flat floor; writes /gait, /learning, /trajectory."""
    terminal.as_json[0] = as_json
    exp = inputs.overridden(experiment, {"learn_gait.seed": seed}, set_)
    previous, exp, seeds = inputs.resumed(resume, exp, seeds, inputs.asked_seed(exp, seed, set_))
    inputs.check_seeds(exp.learn_gait.seed, seeds)
    stem = inputs.run_stem(experiment, set_, seed=seed)
    out = flows.output(exp, "learn-gait", output or resume, exp.learn_gait.seed, stem=stem)
    with terminal.seed_runs(seeds, None) as hooks:  # no trial total: it stops at its first gait
        got = flows.learn_gait_runs(exp, seeds, workers, previous, *hooks)
    _finish(flows.learned_gait(exp, got, workers, experiment, out, set_))


# Deliberately learn-gait's options (a command declares each of its own; duplicates lists
# the pair), with --gait and without --json.
@app.command("train-fal")
@reported
def train_fal(
    experiment: ExpArg,
    gait: Annotated[Path, typer.Option(help="The target gait: a learn-gait or find-gait file.")],
    output: OutOpt = None,
    seed: SeedOpt = None,
    seeds: SeedsOpt = 1,
    workers: SeedWorkersOpt = 2,
    resume: ResumeOpt = None,
    set_: SetOpt = None,
) -> None:
    """Stage 2: fuzzy advantage learning corrects the target gait on uneven floor; writes /fal."""
    from .app.commands import Inputs, TrainFal
    from .app.report import training_floors

    exp = inputs.overridden(experiment, {"fal.seed": seed}, set_)
    target = TrainFal(exp, Inputs(gait=gait)).target  # a bad file fails before the run
    previous, exp, seeds = inputs.resumed_fal(resume, exp, seeds, target, seed)
    inputs.check_seeds(exp.fal.seed, seeds, floors=True)
    stem = inputs.run_stem(experiment, set_, seed=seed)
    out = flows.output(exp, "fal", output or resume, exp.fal.seed, training_floors(exp), stem)
    with terminal.seed_runs(seeds, exp.fal.trials) as hooks:
        got = flows.fal_runs(exp, target, seeds, workers, *hooks, previous)
    _finish(flows.trained_fal(exp, target, got, out, experiment, gait, set_))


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

    terminal.as_json[0] = as_json
    exp = inputs.overridden(
        experiment, {"evaluate.terrains": terrains, "evaluate.seed": seed}, set_
    )
    command = Evaluate(exp, Inputs(policy=policy))  # a bad file fails before the announcement
    stem = inputs.run_stem(experiment, set_, terrains=terrains, seed=seed)
    out = flows.output(exp, "evaluation", output, exp.evaluate.seed, stem=stem)
    message = "stopping after this floor range's controller; Ctrl-C again to stop at once"
    with graceful_interrupt(message) as stop, terminal.counted(1, "evaluating") as hooks:
        done = command.run(*hooks, lambda: stop.requested)
    _finish(flows.evaluated(done, out))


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
    terminal.as_json[0] = as_json
    exp, policy, default = flows.analysis_inputs(result, set_)
    out = flows.output(exp, "robustness", output or default, exp.analyze.seed)
    message = "stopping after the jobs in hand; Ctrl-C again to stop at once"
    with graceful_interrupt(message) as stop, terminal.counted(1, "analysing") as hooks:
        table, left = flows.analyze(exp, policy, workers, *hooks, lambda: stop.requested)
    _finish(flows.analysed(exp, policy, table, left, result, out))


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
    for line in flows.export(result, output, c_header, calibration):
        typer.echo(line)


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
    host = deploy.connect(port, baud, timeout, retries, terminal.trace_lines() if trace else None)
    with terminal.bar(len(image), "flashing") as (bar, task):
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
    to_stderr = functools.partial(typer.echo, err=True)
    serve(link, faults, flash_file, duration, experiment, speed, firmware, to_stderr)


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
    from .app.deploy import monitor as record

    with terminal.bar(max(1, round(duration * 10)), "recording (0 frames)") as (bar, task):

        def on_frames(count: int, seconds: float) -> None:
            bar.update(
                task, completed=round(seconds * 10), description=f"recording ({count} frames)"
            )

        link = (port, baud, timeout, retries)
        n, span, warnings, cut = record(link, output, experiment, period, duration, wait, on_frames)
    _finish(flows.Finished([f"{n} telemetry frames, {span:g} s -> {output}"], warnings=warnings))
    if cut:  # the record is kept, but cut short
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
    path, spec, out, n = flows.sweep_target(sweep_file, outdir)
    with terminal.sweep_progress(n, f"sweep {spec.name}") as (on_done, counts):
        outcomes, resume_with = flows.sweep(
            path, out, (workers, scheduler), on_done, counts["announce"]
        )
    _finish(flows.swept(counts, outcomes, out, resume_with))


@app.command()
@reported
def reproduce(
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="A reduced run: about a minute, where the full one takes an hour."
        ),
    ] = False,
    outdir: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--outdir",
            help="Where to put it [default: results/reproduce, -quick with --quick].",
        ),
    ] = None,
    workers: PoolOpt = 2,
    scheduler: SchedulerOpt = None,
) -> None:
    """The paper's pipeline (learn-gait, train-fal, evaluate) and REPORT.md beside its claims."""
    typer.echo(f"wrote {flows.reproduce(quick, outdir, (workers, scheduler))}")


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
    from .app.report import description_lines

    described = flows.described(result)
    if config_out is None:
        text = terminal.json_text(described) if as_json else description_lines(described)
        for line in [text] if as_json else text:
            typer.echo(line)
        return
    text = flows.write_config(described, config_out)
    if text is not None:
        typer.echo(text, nl=False)
    else:
        repeat = _repeat_with(described, config_out)
        typer.echo(f"wrote {config_out}: repeat the run with `{repeat}`", err=True)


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


@app.command()
def ports() -> None:
    """List serial ports."""
    from .app.deploy import port_lines

    found = port_lines()
    for line in found:
        typer.echo(line)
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
    for path in flows.plot(result, outdir):
        typer.echo(f"wrote {path}")


@app.command()
@reported
def animate(
    result: Annotated[Path, typer.Argument(help="A result file with /trajectory.")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="GIF to write.")] = None,
    fps: Annotated[int, typer.Option(min=1, max=100, help="Frames per second.")] = 25,
) -> None:
    """A GIF of the stick figure walking over its terrain."""
    with terminal.bar(1, "drawing frames") as (bar, task):
        frame = lambda i, n: bar.update(task, completed=i + 1, total=n)  # noqa: E731
        out = flows.animate(result, output, fps, frame)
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
