"""The application layer: what each command computes, and the one writer of each kind of
result file, shared by the CLI and the sweep runner."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..analysis import Gait, find_gait
from ..config import Experiment
from ..errors import ConfigError, ResultFileError, RunInterruptedError
from ..walker.engine import Engine, Walk, simulate
from ..walker.record import (
    Expanded,
    Expansion,
    ExpansionAhead,
    cost_of_transport,
    expand_threads,
    servo_work,
)


@dataclass
class Simulation:
    walk: Walk
    expansion: Expansion  # the writer streams it to the file
    outcome: dict[str, Any]

    @cached_property
    def expanded(self) -> Expanded:
        """The whole record expanded in memory (plots, tests)."""
        return self.expansion.block(0, self.expansion.n)


def run_simulation(
    exp: Experiment,
    steps: int | None = None,
    on_step: Callable[[int, str], None] | None = None,
    stop: Callable[[], bool] | None = None,
    overlap: bool = False,
) -> Simulation:
    """Walk the experiment's robot from its initial state with its per-phase actions;
    ``stop`` (asked after every step) ends the walk early, and the outcome says so. With
    ``overlap`` (the CLI, on two cores or more) the record is expanded in a helper thread
    while the walk goes on; the Simulation then must be written in this process."""
    engine = exp.engine()
    n = steps if steps is not None else exp.simulation.steps
    ahead = ExpansionAhead() if overlap and expand_threads() > 1 else None
    walk = simulate(
        engine,
        exp.actions.array(),
        exp.initial.section(),
        exp.terrain.to_terrain(),
        n,
        stance_leg=exp.initial.stance_leg,
        on_step=on_step,
        stop=stop,
        ahead=ahead,
    )
    ex = Expansion(walk, ahead)
    done = outcome(engine, walk, ex)
    if stop is not None:
        done["interrupted"] = not walk.failure and walk.steps < n
    return Simulation(walk, ex, done)


def outcome(engine: Engine, walk: Walk, ex: Expansion) -> dict[str, Any]:
    """docs/results.md's outcome attributes of a walk."""
    distance = ex.hip_travel()
    pos, net = servo_work(walk, ex)
    weight = engine.walker.weight
    return {
        "steps": int(walk.steps),
        "failure": walk.failure,
        "failure_phase": int(walk.failure_phase),
        "distance": distance,
        "duration": float(walk.t_end),
        "cost_of_transport": cost_of_transport(pos, weight, distance),
        "cost_of_transport_net": cost_of_transport(net, weight, distance),
    }


def run_find_gait(exp: Experiment) -> Gait:
    """The fixed point of the step map nearest the experiment's initial state."""
    engine = exp.engine()
    return find_gait(engine, exp.actions.array(), exp.initial.section())


def learn_one(args: tuple[Experiment, int, Any]) -> Any:
    """One seed of learn-gait (a process-pool task), continuing a run if one is given."""
    from ..learning.gait import learn_gait

    exp, seed, previous = args
    return learn_gait(exp, seed, resume=previous)


def learn_many(
    exp: Experiment,
    seeds: list[int],
    workers: int,
    on_done: Callable[[Any], None] | None = None,
    resume: dict[int, Any] | None = None,
) -> SeedRuns:
    """Independent learn-gait seeds on a local process pool, in seed order, under the
    interrupt contract (execution.gather); a seed in ``resume`` continues that run."""
    return seeds_on_pool(learn_one, (exp,), seeds, workers, on_done, resume)


@dataclass
class SeedsResume:
    """A multi-seed learn-gait or train-fal file to continue (--resume): its seeds ``first``
    … ``first + count − 1``; ``kept``, the runs that are whole (learn-gait: a gait found;
    either: the trial cap reached), rebuilt; ``partial``, the runs to continue; the seeds
    neither names start afresh."""

    first: int
    count: int
    kept: list[Any]
    partial: dict[int, Any]

    @property
    def seed(self) -> int:
        return self.first


