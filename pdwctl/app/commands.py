"""One object per command that makes a result file: what it reads, how it runs, what it
writes and its headline. The CLI, the sweep runner and reproduce all go through these
(``COMMANDS`` by name), so the three cannot disagree on what a command does:

    cmd = COMMANDS["evaluate"](exp, Inputs(policy="fal.h5"))  # inputs read and checked here
    done = cmd.run()                                          # progress and stop hooks optional
    done.write("eval.h5")                                     # the command's one writer
    done.headline                                             # a sweep's summary columns

A run's seed is the experiment's (``seed_field``); a sweep's ``seed`` axis sets that field.
Importing this module builds no physics (each command imports its work when it runs), so a
sweep file is checked against ``COMMANDS`` without it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from os import PathLike
from typing import Any, ClassVar

import numpy as np

from ..config import Experiment

RunAttrs = tuple[str, bool, dict[str, Any]] | None  # a sweep run's marks (core.write_*)


@dataclass(frozen=True)
class Inputs:
    """The files a command reads besides its experiment."""

    gait: str | PathLike | None = None  # train-fal: the target gait (learn-gait, find-gait)
    policy: str | PathLike | None = None  # evaluate: a train-fal file, or a gait file


@dataclass
class Done:
    """One run's product: the command's own result (``value``), whether a stop signal cut it
    short, and its headline figures."""

    command: Command
    value: Any
    interrupted: bool
    headline: dict[str, Any]

    def write(self, path: Any, run_attrs: RunAttrs = None) -> None:
        self.command.write(path, self, run_attrs)


class Command:
    """A command that makes one result file of ``kind``."""

    name: ClassVar[str]
    kind: ClassVar[str]
    seed_field: ClassVar[str | None] = None  # the experiment field its seed is
    needs: ClassVar[str | None] = None  # the Inputs field it cannot run without

    def __init__(self, exp: Experiment, inputs: Inputs | None = None) -> None:
        self.exp = exp
        self.inputs = inputs or Inputs()
        if self.needs is not None and getattr(self.inputs, self.needs) is None:
            raise ValueError(f"{self.name} needs a {self.needs} file")

    @property
    def seed(self) -> int:
        """The run's seed: its seed field's value (0 for a command that draws nothing)."""
        if self.seed_field is None:
            return 0
        section, name = self.seed_field.split(".")
        return int(getattr(getattr(self.exp, section), name))

    def run(self, **hooks: Any) -> Done:
        raise NotImplementedError

    def write(self, path: Any, done: Done, run_attrs: RunAttrs = None) -> None:
        raise NotImplementedError


class Simulate(Command):
    name, kind, seed_field = "simulate", "simulation", "terrain.seed"

    def run(
        self,
        on_step: Callable[[int, str], None] | None = None,
        stop: Callable[[], bool] | None = None,
        overlap: bool = False,
    ) -> Done:
        from . import core

        sim = core.run_simulation(self.exp, None, on_step, stop, overlap=overlap)
        o = sim.outcome
        headline = {k: o[k] for k in ("steps", "failure", "distance")}
        return Done(self, sim, bool(o.get("interrupted", False)), headline)

    def write(self, path: Any, done: Done, run_attrs: RunAttrs = None) -> None:
        from .. import results
        from . import core

        results.check_space(path, done.value.walk.samples_t.size)  # before the expansion
        core.write_simulation(path, self.exp, done.value, run_attrs)


class FindGait(Command):
    name, kind = "find-gait", "gait"

    def run(self) -> Done:
        from . import core

        g = core.run_find_gait(self.exp)
        headline = {
            "step_length": g.step_length,
            "step_period": g.step_period,
            "max_multiplier": float(np.max(np.abs(g.multipliers))),
        }
        return Done(self, g, False, headline)

    def write(self, path: Any, done: Done, run_attrs: RunAttrs = None) -> None:
        from . import core

        core.write_found_gait(path, self.exp, done.value, run_attrs)


@dataclass
class Trained:
    """learn-gait's and train-fal's product: the learner's run and the greedy walk that the
    file records as /trajectory."""

    run: Any
    walk: Any


class LearnGait(Command):
    name, kind, seed_field = "learn-gait", "gait", "learn_gait.seed"

    def run(self, on_trial: Callable[..., None] | None = None, resume: Any = None) -> Done:
        from ..learning.gait import learn_gait
        from . import core

        r = learn_gait(self.exp, self.seed, on_trial, resume=resume)
        return Done(
            self, Trained(r, core.learned_episode(self.exp, r)), r.interrupted, _gait_headline(r)
        )

    def write(self, path: Any, done: Done, run_attrs: RunAttrs = None) -> None:
        from . import core

        t = done.value
        core.write_trained(path, self.exp, t.run, t.walk, run_attrs=run_attrs)


def _gait_headline(r: Any) -> dict[str, Any]:
    return {
        "trials_to_gait": r.trials_to_gait or -1,
        "found": r.gait is not None,
        "max_multiplier": float(np.max(np.abs(r.gait.multipliers))) if r.gait else np.nan,
    }


ROBOT_SECTIONS = ("robot", "actuators")  # what makes a gait or a policy this robot's


def same_robot(exp: Experiment, path: Any, option: str) -> None:
    """ConfigError when the result at ``path`` was made for another robot than ``exp``'s
    (compared by the resolved experiment the file stores), naming the fields that differ."""
    from .. import results
    from ..errors import ConfigError

    text = results.root_attrs(path).get("config_yaml")
    if not isinstance(text, str) or not text:
        return  # a file without its experiment: nothing to compare
    theirs = results.stored_experiment(path, text)
    differ = [
        f"{section}.{field}"
        for section in ROBOT_SECTIONS
        for field, value in getattr(exp, section).model_dump().items()
        if getattr(theirs, section).model_dump().get(field) != value
    ]
    if differ:
        shown = ", ".join(differ[:6]) + (f" and {len(differ) - 6} more" if len(differ) > 6 else "")
        raise ConfigError(
            [f"{option} {path}: made for another robot ({theirs.name}): {shown} differ"]
        )


class TrainFal(Command):
    name, kind, seed_field, needs = "train-fal", "fal", "fal.seed", "gait"

    def __init__(self, exp: Experiment, inputs: Inputs | None = None) -> None:
        from . import core

        super().__init__(exp, inputs)
        same_robot(exp, self.inputs.gait, "--gait")
        self.target = core.target_of(self.inputs.gait)  # a bad file fails before the run

    def run(self, on_trial: Callable[..., None] | None = None) -> Done:
        from ..learning.train_fal import greedy_walk, train_fal

        r = train_fal(self.exp, self.target, self.seed, on_trial)
        walk = greedy_walk(self.exp, self.target, r)  # over an uneven floor, for Figs. 9–10
        return Done(self, Trained(r, walk), r.interrupted, fal_headline(self.exp, r))

    def write(self, path: Any, done: Done, run_attrs: RunAttrs = None) -> None:
        from . import core

        t = done.value
        core.write_trained(path, self.exp, t.run, t.walk, run_attrs=run_attrs, target=self.target)


def fal_headline(exp: Experiment, r: Any) -> dict[str, Any]:
    """train-fal's headline: when walking was learned (−1: not), and the mean steps over the
    last ``fal.learned_window`` trials, the window the learned criterion and the report use."""
    window = exp.fal.learned_window
    return {
        "learned_at": r.learned_at or -1,
        "mean_steps_last_window": float(np.mean(r.steps[-window:])) if r.steps else np.nan,
    }


class Evaluate(Command):
    name, kind, seed_field, needs = "evaluate", "evaluation", "evaluate.seed", "policy"

    def __init__(self, exp: Experiment, inputs: Inputs | None = None) -> None:
        from .. import results

        super().__init__(exp, inputs)
        same_robot(exp, self.inputs.policy, "--policy")
        self.policy = results.read_policy(self.inputs.policy)  # a train-fal or a gait file

    def run(
        self,
        on_total: Callable[[int], None] | None = None,
        on_done: Callable[[str, str], None] | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Done:
        from . import core

        table, attrs, left = core.evaluate_policy(self.exp, self.policy, on_total, on_done, stop)
        headline = {f"{r}/{c}": v["success_rate"] for r, t in table.items() for c, v in t.items()}
        return Done(self, Evaluation(table, attrs, left), left > 0, headline)

    def write(self, path: Any, done: Done, run_attrs: RunAttrs = None) -> None:
        from . import core

        e = done.value
        core.write_evaluation_file(path, self.exp, e.table, e.about, run_attrs)


@dataclass
class Evaluation:
    table: dict
    about: dict[str, Any]  # /evaluation's attributes (floors, baseline, interrupted)
    left: int  # (range, controller) evaluations a stop left undone


COMMANDS: dict[str, type[Command]] = {
    c.name: c for c in (Simulate, FindGait, LearnGait, TrainFal, Evaluate)
}
