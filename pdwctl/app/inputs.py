"""The rules that turn a command line into a run's inputs, before any work starts: `--set`
values and the command's own options applied to the experiment (each problem naming its
source), seed limits, what `--resume` may continue, and where the result goes. The CLI calls
these; a problem is a ConfigError naming the option."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # imported where used: the CLI's start need not build the models
    from .. import config


NAME_CHARS = re.compile(r"[^A-Za-z0-9._=+,-]+")  # what a default file name keeps as it is
LONGEST_STEM = 96


def run_stem(experiment: Path | str, sets: list[str] | None = None, **given: Any) -> str:
    """The stem of a run's default result name: the experiment file's own stem (a bundled
    experiment's name), then each ``--set`` and each option ``given`` (None: not given) as
    FIELD=VALUE, so that runs that differ never share a default name (``paper-flat``,
    ``paper-flat-terrain.kind=steps-seed=3``). A stem past LONGEST_STEM characters keeps
    its start and a hash of the whole."""
    import hashlib

    parts = [Path(str(experiment)).stem, *(s.strip() for s in sets or [])]
    parts += [f"{k}={v}" for k, v in given.items() if v is not None]
    whole = "-".join(parts)
    stem = NAME_CHARS.sub("_", whole)
    if len(stem) > LONGEST_STEM:
        stem = f"{stem[: LONGEST_STEM - 9]}-{hashlib.sha1(whole.encode()).hexdigest()[:8]}"
    return stem


def simulated_experiment(
    experiment: Path, gait: Path | None, steps: int | None, sets: list[str] | None
) -> Any:
    """The experiment, with a result's /gait replayed and --steps applied (validated with the
    rest: the record must fit)."""
    from .. import config, results
    from .core import gait_overrides

    exp = overridden(experiment, {}, sets)
    if gait is not None:
        exp = config.apply_overrides(exp, gait_overrides(results.read_gait(gait)))
    if steps is not None:
        exp = config.apply_overrides(
            exp, {"simulation.steps": steps}, {"simulation.steps": "--steps"}
        )
    return exp


def asked_seed(
    exp: config.Experiment, seed: int | None, sets: list[str] | None
) -> tuple[int, str] | None:
    """The learn-gait seed the command line asked for, by --seed or --set learn_gait.seed,
    and the option that asked (its name, to drop); None when neither did."""
    if seed is not None:
        return seed, "--seed"
    if any(s.partition("=")[0].strip() == "learn_gait.seed" for s in sets or []):
        return exp.learn_gait.seed, "--set learn_gait.seed"
    return None


def resumed(
    resume: Path | None,
    exp: config.Experiment,
    seeds: int,
    asked: tuple[int, str] | None,
) -> tuple[Any, config.Experiment, int]:
    """--resume's run (None without it), the experiment with that run's seed, the one it
    continues (a multi-seed file's first), and the seed count (the file's); a seed asked for
    (``asked``: the seed and its option) that names another is refused."""
    from .. import config
    from .core import resumed_learning

    if resume is None:
        return None, exp, seeds
    previous = resumed_learning(resume, exp, seeds)
    if asked is not None and asked[0] != previous.seed:
        seed, option = asked
        shown = f"{option}={seed}" if option.startswith("--set") else f"{option} {seed}"
        raise config.ConfigError(
            [f"{shown}: {resume} continues seed {previous.seed}; drop {option}"]
        )
    count = getattr(previous, "count", 1)
    return previous, config.apply_overrides(exp, {"learn_gait.seed": previous.seed}), count


def resumed_fal(
    resume: Path | None, exp: config.Experiment, seeds: int, target: Any, seed: int | None
) -> tuple[Any, config.Experiment, int]:
    """train-fal --resume's run (None without it), the experiment with that run's seed (a
    multi-seed file's first) and the seed count (the file's); a --seed that names another is
    refused."""
    from .. import config
    from .core import resumed_fal as read

    if resume is None:
        return None, exp, seeds
    previous = read(resume, exp, seeds, target)
    if seed is not None and seed != previous.seed:
        raise config.ConfigError(
            [f"--seed {seed}: {resume} continues seed {previous.seed}; drop --seed"]
        )
    count = getattr(previous, "count", 1)
    return previous, config.apply_overrides(exp, {"fal.seed": previous.seed}), count


def check_seeds(first: int, seeds: int, floors: bool = False) -> None:
    """ConfigError, before the run is announced, when ``--seeds`` runs past the last seed a
    file can keep or, where the seeds draw training floors, past config.MAX_FLOOR_SEED."""
    from .. import config

    last, top = first + seeds - 1, config.MAX_FLOOR_SEED if floors else config.MAX_SEED
    if last > top:
        meets = "where training floors would meet held-out ones (docs/learning.md)"
        raise config.ConfigError(
            [
                f"--seed {first} --seeds {seeds}: the last seed, {last}, is past {top}, "
                + (meets if floors else "the largest a result file keeps")
            ]
        )


def overridden(
    experiment: Path | config.Experiment, over: dict[str, Any], sets: list[str] | None = None
) -> config.Experiment:
    """The experiment with ``--set FIELD=VALUE`` applied, then the command's own options
    (None: not given); validated again, each problem naming the option it came from."""
    from .. import config

    exp = (
        experiment
        if isinstance(experiment, config.Experiment)
        else config.load_experiment(experiment)
    )
    parsed: dict[str, Any] = {}
    where: dict[str, str] = {}
    for item in sets or []:
        field, eq, text = item.partition("=")
        field = field.strip()
        shown = item if len(item) <= 80 else item[:77] + "..."
        if not eq or not field:
            raise config.ConfigError([f"--set {shown}: expected FIELD=VALUE (a dotted path)"])
        if field in parsed:
            raise config.ConfigError(
                [f"--set {shown}: {field} is set twice ({where[field]}); give it once"]
            )
        parsed[field] = config.read_value(text, f"--set {shown}")
        where[field] = f"--set {shown}"
    if parsed:
        exp = config.apply_overrides(exp, parsed, where)
    given = {k: v for k, v in over.items() if v is not None}
    options = {k: f"--{k.rsplit('.', 1)[-1]} {v}" for k, v in given.items()}  # fal.seed: --seed
    return config.apply_overrides(exp, given, options) if given else exp