def resume_many(
    previous: SeedsResume,
    many: Callable[..., SeedRuns],
    on_done: Callable[[Any], None] | None = None,
) -> SeedRuns:
    """A multi-seed file's seeds, finished: the kept runs as they are, the rest run (or
    continued) by ``many(seeds, on_done=, resume=)`` (learn_many, fal_many); the numbers of
    a run never interrupted."""
    kept = {r.seed: r for r in previous.kept}
    for run in previous.kept:
        if on_done is not None:
            on_done(run)
    todo = [s for s in range(previous.first, previous.first + previous.count) if s not in kept]
    got = many(todo, on_done=on_done, resume=previous.partial)
    runs = sorted([*kept.values(), *got.runs], key=lambda r: r.seed)
    if not runs:
        raise RunInterruptedError("interrupted before any seed ran; nothing was written")
    return SeedRuns(runs, got.not_started)


@dataclass
class SeedRuns:
    """The seeds of a multi-seed run that ran (in seed order; an interrupted one is marked
    so), and those that a stop signal kept from starting."""

    runs: list[Any]
    not_started: list[int]
    selection_stopped: bool = False  # learn-gait: stopped while measuring the gaits

    @property
    def many(self) -> bool:
        return len(self.runs) + len(self.not_started) > 1

    @property
    def interrupted(self) -> bool:
        stopped = any(r.interrupted for r in self.runs)
        return bool(self.not_started) or stopped or self.selection_stopped

    def unfinished(self) -> list[int]:
        """The seeds without a whole run: stopped in hand, or never started."""
        return sorted([r.seed for r in self.runs if r.interrupted] + self.not_started)

    def account(self) -> str:
        """What ran, in words: ``seeds 0, 1 finished, seed 2 stopped after 40 trials, seeds
        3–9 not started``."""
        done = [r.seed for r in self.runs if not r.interrupted]
        parts = [f"{_seeds_text(done)} finished"] if done else []
        parts += [
            f"seed {r.seed} stopped after {r.trials} trials" for r in self.runs if r.interrupted
        ]
        if self.not_started:
            parts.append(f"{_seeds_text(self.not_started)} not started")
        if self.selection_stopped:
            parts.append("no gait measured")
        return ", ".join(parts)


def _seeds_text(seeds: list[int]) -> str:
    """``seed 3``, ``seeds 0, 1`` or ``seeds 3–9`` (a run of consecutive seeds)."""
    if len(seeds) == 1:
        return f"seed {seeds[0]}"
    if seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"seeds {seeds[0]}–{seeds[-1]}"
    return "seeds " + ", ".join(str(s) for s in seeds)


def seeds_on_pool(
    fn: Callable[[Any], Any],
    fixed: tuple,
    seeds: list[int],
    workers: int,
    on_done: Callable[[Any], None] | None = None,
    resume: dict[int, Any] | None = None,
) -> SeedRuns:
    """``fn((*fixed, seed, run))`` for every seed on a local pool (the seed runs of
    learn-gait and train-fal), ``run`` the one ``resume`` holds for that seed to continue
    (else None); a worker's error is raised here, as one run's would be."""
    from ..execution import executor, gather

    resume = resume or {}
    args = [(*fixed, s, resume.get(s)) for s in seeds]

    def done(_i: int, fut: Any) -> None:
        if on_done is not None:
            on_done(fut.result())

    with executor(workers) as pool:
        got = gather(pool, [(fn, (a,)) for a in args], done)
        ran = {i: got.done[i].result() for i in sorted(got.done)}
    # a seed that the stop reached before its first trial ran nothing: not started
    empty = [i for i, r in ran.items() if r.interrupted and r.trials == 0]
    runs = [r for i, r in ran.items() if i not in empty]
    return SeedRuns(runs, [seeds[i] for i in sorted([*got.not_started, *empty])])


