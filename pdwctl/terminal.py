"""What the command line shows on the terminal: pdwctl's log on stderr, the progress of long
work, and where a command's report goes (stdout, or stderr when stdout carries ``--json``).
The CLI's own display: nothing else imports it, and it computes nothing."""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, NoReturn

import typer

log = logging.getLogger("pdwctl")
verbosity = [0]  # −1 quiet, 0 normal, 1 verbose: set once per invocation by the CLI
as_json = [False]  # set by a command's --json: its text report goes to stderr


def set_verbosity(level: int) -> None:
    """pdwctl's messages on stderr, through rich's logging handler on a terminal: INFO by
    default, WARNING with -q, DEBUG with -v."""
    from rich.console import Console
    from rich.logging import RichHandler

    verbosity[0] = level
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


def say(text: str) -> None:
    """A line of a command's report: stdout, or stderr when stdout carries --json."""
    typer.echo(text, err=as_json[0])


def trace_lines() -> Callable[[str], None]:
    """--trace's hex dumps, a line each on stderr. A reader that goes away (``flash --trace
    2>&1 | head``) ends the trace, not the upload: the device still gets the whole image."""
    live = [True]

    def say(line: str) -> None:
        if live[0]:
            try:
                typer.echo(line, err=True)
            except BrokenPipeError:
                live[0] = False

    return say


def json_text(value: Any) -> str:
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


@contextmanager
def bar(total: int | None, what: str, time_left: bool = False) -> Iterator[tuple[Any, Any]]:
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
        lines = ProgressLines(what, total, quiet=verbosity[0] < 0)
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
        disable=verbosity[0] < 0,
    ) as shown:
        yield shown, shown.add_task(what, total=total)


class ProgressLines:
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
def step_progress(total: int, what: str) -> Iterator[Callable[[int, str], None]]:
    """Steps walked, and the failure if there is one."""
    with bar(total, what) as (shown, task):

        def on_step(k: int, failure: str) -> None:
            label = f"{what} ({failure})" if failure else what
            shown.update(task, completed=k + 1, description=label)

        yield on_step


@contextmanager
def counted(total: int | None, what: str) -> Iterator[tuple[Callable[[int], None], Callable]]:
    """A bar whose total is said once known (``on_total(n)``), advanced by ``on_done``."""
    with bar(total, what) as (shown, task):
        yield (lambda n: shown.update(task, total=n)), (lambda *_: shown.advance(task))


@contextmanager
def seed_runs(seeds: int, trials: int | None) -> Iterator[tuple[Any, Any]]:
    """The progress of learn-gait's and train-fal's runs: with one seed, trials, the best
    walk so far and the time left (``on_trial``; no ``trials`` total: a run that stops when
    it has learned, whose cap is no promise); with several, the seeds finished
    (``on_seed``). Yields (on_trial, on_seed), the other one None."""
    if seeds > 1:
        with bar(seeds, "seeds") as (shown, task):
            yield None, lambda _res: shown.advance(task)
        return
    best = [0]
    with bar(trials, "trials", time_left=trials is not None) as (shown, task):

        def on_trial(n: int, ret: float, steps: int, found: bool) -> None:
            best[0] = max(best[0], steps)
            shown.update(task, completed=n, description=f"trials (best walk {best[0]} steps)")

        yield on_trial, None


@contextmanager
def sweep_progress(total: int, name: str) -> Iterator[tuple[Callable[[Any], None], dict]]:
    """A bar over the runs, a line for each run that failed or was interrupted, and the
    counts of every outcome; ``counts["announce"]`` says the run count once the runs have
    validated, before the first starts."""
    counts: dict[str, Any] = {"done": 0, "skipped": 0, "failed": 0, "interrupted": 0}
    counts["replaced"] = 0
    counts["announce"] = lambda n: log.info(f"{name}: {n} runs")
    with bar(total, "runs") as (shown, task):

        def on_done(o: Any) -> None:
            counts[o.status] += 1
            counts["replaced"] += o.error.startswith("replaced")
            shown.advance(task)
            if o.status == "failed":
                typer.echo(f"run {o.run.slug} failed: {o.error}", err=True)
            if o.status == "interrupted":
                typer.echo(f"run {o.run.slug} was interrupted: a re-run redoes it", err=True)

        yield on_done, counts


def no_flag_metavar() -> None:
    """A flag takes no value, so its help shows none (typer prints ``<bool>`` beside every
    flag, --help included)."""
    from typer import core

    shown = core.TyperOption.display_type_rich

    def display(self: Any, ctx: Any) -> str | None:
        return None if getattr(self, "is_flag", False) else shown(self, ctx)

    core.TyperOption.display_type_rich = display  # type: ignore[method-assign]


def stdout_closed() -> bool:
    """Whether stdout is a pipe whose reader has gone (its write end polls as an error)."""
    import select

    try:
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLERR)
        return any(event & select.POLLERR for _, event in poll.poll(0))
    except (OSError, ValueError, AttributeError):  # no such stream, or no poll here
        return False


def closed_pipe() -> NoReturn:
    """The reader of stdout went away (``| head``): end quietly, as a command that SIGPIPE
    stopped, with nothing more to stdout (whose buffer Python would flush, and fail, at exit).
    Anything written to a file is whole already: no write goes through stdout."""
    import os

    from .errors import BROKEN_PIPE

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    raise typer.Exit(BROKEN_PIPE)