def seed_rows(runs: list[Any]) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Per-seed rows and trials-to-gait statistics of a multi-seed run."""
    rows = []
    for r in runs:
        g = r.gait
        rows.append(
            {
                "seed": r.seed,
                "trials_to_gait": r.trials_to_gait or -1,
                "found": g is not None,
                "fixed_point": g.fixed_point if g is not None else np.full(4, np.nan),
                "max_multiplier": float(np.max(np.abs(g.multipliers))) if g is not None else np.nan,
                "residual": g.residual if g is not None else np.nan,
                "settled_distance": r.settled_distance if g is not None else np.nan,
                "interrupted": bool(r.interrupted),
                "trials": int(r.trials),
            }
        )
    t = np.array([r["trials_to_gait"] for r in rows if r["found"]], dtype=float)
    stopped = sum(r["interrupted"] and not r["found"] for r in rows)  # no verdict yet
    stats = {
        "seeds": len(rows),
        "found": int(t.size),
        "failures": len(rows) - int(t.size) - stopped,
        "stopped": stopped,
        "mean": float(t.mean()) if t.size else float("nan"),
        "median": float(np.median(t)) if t.size else float("nan"),
        "std": float(t.std(ddof=1)) if t.size > 1 else float("nan"),
        "min": float(t.min()) if t.size else float("nan"),
        "max": float(t.max()) if t.size else float("nan"),
    }
    return rows, stats


def gait_overrides(gait: dict[str, np.ndarray]) -> dict[str, Any]:
    """Experiment fields that start a walk on a stored gait with its actions."""
    s, a = gait["fixed_point"], gait["actions"]
    return {
        "initial.theta1": float(s[0]),
        "initial.theta3": float(s[1]),
        "initial.theta1_dot": float(s[2]),
        "initial.theta3_dot": float(s[3]),
        **{f"actions.phase{p + 1}": [float(v) for v in a[p]] for p in range(3)},
    }


def fal_one(args: tuple[Experiment, Any, int, Any]) -> Any:
    """One seed of train-fal (a process-pool task), continuing a run if one is given."""
    from ..learning.train_fal import train_fal

    exp, target, seed, previous = args
    return train_fal(exp, target, seed, resume=previous)


# Deliberately learn_many's signature and docstring with the target: each command's pool
# of seeds, both thin over seeds_on_pool (duplicates lists the pair).
def fal_many(
    exp: Experiment,
    target: Any,
    seeds: list[int],
    workers: int,
    on_done: Callable[[Any], None] | None = None,
    resume: dict[int, Any] | None = None,
) -> SeedRuns:
    """Independent train-fal seeds on a local process pool, in seed order, under the
    interrupt contract (execution.gather); a seed in ``resume`` continues that run."""
    return seeds_on_pool(fal_one, (exp, target), seeds, workers, on_done, resume)


# --- The writers every path shares: the CLI command and the sweep's run write the same file.
# ``run_attrs`` (fingerprint, interrupted, headline) marks a sweep's run file.

RunAttrs = tuple[str, bool, dict[str, Any]] | None


@contextmanager
def _result(
    out: Any, kind: str, seed: int, exp: Experiment, run_attrs: RunAttrs, runs: list | None = None
) -> Iterator[Any]:
    from .. import results

    seeds = [r.seed for r in runs] if runs is not None else None  # a file of several seeds
    with results.result_file(out, kind, seed, exp.to_yaml(), seeds=seeds) as f:
        if run_attrs is not None:
            results.write_run_attrs(f, *run_attrs)
        yield f


def write_simulation(
    out: Any, exp: Experiment, sim: Simulation, run_attrs: RunAttrs = None
) -> None:
    """A ``simulation`` file: /trajectory and /events."""
    from .. import results

    with _result(out, "simulation", exp.terrain.seed, exp, run_attrs) as f:  # its floor's
        results.write_trajectory(
            f, sim.expansion, sim.walk, sim.outcome, exp.simulation.compression
        )


def write_found_gait(out: Any, exp: Experiment, gait: Gait, run_attrs: RunAttrs = None) -> None:
    """A find-gait ``gait`` file: /gait."""
    from .. import results

    with _result(out, "gait", 0, exp, run_attrs) as f:
        results.write_gait(f, gait)


def learned_episode(exp: Experiment, run: Any) -> Walk:
    """The learned Q-table's greedy episode on flat floor, as learn-gait records it."""
    from ..learning.gait import GaitLearner

    learner = GaitLearner(exp, run.seed)
    learner.q.q_[...] = run.q
    return learner.episode(exp.learn_gait.episode_steps)


def _write_walk(f: Any, exp: Experiment, walk: Walk) -> None:
    from .. import results

    ex = Expansion(walk)
    done = outcome(exp.engine(), walk, ex)
    results.write_trajectory(f, ex, walk, done, exp.simulation.compression)


def write_trained(
    out: Any,
    exp: Experiment,
    run: Any,
    walk: Walk,
    runs: list | None = None,
    run_attrs: RunAttrs = None,
    target: Any = None,
    gaits: dict[str, Any] | None = None,
    seeds: SeedRuns | None = None,
) -> None:
    """A learned result: learn-gait's ``gait`` file (no ``target``: /gait when found,
    /learning) or train-fal's ``fal`` file (/fal with the target /gait, /learning); either
    with the greedy walk as /trajectory and, with several seeds, the per-seed table."""
    from .. import results

    with _result(out, "gait" if target is None else "fal", run.seed, exp, run_attrs, runs) as f:
        if target is None:
            if run.gait is not None:
                extra = {
                    "trials_to_gait": run.trials_to_gait,
                    "action_index": np.array(run.action_index),
                }
                results.write_gait(f, run.gait, extra)
            results.write_learning(f, run)
            if runs is not None:
                results.write_seed_table(f, *seed_rows(runs), **_cut_short(seeds))
                results.write_seed_learning(f, runs)
            if gaits is not None:
                results.write_gaits(f, gaits, exp.learn_gait.select)
        else:
            gait = {
                "state": target.state,
                "actions": target.actions,
                "fixed_point": target.fixed_point,
            }
            cfg = exp.fal
            centres = np.array(cfg.centres, dtype=float)
            if run.policy is not None:  # fal.variant 'focused'
                results.write_focused(f, run.policy, cfg.output_values())
            else:
                results.write_fal(f, centres, cfg.output_values(), run.w, gait)
            results.write_fal_learning(f, run, runs, **_cut_short(seeds))
        _write_walk(f, exp, walk)


def write_fal_seeds(out: Any, exp: Experiment, target: Any, got: SeedRuns) -> None:
    """train-fal's file of one seed or several (``got``): /fal from the first seed that ran,
    its greedy walk over an uneven floor (Figs. 9–10) and, with several, every seed's
    curves."""
    from ..learning.train_fal import greedy_walk

    first = got.runs[0]
    walk = greedy_walk(exp, target, first)
    several = got.runs if got.many else None
    write_trained(out, exp, first, walk, several, target=target, seeds=got if got.many else None)


def _cut_short(seeds: SeedRuns | None) -> dict[str, Any]:
    """How a multi-seed file says a stop signal cut it short: the seeds never started, and
    whether anything is missing."""
    if seeds is None:
        return {}
    return {"not_started": seeds.not_started, "interrupted": seeds.interrupted}


def write_telemetry_file(
    out: Any, exp: Experiment, records: list, image: bytes | None = None
) -> None:
    """A ``telemetry`` file: what the device streamed, and the image it ran."""
    from .. import results

    with _result(out, "telemetry", 0, exp, None) as f:
        results.write_telemetry(f, records, image)


def evaluation_attrs(exp: Experiment) -> dict[str, Any]:
    """/evaluation's attributes: which floors, what counts as success, the baseline."""
    from ..evaluate import held_out_seed

    cfg = exp.evaluate
    return {
        "floor_seeds": f"{held_out_seed(cfg.seed, 0)}..{held_out_seed(cfg.seed, cfg.terrains - 1)}",
        "floors": cfg.terrains,
        "steps_required": cfg.steps,
        "baseline": f"swing-hip equilibrium offset -({cfg.baseline_rate_gain} x stance-rate "
        f"error + {cfg.baseline_angle_gain} x stance-angle error)",
    }


def write_evaluation_file(
    out: Any, exp: Experiment, table: dict, attrs: dict[str, Any], run_attrs: RunAttrs = None
) -> None:
    """An ``evaluation`` file: /evaluation."""
    from .. import results

    with _result(out, "evaluation", exp.evaluate.seed, exp, run_attrs) as f:
        results.write_evaluation(f, table, attrs)


def resumed_learning(path: Any, exp: Experiment, seeds: int) -> Any:
    """The learn-gait state of an interrupted run's file, to continue exactly: one seed's
    run, or a multi-seed file's seeds (SeedsResume); ConfigError if it cannot be (another
    experiment or seed count, a finished run)."""
    from .. import results

    several = results.read_seed_learning(path)
    if several is not None:
        return _resumed_seeds(path, several, exp, seeds)
    state = results.read_learning(path)
    _check_resume(path, state, exp, seeds)
    _check_resumed_state(path, state, exp)
    return _gait_learning(state)


def _gait_learning(state: dict) -> Any:
    """A learn-gait run as far as a file's ``state`` (results.read_learning's, or a seed's
    of read_seed_learning) holds it: what learn_gait continues."""
    from ..learning.gait import GaitLearning

    fields = ("seed", "q", "returns", "steps", "success", "rng_state")
    return GaitLearning(valid=None, **{k: state[k] for k in fields})


def _resumed_seeds(path: Any, held: dict, exp: Experiment, seeds: int) -> SeedsResume:
    """``resumed_learning`` of a multi-seed file: every seed's run checked as one seed's
    is, a whole one rebuilt (its gait found again from its Q-table, which must give the
    fixed point the file records), the others to continue or start."""
    from ..learning.gait import GaitLearner

    runs, left = held["runs"], held["not_started"]
    first, count = _consecutive(path, [r["seed"] for r in runs], left, seeds)
    _same_experiment(path, held["config_yaml"], exp, {"learn_gait.trials", "learn_gait.seed"})
    cap = exp.learn_gait.trials
    learner = GaitLearner(exp, first)  # the greedy episode draws nothing: any seed's will do
    kept, partial = [], {}
    for state in runs:
        _check_resumed_state(path, state, exp)
        run = _gait_learning(state)
        if state["trials_to_gait"] <= 0 and run.trials < cap:
            partial[run.seed] = run
            continue
        run.valid = learner.q.valid
        if state["trials_to_gait"] > 0:
            learner.q.q_[...] = run.q
            settled = learner.settled()
            if settled is None or not np.array_equal(settled[0].fixed_point, state["fixed_point"]):
                raise ResultFileError(
                    f"{path}: seed {run.seed}'s Q-table does not give the gait /seeds records"
                )
            run.gait, run.action_index, run.settled_distance = settled
            run.trials_to_gait = state["trials_to_gait"]
        kept.append(run)
    if not partial and not left and not held["interrupted"]:  # else: the gaits' measures
        raise ConfigError(
            [
                f"{path}: nothing to resume: every seed found its gait or ran "
                f"learn_gait.trials ({cap}); raise it to continue those without a gait"
            ]
        )
    return SeedsResume(first, count, kept, partial)


def resumed_fal(path: Any, exp: Experiment, seeds: int, target: Any) -> Any:
    """The train-fal state of an interrupted file, to continue exactly on ``target``
    (--gait): one seed's run, or a multi-seed file's seeds (SeedsResume); ConfigError if it
    cannot be (another experiment, target or seed count, a finished run), ResultFileError if
    the file cannot say."""
    from .. import results

    several = results.read_fal_seeds(path)
    if several is not None:
        return _resumed_fal_seeds(path, several, exp, seeds, target)
    if seeds != 1:
        raise ConfigError([f"{path}: --resume continues one seed's run; drop --seeds"])
    state = results.read_fal_resume(path)
    _same_experiment(path, state["config_yaml"], exp, {"fal.trials", "fal.seed"})
    _same_target(path, results.read_fal(path), target)
    if len(state["returns"]) >= exp.fal.trials:
        raise ConfigError(
            [
                f"{path}: its {len(state['returns'])} trials reach fal.trials "
                f"({exp.fal.trials}): raise it to continue"
            ]
        )
    return _fal_run(state, state["fal"], target, exp)


def _fal_run(state: dict, fal: dict, target: Any, exp: Experiment) -> Any:
    """A train-fal run as far as a file's ``state`` (results.read_fal_resume's, or a seed's
    of read_fal_seeds) holds it, what train_fal continues; the focused variant's policy is
    built from the file's /fal (``fal``) with the state's own values and known rules."""
    from ..learning.train_fal import FALRun

    fields = ("seed", "returns", "steps", "success", "learned_at", "validation", "kept_at")
    run = FALRun(**{k: state[k] for k in (*fields, "w", "w_last", "rng_state")})
    if exp.fal.variant == "focused":
        from ..learning.focused import policy_of

        own = fal | {"w": state["w"], "known": state.get("known", fal["known"])}
        run.policy = policy_of(own, target, exp)
        run.w = [run.policy.w]
    return run


def _resumed_fal_seeds(
    path: Any, held: dict, exp: Experiment, seeds: int, target: Any
) -> SeedsResume:
    """``resumed_fal`` of a multi-seed file: the same experiment and target, each seed's run
    rebuilt, whole (its trials reach fal.trials) or to continue."""

    runs, left = held["runs"], held["not_started"]
    first, count = _consecutive(path, [r["seed"] for r in runs], left, seeds)
    _same_experiment(path, held["config_yaml"], exp, {"fal.trials", "fal.seed"})
    _same_target(path, held["fal"], target)
    kept, partial = [], {}
    for state in runs:
        run = _fal_run(state, held["fal"], target, exp)
        if run.trials >= exp.fal.trials:
            kept.append(run)
        else:
            partial[run.seed] = run
    if not partial and not left:
        raise ConfigError(
            [
                f"{path}: nothing to resume: every seed ran fal.trials ({exp.fal.trials}); "
                "raise it to continue"
            ]
        )
    return SeedsResume(first, count, kept, partial)


def _consecutive(path: Any, ran: list[int], left: list[int], seeds: int) -> tuple[int, int]:
    """The first seed and the count of a multi-seed file whose seeds ran (``ran``) or never
    started (``left``): consecutive, else ResultFileError; a --seeds that names another
    count is refused."""

    first, count = min(ran + left), len(ran) + len(left)
    if sorted(ran + left) != list(range(first, first + count)):
        raise ResultFileError(f"{path}: its seeds are not consecutive")
    if seeds not in (1, count):
        raise ConfigError(
            [f"--seeds {seeds}: {path} holds seeds {first}–{first + count - 1}; drop --seeds"]
        )
    return first, count


def _same_target(path: Any, fal: dict, target: Any) -> None:
    """ConfigError unless --gait's target is the one the file was trained on (its /gait)."""
    held = fal["gait"]
    if any(not np.array_equal(held[k], getattr(target, k)) for k in ("state", "actions")):
        raise ConfigError([f"--gait: not the target gait {path} was trained on (its /gait)"])


def _same_experiment(path: Any, stored: str, exp: Experiment, free: set[str]) -> None:
    """ConfigError unless the file's experiment is ``exp`` but for the fields ``free`` (the
    trial cap, which may be raised; the seed, which is the file's own)."""
    from .. import results
    from ..config import apply_overrides

    before = results.stored_experiment(path, stored)
    same = apply_overrides(before, {k: _field(exp, k) for k in free})
    if same != exp:
        a, b = same.model_dump(), exp.model_dump()
        differ = sorted(k for k in a if a[k] != b[k])
        raise ConfigError(
            [
                f"{path}: learned with another experiment (it differs in {', '.join(differ)}); "
                "resume with the experiment the file holds (`pdwctl validate` shows it)"
            ]
        )


def _field(exp: Experiment, dotted: str) -> Any:
    section, name = dotted.split(".")
    return getattr(getattr(exp, section), name)


def _check_resumed_state(path: Any, state: dict, exp: Experiment) -> None:
    """The learner's state in the file is what this experiment's learner holds: a Q-table of
    its shape (a 1×24 table was stretched to 60×24) and a generator state of its kind (an
    empty one was skipped, and the run then diverged from a real resume). ResultFileError
    naming the file if not."""
    from ..learning.gait import GaitLearner

    fresh = GaitLearner(exp, state["seed"])
    want = fresh.q.q_.shape
    if state["q"].shape != want:
        raise ResultFileError(
            f"{path}: /learning/q_table is {state['q'].shape[0]}×{state['q'].shape[1]}, where "
            f"the experiment's learner holds {want[0]}×{want[1]}"
        )
    rng, kind = state["rng_state"], fresh.rng.bit_generator.state
    if not isinstance(rng, dict) or rng.get("bit_generator") != kind["bit_generator"]:
        raise ResultFileError(
            f"{path}: /learning has no {kind['bit_generator']} generator state "
            f"(rng_state {str(rng)[:40]}); the run cannot be continued exactly"
        )
    try:
        fresh.rng.bit_generator.state = rng
    except (TypeError, ValueError, KeyError) as exc:
        raise ResultFileError(f"{path}: /learning's rng_state is not usable ({exc})") from None


def _check_resume(path: Any, state: dict, exp: Experiment, seeds: int) -> None:
    """A run resumes only what it can continue exactly: one seed, the same experiment (the
    trial cap may be raised), a run that has not finished."""
    if seeds != 1:
        raise ConfigError([f"{path}: --resume continues one seed's run; drop --seeds"])
    if state["trials_to_gait"] > 0:
        raise ConfigError(
            [
                f"{path}: nothing to resume: that run found its gait at trial "
                f"{state['trials_to_gait']}"
            ]
        )
    # the trial cap may be raised; the seed is the file's own
    _same_experiment(path, state["config_yaml"], exp, {"learn_gait.trials", "learn_gait.seed"})
    if len(state["returns"]) >= exp.learn_gait.trials:
        raise ConfigError(
            [
                f"{path}: its {len(state['returns'])} trials reach learn_gait.trials "
                f"({exp.learn_gait.trials}): raise it to continue"
            ]
        )


def evaluate_policy(
    exp: Experiment,
    policy: tuple[Any, dict[str, Any] | None],
    on_total: Callable[[int], None] | None = None,
    on_done: Callable[[str, str], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> tuple[dict, dict[str, Any], int]:
    """evaluate: a policy's controllers (``results.read_policy``'s target and FAL; FAL when there
    is one, else open loop and the baseline of its gait) on held-out floors. Returns the
    table of what was done (ranges with no controller done left out), /evaluation's
    attributes, and how many (range, controller) evaluations a ``stop`` left undone."""
    from ..evaluate import evaluate

    target, fal = policy
    jobs = len(exp.evaluate.ranges) * (3 if fal else 2)
    if on_total:
        on_total(jobs)
    table = evaluate(exp, target, fal, on_done, stop)
    left = jobs - sum(len(c) for c in table.values())
    table = {name: c for name, c in table.items() if c}
    return table, {**evaluation_attrs(exp), "interrupted": left > 0}, left


def target_of(path: Any) -> Any:
    """The target gait (TargetGait) that a learn-gait or find-gait file holds."""
    from .. import results
    from ..policy.target import target_from

    return target_from(results.read_gait(path))


def analysis_experiment(path: Any) -> Experiment:
    """The experiment a result file ran (its config_yaml): what analyze measures under."""
    from .. import results

    text = results.root_attrs(path).get("config_yaml")
    if not isinstance(text, str) or not text:
        raise ConfigError([f"{path}: holds no experiment (config_yaml) to analyse under"])
    return results.stored_experiment(path, text)


def robustness_attrs(exp: Experiment, left: int, source: str) -> dict[str, Any]:
    """/robustness's attributes: the file measured, which floors, the caps, the indicator."""
    from ..walker.terrain import FloorRange

    cfg = exp.analyze
    return {
        "source": source,
        "floors": cfg.floors,
        "floor_seed": cfg.seed,
        "walks": cfg.walks,
        "max_steps": cfg.max_steps,
        "step_steps": cfg.step_steps,
        "gait_indicator": "step_time",
        "ranges": ", ".join(FloorRange(*r).name for r in cfg.ranges),
        "interrupted": left > 0,
    }


def bounds_attrs(exp: Experiment) -> dict[str, Any]:
    """/robustness/bounds's attributes: the floors and the searches' settings."""
    from ..walker.terrain import FloorRange

    cfg = exp.analyze
    return {
        "range": FloorRange(*cfg.bound_range).name,
        "floors": cfg.bound_floors,
        "steps": cfg.bound_steps,
        "trial_budget": cfg.trial_budget,
        "trial_branch": cfg.trial_branch,
        "reactive_samples": cfg.reactive_samples,
        "offsets": len(exp.fal.phi_hip) * len(exp.fal.k_hip) * len(exp.fal.phi_knee),
    }


def write_robustness_file(
    out: Any,
    exp: Experiment,
    target: Any,
    table: dict,
    left: int,
    source: str,
    run_attrs: RunAttrs = None,
) -> None:
    """A ``robustness`` file: /robustness, and the gait it measured as /gait."""
    from .. import results

    with _result(out, "robustness", exp.analyze.seed, exp, run_attrs) as f:
        results.write_robustness(
            f, {**table, "bounds_attrs": bounds_attrs(exp)}, robustness_attrs(exp, left, source)
        )
        gait = f.create_group("gait")
        for key in ("state", "actions", "fixed_point"):
            gait.create_dataset(key, data=getattr(target, key))


def distinct_gaits(runs: list[Any]) -> list[list[Any]]:
    """The runs that found a gait, grouped by gait (the same actions and a fixed point within
    1e-6), in seed order of each group's first run."""
    from ..robustness import same_gait

    def key(g: Any) -> dict[str, np.ndarray]:
        return {"actions": g.actions, "fixed_point": g.fixed_point}

    groups: list[list[Any]] = []
    for r in runs:
        if r.gait is None:
            continue
        group = next((g for g in groups if same_gait(key(g[0].gait), key(r.gait))), None)
        if group is None:
            groups.append([r])
        else:
            group.append(r)
    return groups


def _measure_gait(args: tuple[Experiment, Any]) -> dict[str, float]:
    from ..policy.target import TargetGait
    from ..robustness import gait_measures

    exp, g = args
    return gait_measures(exp, TargetGait(g.state, g.actions, g.fixed_point))


def chosen_gait(
    exp: Experiment, runs: list[Any], workers: int
) -> tuple[Any, dict[str, Any] | None]:
    """learn_gait.select over a multi-seed run: the run whose gait becomes /gait, and /gaits:
    every distinct gait with its seeds and its robustness measures (validation floors); no
    /gaits (None) when a stop signal came while they were measured."""
    from ..robustness import SELECT_METRIC, robustness_key

    groups = distinct_gaits(runs)
    first = next((r for r in runs if r.gait is not None), runs[0])
    if not groups:
        return first, {"groups": [], "measures": [], "chosen": -1, "metric": SELECT_METRIC}
    todo = [(exp, g[0].gait) for g in groups]
    if workers > 1 and len(todo) > 1:
        from ..execution import executor, gather

        with executor(min(workers, len(todo))) as pool:
            got = gather(pool, [(_measure_gait, (t,)) for t in todo])
            if got.stopped:  # a measure may be missing: no choice is made from the rest
                return first, None
            measures = [got.done[i].result() for i in range(len(todo))]
    else:
        measures = [_measure_gait(t) for t in todo]
    if exp.learn_gait.select == "robust":  # ties keep the earlier seed's gait
        chosen = max(range(len(groups)), key=lambda i: (robustness_key(measures[i]), -i))
    else:
        chosen = 0
    table = {"groups": groups, "measures": measures, "chosen": chosen, "metric": SELECT_METRIC}
    return groups[chosen][0], table
