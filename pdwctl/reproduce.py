"""``pdwctl reproduce``: the paper's pipeline through the sweep runner, and REPORT.md.

learn-gait over seeds → the first seed's gait is the target → train-fal over seeds → the
first policy is evaluated on held-out floors; then every claim of the paper beside ours.
"""

from __future__ import annotations

import datetime as dt
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import __version__, bundled, files, results
from .errors import RunsFailedError
from .execution import StoppedError, gather
from .sweep import Outcome, run_sweep

FULL = {
    "gait_seeds": 10,
    "fal_seeds": 5,
    "floors": 200,
    "fal_trials": 100,
    "gait_trials": 10000,
    "moderate_trials": 400,
    "bound_floors": 20,  # per range, for the search bounds (a depth-first search takes seconds)
    "fixed_floors": 10,
    "through_seeds": 5,  # train-fal seeds of each stage-2 row through the two target gaits
    "perceptive_floors": 50,  # held-out floors of the perceptive option (0: left out)
    "analyze": {},  # analyze's own defaults: 200 walks of 1,000 steps, 10 bound floors
}
QUICK = {
    "gait_seeds": 3,
    "fal_seeds": 2,
    "floors": 20,
    "fal_trials": 30,
    "gait_trials": 10000,
    "moderate_trials": 100,
    "bound_floors": 2,
    "fixed_floors": 1,
    "through_seeds": 1,
    "perceptive_floors": 0,
    "analyze": {
        "walks": 10,
        "max_steps": 50,
        "bound_floors": 2,
        "step_steps": 8,
        "trial_budget": 20,
        "ranges": [["steps", -0.04, 0.02]],
    },
}
# the search bounds' floor ranges; the fixed-floor claim takes its floors from the second
BOUND_RANGES = (
    ("steps", -0.01, 0.01),
    ("steps", -0.04, 0.02),
    ("uniform", -0.01, 0.01),
    ("uniform", -0.04, 0.02),
)
PAPER_FLOOR = ("steps", -0.04, 0.02)
STEPS_1CM = ("steps", -0.01, 0.01)
FRESH_FLOORS = (PAPER_FLOOR, STEPS_1CM)  # the fresh-floor rows through the target gaits
PERCEPTIVE = {"variant": "focused", "inputs": "state_and_foothold"}  # fal.inputs, beyond
MODERATE_RANGE = ("uniform", -0.01, 0.01)
MODERATE = "uniform_-0.01_0.01"


def _all(
    executor: Executor,
    fn: Callable[..., Any],
    arglist: list[tuple],
    each: Callable[[], None] | None = None,
) -> list[Any]:
    """``fn(*args)`` for every args on the executor under the interrupt contract
    (execution.gather), in order; ``each`` hears each one end. StoppedError when a stop signal
    cut it short."""
    got = gather(executor, [(fn, a) for a in arglist], (lambda i, f: each()) if each else None)
    if got.stopped:
        raise StoppedError
    return [got.done[i].result() for i in range(len(arglist))]


def _checked(stage: str, outcomes: list[Outcome]) -> list[Outcome]:
    """A stage's outcomes, or the first failure as an error; StoppedError when a stop signal cut
    the stage short (its summary is written, its finished runs kept)."""
    if any(o.status in ("interrupted", "not started") for o in outcomes):
        raise StoppedError
    failed = [o for o in outcomes if o.status == "failed"]
    if failed:
        raise RunsFailedError(f"{stage} run {failed[0].run.slug} failed: {failed[0].error}")
    return outcomes


def _sweep(
    path: Path, name: str, experiment: Path, command: str, axes: dict, **inputs: str
) -> Path:
    """A sweep file; its paths relative to its own folder, as a sweep resolves them."""
    here = path.parent.resolve()
    paths = {k: os.path.relpath(Path(v).resolve(), here) for k, v in inputs.items()}
    spec = {
        "name": name,
        "experiment": os.path.relpath(experiment.resolve(), here),
        "command": command,
        "axes": axes,
        **paths,
    }
    path.write_text(yaml.safe_dump(spec))
    return path


def _stage(
    outdir: Path,
    command: str,
    base: Path,
    executor: Executor,
    axes: dict,
    folder_name: str | None = None,
    **inputs: str,
) -> list[Path]:
    """One sweep of the pipeline; the result files of its runs, in run order."""
    folder = outdir / (folder_name or command)
    folder.mkdir(parents=True, exist_ok=True)
    spec = _sweep(folder / "sweep.yaml", command, base, command, axes, **inputs)
    total = int(np.prod([len(v) for v in axes.values()]))
    done, start = [0], time.monotonic()

    def one_more(_outcome: object) -> None:
        done[0] += 1
        left = time_left(time.monotonic() - start, done[0], total)
        _tell(f"{folder.name}: {done[0]}/{total} runs{left}")

    _tell(f"{folder.name}: {total} runs ({command})")
    outcomes = _checked(command, run_sweep(spec, folder, executor, one_more))
    return [folder / "runs" / f"{o.run.slug}.h5" for o in outcomes]


_listeners: list[Callable[[str], None]] = []  # reproduce(on_progress=...) for its duration


def time_left(elapsed: float, done: int, total: int) -> str:
    """``, about 2 min 10 s left`` for a stage whose ``done`` of ``total`` runs took
    ``elapsed`` seconds, at that pace; nothing once every run is done."""
    if done <= 0 or done >= total:
        return ""
    left = round(elapsed / done * (total - done))
    if left < 60:
        return f", about {left} s left"
    return f", about {left // 60} min {left % 60:02d} s left"


def _tell(text: str) -> None:
    for listener in _listeners:
        listener(text)


def reproduce(
    outdir: Path,
    executor: Executor,
    quick: bool = False,
    on_progress: Callable[[str], None] | None = None,
) -> Path:
    """Run the pipeline into ``outdir`` and write ``outdir/REPORT.md``; returns its path.
    ``on_progress`` hears a line as each stage starts and as each of its runs ends."""
    if on_progress is not None:
        _listeners.append(on_progress)
    try:
        return _reproduce(outdir, executor, quick)
    finally:
        if on_progress is not None:
            _listeners.remove(on_progress)


def _reproduce(outdir: Path, executor: Executor, quick: bool) -> Path:
    size = QUICK if quick else FULL
    t0 = time.monotonic()
    outdir.mkdir(parents=True, exist_ok=True)
    exp = yaml.safe_load(bundled.experiment("paper-flat").read_text(encoding="utf-8"))
    exp["learn_gait"] = {"trials": size["gait_trials"]}
    exp["fal"] = {"trials": size["fal_trials"], "variant": "paper"}  # the paper's rows
    exp["evaluate"] = {"terrains": size["floors"]}
    exp["analyze"] = size["analyze"]
    base = outdir / "experiment.yaml"
    base.write_text(yaml.safe_dump(exp, sort_keys=False))
    gait_files = _stage(
        outdir, "learn-gait", base, executor, {"seed": list(range(size["gait_seeds"]))}
    )
    found = [f for f in gait_files if _has(f, "gait")]
    if not found:
        raise RunsFailedError("no learn-gait seed found a gait: nothing to train FAL on")
    target = found[0]
    fal_files = _stage(
        outdir,
        "train-fal",
        base,
        executor,
        {"seed": list(range(size["fal_seeds"]))},
        gait=str(target),
    )
    eval_file = _stage(outdir, "evaluate", base, executor, {"seed": [0]}, policy=str(fal_files[0]))[
        0
    ]
    paper_exp = yaml.safe_load(base.read_text(encoding="utf-8"))
    paper_exp["evaluate"] = {"terrains": size["floors"], "ranges": [list(PAPER_FLOOR)]}
    paper_base = outdir / "experiment-paper.yaml"
    paper_base.write_text(yaml.safe_dump(paper_exp, sort_keys=False))
    paper_evals = _evaluate_each(outdir, paper_base, executor, fal_files, "paper")
    steps_1cm = _steps_1cm(outdir, executor, size, base, target)
    moderate = _moderate(outdir, executor, size, target)
    bounds = _bounds(base, executor, size, target)
    fixed = _fixed(outdir, base, executor, size, target, bounds)
    through = _through_gaits(outdir, base, executor, size, found, target)
    figures = _figures(outdir, target, fal_files, eval_file)
    report = outdir / "REPORT.md"
    text = _report(
        gait_files, target, fal_files, eval_file, moderate, figures, time.monotonic() - t0, quick
    )
    text += _gaits_section(through, size)
    text += _fresh_section(paper_evals, steps_1cm, bounds)
    text += _bounds_section(bounds, fixed, size)
    files.atomic_write(report, text.encode("utf-8"))
    return report


def _moderate(outdir: Path, executor: Executor, size: dict, target: Path) -> list[Path]:
    """Beyond the paper: FAL where it can work (experiments/fal-moderate.yaml, ±1 cm floors),
    every seed evaluated on held-out ±1 cm floors."""
    exp = yaml.safe_load(bundled.experiment("fal-moderate").read_text(encoding="utf-8"))
    exp["fal"]["trials"] = size["moderate_trials"]
    return _train_and_evaluate(outdir, executor, size, target, exp, "moderate", MODERATE_RANGE)


def _steps_1cm(outdir: Path, executor: Executor, size: dict, base: Path, target: Path) -> list:
    """The issue's second fresh-floor claim: FAL trained as the paper's (100 trials) but on
    fresh `steps` ±1 cm floors, every seed evaluated on held-out `steps` ±1 cm floors."""
    exp = yaml.safe_load(base.read_text(encoding="utf-8"))
    low, high = STEPS_1CM[1:]
    exp["fal"] = {**exp.get("fal", {}), "kind": "steps", "low": low, "high": high}
    return _train_and_evaluate(outdir, executor, size, target, exp, "steps-1cm", STEPS_1CM)


def _train_and_evaluate(
    outdir: Path,
    executor: Executor,
    size: dict,
    target: Path,
    exp: dict,
    folder: str,
    floor: tuple[str, float, float],
) -> list[Path]:
    """train-fal over the seeds with ``exp``, then each seed's policy evaluated on ``floor``."""
    exp["evaluate"] = {"terrains": size["floors"], "ranges": [list(floor)]}
    base = outdir / f"experiment-{folder}.yaml"
    base.write_text(yaml.safe_dump(exp, sort_keys=False))
    seeds = {"seed": list(range(size["fal_seeds"]))}
    policies = _stage(
        outdir, "train-fal", base, executor, seeds, f"{folder}/train-fal", gait=str(target)
    )
    return _evaluate_each(outdir, base, executor, policies, folder)


def _evaluate_each(
    outdir: Path, base: Path, executor: Executor, policies: list[Path], folder: str
) -> list[Path]:
    """Each policy evaluated with ``base`` (its ranges and floors), in ``folder``."""
    return [
        _stage(
            outdir,
            "evaluate",
            base,
            executor,
            {"seed": [0]},
            f"{folder}/evaluate-{p.stem}",
            policy=str(p),
        )[0]
        for p in policies
    ]


def _per_seed(files: list[Path], floor: str) -> tuple[list[float], list[float], int]:
    """Each evaluation's FAL and open-loop success rates on ``floor``, and its floor count."""
    fal, open_loop, n = [], [], 0
    for f in files:
        row = results.read_evaluation(f)[0][floor]
        fal.append(float(row["fal"]["success_rate"]))
        open_loop.append(float(row["open_loop"]["success_rate"]))
        n = int(row["fal"]["steps"].shape[0])
    return fal, open_loop, n


def bound_task(exp_yaml: str, gait_file: str, kind: str, low: float, high: float, k: int) -> dict:
    """The three searches of pdwctl/search.py on held-out floor k of one range (a pool task)."""
    from .config import parse_experiment
    from .evaluate import held_out_floors
    from .policy.target import target_from
    from .search import StepSearch

    exp = parse_experiment(exp_yaml, "reproduce")
    search = StepSearch(exp, target_from(results.read_gait(gait_file)))
    n = exp.evaluate.steps
    floor = held_out_floors(kind, low, high, 0, k + 1)[k]
    h = floor.footholds(n)
    dfs = search.depth_first(h, n)
    blind = search.without_foresight(h, n, kind, low, high, np.random.default_rng(k))
    return {
        "seed": floor.seed,
        "greedy": search.greedy(h, n).walked,
        "per_output": search.greedy_per_output(h, n).walked,
        "depth_first": dfs.walked,
        "without_foresight": blind.walked,
    }


def _bounds(base: Path, executor: Executor, size: dict, target: Path) -> dict[tuple, list[dict]]:
    """The search bounds on the first held-out floors of every range in BOUND_RANGES."""
    exp_yaml = base.read_text(encoding="utf-8")
    keys = [(r, k) for r in BOUND_RANGES for k in range(size["bound_floors"])]
    out: dict[tuple, list[dict]] = {r: [] for r in BOUND_RANGES}
    _tell(f"search bounds: {len(keys)} floors")
    done = [0]

    def one_more() -> None:
        done[0] += 1
        _tell(f"search bounds: {done[0]}/{len(keys)} floors")

    args = [(exp_yaml, str(target), *r, k) for r, k in keys]
    for (r, _), res in zip(keys, _all(executor, bound_task, args, one_more), strict=True):
        out[r].append(res)
    return out


def _fixed(
    outdir: Path, base: Path, executor: Executor, size: dict, target: Path, bounds: dict
) -> list[Path]:
    """The paper's claim read as one fixed floor learned over and over (fal.floors fixed):
    on the first held-out `steps` −4/+2 cm floors that the depth-first search walks, every FAL
    seed trains on that floor alone; its /trajectory is the greedy walk of that floor."""
    seeds = [b["seed"] for b in bounds[PAPER_FLOOR] if b["depth_first"]][: size["fixed_floors"]]
    if not seeds:
        return []
    exp = yaml.safe_load(base.read_text(encoding="utf-8"))
    exp["fal"] = {**exp.get("fal", {}), "floors": "fixed"}
    fixed_base = outdir / "experiment-fixed.yaml"
    fixed_base.write_text(yaml.safe_dump(exp, sort_keys=False))
    axes = {"fal.fixed_floor_seed": seeds, "seed": list(range(size["fal_seeds"]))}
    return _stage(
        outdir, "train-fal", fixed_base, executor, axes, "fixed/train-fal", gait=str(target)
    )


def _fresh_section(paper: list[Path], steps_1cm: list[Path], bounds: dict) -> str:
    """REPORT.md's per-seed fresh-floor claims, each beside open loop and the search bounds."""
    from .walker.terrain import FloorRange

    lines = [
        "",
        "## Fresh floors, every seed (`fal.floors: fresh`)",
        "",
        "Each train-fal seed's policy on held-out floors it never saw, beside open loop on the "
        "same floors, and what a search over FAL's action set walks on the first held-out "
        "floors of the range (next section). The bar set for it: FAL beats open loop by at "
        "least 20 points on every seed.",
        "",
        "| floor | trained on | FAL, per seed | open loop | seeds ≥ open loop + 20 points "
        "| search with foresight (greedy / depth first) | without foresight |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for evaluations, floor, trained in (
        (paper, PAPER_FLOOR, "`steps` −4/+2 cm, 100 trials"),
        (steps_1cm, STEPS_1CM, "`steps` ±1 cm, 100 trials"),
    ):
        fal, open_loop, n = _per_seed(evaluations, FloorRange(*floor).name)
        beat = sum(f >= o + 0.2 for f, o in zip(fal, open_loop, strict=True))
        b = bounds.get(floor, [])
        greedy, dfs, blind = (
            f"{sum(r[k] for r in b)}/{len(b)}"
            for k in ("greedy", "depth_first", "without_foresight")
        )
        lines.append(
            f"| {FloorRange(*floor).label} ({n} floors) | {trained} | "
            + ", ".join(f"{r:.0%}" for r in fal)
            + f" | {np.mean(open_loop):.0%} | {beat}/{len(fal)} | "
            f"{greedy} / {dfs} | {blind} |"
        )
    return "\n".join(lines) + "\n"


def _bounds_section(bounds: dict, fixed: list[Path], size: dict) -> str:
    """REPORT.md's part on the search bounds and the fixed-floor claim."""
    from .walker.terrain import FloorRange

    lines = [
        "",
        "## What any controller over FAL's action set could walk (search bounds)",
        "",
        f"pdwctl/search.py on the first {size['bound_floors']} held-out floors of each range, "
        "around the target gait, 20 steps: with foresight of the floor (greedy, depth first "
        "with 4 children and 15,000 step simulations, and greedy choosing each output on its "
        "own with the other two at zero, as FAL's three learners and eq. 17 see them), and "
        "without it (the offset whose step succeeds on most of 6 sampled next footholds).",
        "",
        "| floor | greedy, foresight | depth first, foresight | greedy per output, foresight "
        "| without foresight |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r, rows in bounds.items():
        name = FloorRange(*r).name
        cells = [
            f"{sum(b[k] for b in rows)}/{len(rows)}"
            for k in ("greedy", "depth_first", "per_output", "without_foresight")
        ]
        lines.append(f"| {FloorRange.from_name(name).label} | " + " | ".join(cells) + " |")
    lines += ["", "## The paper's claim on one fixed floor (`fal.floors: fixed`)", ""]
    if not fixed:
        lines.append("No held-out floor that the depth-first search walks: nothing to train on.")
        return "\n".join(lines) + "\n"
    per_floor: dict[int, list[tuple[int, int]]] = {}
    for f in fixed:
        walk = results.read_trajectory(f, data=False)
        cfg = yaml.safe_load(walk["config_yaml"])["fal"]
        walked = int(walk["attrs"]["steps"]) >= cfg["steps_per_trial"]
        learned_at = int(results.read_learning_curve(f)["attrs"]["learned_at"])
        per_floor.setdefault(cfg["fixed_floor_seed"], []).append((walked, learned_at))
    lines += [
        "Floors: the first held-out `steps` −4/+2 cm floors (seeds from 1,000,000,000 on) that "
        f"the depth-first search walks; {size['fal_seeds']} FAL seeds each, "
        f"{size['fal_trials']} trials on that floor alone. The paper: learned within 100 trials.",
        "",
        f"| floor seed | seeds whose greedy policy walks its {cfg['steps_per_trial']} steps "
        f"| learned at ({learned_criterion(cfg)}) |",
        "| --- | --- | --- |",
    ]
    for seed, runs in per_floor.items():
        at = [a for _, a in runs if a > 0]
        lines.append(
            f"| {seed} | {sum(w for w, _ in runs)}/{len(runs)} | "
            + (f"mean {np.mean(at):.0f} ({len(at)} seeds)" if at else "never")
            + " |"
        )
    return "\n".join(lines) + "\n"


# --- Stage 2 through the target gait (issue 30): the first gait and the robust one, each with
# its robustness, the paper's FAL and the focused variant on fixed and fresh floors


def measure_task(exp_yaml: str, gait_file: str) -> dict[str, float]:
    """A gait's measures on validation floors, for learn_gait.select 'robust' (a pool task)."""
    from .config import parse_experiment
    from .policy.target import target_from
    from .robustness import gait_measures

    exp = parse_experiment(exp_yaml, "reproduce")
    return gait_measures(exp, target_from(results.read_gait(gait_file)))


def robustness_task(exp_yaml: str, gait_file: str, policy_file: str | None, job: tuple) -> tuple:
    """One job of robustness.jobs (a pool task)."""
    from .config import parse_experiment
    from .policy.target import target_from
    from .robustness import run_job

    exp = parse_experiment(exp_yaml, "reproduce")
    fal = results.read_fal(policy_file) if policy_file else None
    target = target_from(fal["gait"] if fal else results.read_gait(gait_file))
    return run_job(exp, target, fal, job)


def _distinct(found: list[Path]) -> list[list[Path]]:
    """The gait files grouped by gait (the same actions, fixed points within 1e-6)."""
    from .robustness import same_gait

    groups: list[list[Path]] = []
    for f in found:
        g = results.read_gait(f)
        group = next((x for x in groups if same_gait(results.read_gait(x[0]), g)), None)
        if group is None:
            groups.append([f])
        else:
            group.append(f)
    return groups


def _analyze(executor: Executor, exp_yaml: str, gait: Path, out: Path) -> dict:
    """pdwctl analyze of a gait file through the executor; /robustness written to ``out``."""
    from .app.core import write_robustness_file
    from .config import parse_experiment
    from .policy.target import target_from
    from .robustness import assemble, jobs

    exp = parse_experiment(exp_yaml, "reproduce")
    names = ["open_loop", "baseline"]
    todo = jobs(exp, names)
    done = dict(_all(executor, robustness_task, [(exp_yaml, str(gait), None, j) for j in todo]))
    table = assemble(exp, names, done)
    target = target_from(results.read_gait(gait))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_robustness_file(out, exp, target, table, 0, gait.name)
    return table


def _passage(executor: Executor, base: Path, gait: Path, policy: Path, floor: tuple) -> Any:
    """The policy's mean first-passage time on ``floor`` (analyze's walks and cap)."""
    from .config import apply_overrides, parse_experiment
    from .robustness import PASSAGE_CHUNK, first_passage
    from .walker.terrain import FloorRange

    exp = apply_overrides(
        parse_experiment(base.read_text(encoding="utf-8"), str(base)),
        {"analyze.ranges": [list(floor)]},
    )
    exp_yaml, cfg, name = exp.to_yaml(), exp.analyze, FloorRange(*floor).name
    chunks = [(lo, min(cfg.walks, lo + PASSAGE_CHUNK)) for lo in range(0, cfg.walks, PASSAGE_CHUNK)]
    parts = [(exp_yaml, str(gait), str(policy), ("passage", "fal", name, *c)) for c in chunks]
    got = [res[1] for res in _all(executor, robustness_task, parts)]
    steps, fell = np.concatenate([g[0] for g in got]), np.concatenate([g[1] for g in got])
    return first_passage(steps, fell, cfg.max_steps)


def _through_gaits(
    outdir: Path, base: Path, executor: Executor, size: dict, found: list[Path], first: Path
) -> dict:
    """learn_gait.select 'robust' over the seeds' gaits, then for the first and the robust
    gait: analyze, the fixed floors (trial bound, focused, paper) and fresh floors (focused
    and paper on the paper's floor and ±1 cm, with the first-passage time on the first)."""
    from .config import parse_experiment
    from .robustness import robustness_key

    exp_yaml = base.read_text(encoding="utf-8")
    groups = _distinct(found)
    _tell(f"robust gait: measuring {len(groups)} distinct gaits on validation floors")
    measures = _all(executor, measure_task, [(exp_yaml, str(g[0])) for g in groups])
    chosen = max(range(len(groups)), key=lambda i: (robustness_key(measures[i]), -i))
    robust = groups[chosen][0]
    out: dict[str, Any] = {"groups": groups, "measures": measures, "chosen": chosen, "gaits": {}}
    resolved = parse_experiment(exp_yaml, str(base)).analyze
    out["validation_floors"], out["trial_budget"] = resolved.bound_floors, resolved.trial_budget
    for label, gait in (("first", first), ("robust", robust)):
        _tell(f"analyze: the {label} gait ({gait.stem})")
        table = _analyze(executor, exp_yaml, gait, outdir / "analyze" / f"{label}-robustness.h5")
        entry: dict[str, Any] = {"file": gait, "analyze": table}
        entry["fixed"] = _fixed_through(outdir, base, executor, size, gait, label, table)
        entry["fresh"] = _fresh_through(outdir, base, executor, size, gait, label)
        out["gaits"][label] = entry
    return out


def _fixed_through(
    outdir: Path, base: Path, executor: Executor, size: dict, gait: Path, label: str, table: dict
) -> dict:
    """On the analyze bound floors that the greedy search with foresight walks (at most
    size['fixed_floors']): the trial bound, and train-fal of both variants on each floor."""
    from .evaluate import held_out_seed

    exp = yaml.safe_load(base.read_text(encoding="utf-8"))
    seed0 = int(exp.get("analyze", {}).get("seed", 0))
    bounds = table["bounds"] or []
    walkable = [k for k, b in enumerate(bounds) if b["greedy"].walked][: size["fixed_floors"]]
    floors = [held_out_seed(seed0, k) for k in walkable]
    out: dict[str, Any] = {"floors": floors, "trial": [bounds[k]["trial"] for k in walkable]}
    if not floors:
        return out
    for variant, extra in (
        ("focused", {"rule_bases": "per_phase_and_step"}),
        ("paper", {}),
    ):
        e = yaml.safe_load(base.read_text(encoding="utf-8"))
        e["fal"] = {**e.get("fal", {}), "variant": variant, "floors": "fixed", **extra}
        path = outdir / f"experiment-{label}-fixed-{variant}.yaml"
        path.write_text(yaml.safe_dump(e, sort_keys=False))
        axes = {"fal.fixed_floor_seed": floors, "seed": list(range(size["through_seeds"]))}
        folder = f"{label}-gait/fixed-{variant}/train-fal"
        out[variant] = _stage(outdir, "train-fal", path, executor, axes, folder, gait=str(gait))
    return out


def _fresh_through(
    outdir: Path, base: Path, executor: Executor, size: dict, gait: Path, label: str
) -> dict:
    """Both variants trained on fresh floors of the paper's range and of `steps` ±1 cm,
    each seed evaluated on held-out floors of that range; the first-passage time of each
    paper-range policy. Around the robust gait also the perceptive option on the paper's
    range, on size['perceptive_floors'] floors (its prior takes 147 step simulations at
    every heel strike, too slow for the first-passage walks)."""
    from .walker.terrain import FloorRange

    rows = [(v, {"variant": v}, floor) for v in ("focused", "paper") for floor in FRESH_FLOORS]
    if label == "robust" and size["perceptive_floors"]:
        rows.append(("perceptive", PERCEPTIVE, PAPER_FLOOR))
    out: dict[str, Any] = {}
    for variant, fal, floor in rows:
        e = yaml.safe_load(base.read_text(encoding="utf-8"))
        e["fal"] = {**e.get("fal", {}), **fal, "kind": floor[0], "low": floor[1], "high": floor[2]}
        name = f"{label}-gait-fresh-{variant}-{FloorRange(*floor).name}"
        perceptive = variant == "perceptive"
        run_size = {
            **size,
            "fal_seeds": size["through_seeds"],
            "floors": size["perceptive_floors"] if perceptive else size["floors"],
        }
        evals = _train_and_evaluate(outdir, executor, run_size, gait, e, name, floor)
        policies = sorted((outdir / name / "train-fal" / "runs").glob("*.h5"))
        passage = (
            [
                _passage(executor, outdir / f"experiment-{name}.yaml", gait, p, floor)
                for p in policies
            ]
            if floor == PAPER_FLOOR and not perceptive
            else []
        )
        out[variant, floor] = {"evals": evals, "passage": passage}
    return out


def _gaits_section(through: dict, size: dict) -> str:
    """REPORT.md's stage 2 through the target gait: both gaits, both variants, every bound."""
    from .walker.terrain import FloorRange

    lines = [
        "",
        "## Stage 2 through the target gait: the paper's first gait and the robust one",
        "",
        "`learn_gait.select: robust` over the seeds' distinct gaits, each measured on "
        f"{through['validation_floors']} validation floors (never held-out ones): "
        "walks of the greedy search with foresight, then its mean steps, then the largest "
        "single step down.",
        "",
        "| gait of seeds | step | GSN (s/m) | step down / up | search with foresight, validation |",
        "| --- | --- | --- | --- | --- |",
    ]
    for i, (group, m) in enumerate(zip(through["groups"], through["measures"], strict=True)):
        g = results.read_gait_figures(group[0])
        seeds = ", ".join(str(results.root_attrs(f)["seed"]) for f in group)
        mark = " (**robust**)" if i == through["chosen"] else ""
        lines.append(
            f"| seeds {seeds}{mark} | {g['step_length']:.3f} m | "
            f"{m['gait_sensitivity_norm']:.1f} | "
            f"{100 * m['largest_step_down']:.1f} / {100 * m['largest_step_up']:.1f} cm | "
            f"{m['validation_walked']:.0f} |"
        )
    for label, entry in through["gaits"].items():
        a = entry["analyze"]
        seed = results.root_attrs(entry["file"])["seed"]
        lines += ["", f"### The {label} gait (learn-gait seed {seed})", ""]
        lines += [
            "| controller | GSN (s/m) | step down / up | mean first-passage time, steps "
            "(95 % CI) |",
            "| --- | --- | --- | --- |",
        ]
        for cname, c in a["controllers"].items():
            sen = c["sensitivity"]
            gsn = f"{sen.norm:.1f}" if sen is not None else "—"
            mfpt = "; ".join(
                f"{FloorRange.from_name(r).label} {fp.mean:.1f} ({fp.ci[0]:.1f}–{fp.ci[1]:.1f})"
                for r, (fp, _, _) in c["passage"].items()
            )
            lines.append(
                f"| {cname} | {gsn} | {100 * c['step_down']:.1f} / {100 * c['step_up']:.1f} cm "
                f"| {mfpt} |"
            )
        b = a["bounds"] or []
        n = len(b)
        budget = through["trial_budget"]
        lines += [
            "",
            f"Bounds on the first {n} held-out `steps` −4/+2 cm floors: search with foresight "
            f"{sum(x['greedy'].walked for x in b)}/{n}, without foresight "
            f"{sum(x['reactive'].walked for x in b)}/{n}, trial bound (ideal model-free "
            f"learner, B = 12, {budget} trials) {sum(x['trial'].walked for x in b)}/{n}.",
        ]
        fx = entry["fixed"]
        if fx["floors"]:
            lines += [
                "",
                f"**Fixed floors** (the paper's claim): the floors among those that the search "
                f"with foresight walks; {size['through_seeds']} seeds, {size['fal_trials']} "
                "trials each; a seed counts when its greedy walk walks the floor's 20 steps. "
                "The focused variant has one rule base per step of the floor; it draws nothing "
                "at random, so its seeds agree.",
                "",
                "| floor seed | trial bound | focused: seeds walking | paper: seeds walking |",
                "| --- | --- | --- | --- |",
            ]
            k = size["through_seeds"]
            need = -(-4 * k // 5)
            tallies = {"focused": 0, "paper": 0}
            for i, (floor, tb) in enumerate(zip(fx["floors"], fx["trial"], strict=True)):
                cells = []
                for variant in ("focused", "paper"):
                    runs = fx[variant][i * k : (i + 1) * k]
                    walked = sum(_walked(f) for f in runs)
                    tallies[variant] += walked >= need
                    cells.append(f"{walked}/{len(runs)}")
                bound = f"{tb.trials} trials" if tb.walked else f"not in {tb.trials}"
                lines.append(f"| {floor} | {bound} | {cells[0]} | {cells[1]} |")
            nf = len(fx["floors"])
            lines += [
                "",
                f"Learned on at least {need} of {k} seeds: focused "
                f"{tallies['focused']}/{nf}, paper {tallies['paper']}/{nf}; the trial bound "
                f"walks {sum(t.walked for t in fx['trial'])}/{nf} within {budget} trials.",
            ]
        lines += [
            "",
            f"**Fresh floors**: each seed's policy ({size['fal_trials']} trials) on "
            f"{size['floors']} held-out floors of the range it was trained on, beside open "
            "loop on the same floors; the mean first-passage time over analyze's walks."
            + (
                f" The perceptive option (`fal.inputs: state_and_foothold`, beyond the paper: "
                f"the next foothold's rise as one more input, the prior taken on the floor "
                f"seen) on {size['perceptive_floors']} held-out floors; its bound is the "
                "search with foresight above."
                if any(v == "perceptive" for v, _ in entry["fresh"])
                else ""
            ),
            "",
            "| variant | floor | success per seed | open loop | seeds ≥ open loop + 20 points "
            "| mean first-passage time per seed (open loop) |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        ol_mfpt = a["controllers"]["open_loop"]["passage"].get(FloorRange(*PAPER_FLOOR).name)
        for (variant, floor), res in entry["fresh"].items():
            fal, open_loop, _ = _per_seed(res["evals"], FloorRange(*floor).name)
            beat = sum(f >= o + 0.2 for f, o in zip(fal, open_loop, strict=True))
            mfpt = (
                ", ".join(f"{fp.mean:.1f}" for fp in res["passage"])
                + (f" ({ol_mfpt[0].mean:.1f})" if ol_mfpt else "")
                if res["passage"]
                else "—"
            )
            shown = "focused, perceptive" if variant == "perceptive" else variant
            lines.append(
                f"| {shown} | {FloorRange(*floor).label} | "
                + ", ".join(f"{r:.0%}" for r in fal)
                + f" | {np.mean(open_loop):.0%} | {beat}/{len(fal)} | {mfpt} |"
            )
    return "\n".join(lines) + "\n"


def _walked(policy: Path) -> bool:
    """Whether a fixed-floor policy's greedy walk (its /trajectory) walks its steps."""
    walk = results.read_trajectory(policy, data=False)
    cfg = yaml.safe_load(walk["config_yaml"])["fal"]
    return int(walk["attrs"]["steps"]) >= cfg["steps_per_trial"]


def learned_criterion(fal: dict[str, Any]) -> str:
    """When a train-fal run counts as learned, in its own settings (an experiment's ``fal``
    section): ``80 % of 20 consecutive trials walk 20 steps``."""
    share = 100 * fal["learned_success"]
    window, cap = fal["learned_window"], fal["steps_per_trial"]
    return f"{share:g} % of {window} consecutive trials walk {cap} steps"


def _fal_settings(path: Path) -> dict[str, Any]:
    """A run file's resolved ``fal`` section."""
    return yaml.safe_load(str(results.root_attrs(path)["config_yaml"]))["fal"]


def _has(path: Path, group: str) -> bool:
    return group in results.groups(path)


def _figures(outdir: Path, target: Path, fal_files: list[Path], eval_file: Path) -> dict:
    from .plots import plot_result

    figdir = outdir / "figures"
    out = {}
    for name, path in (("gait", target), ("fal", fal_files[0]), ("evaluation", eval_file)):
        for p in plot_result(path, figdir / name):
            out[f"{name}/{p.stem}"] = p.relative_to(outdir)
    return out


def _report(
    gait_files: list[Path],
    target: Path,
    fal_files: list[Path],
    eval_file: Path,
    moderate: list[Path],
    figures: dict,
    wall: float,
    quick: bool,
) -> str:
    trials, found, mults = [], 0, []
    for f in gait_files:
        t = int(results.read_learning_curve(f)["attrs"]["trials_to_gait"])
        if t > 0:
            found += 1
            trials.append(t)
            mults.append(float(np.max(np.abs(results.read_gait_figures(f)["multipliers"]))))
    g = results.read_gait_figures(target)
    learned, last_steps = [], []
    fal_cfg = _fal_settings(fal_files[0])
    for f in fal_files:
        curve = results.read_learning_curve(f)
        learned.append(int(curve["attrs"]["learned_at"]))
        last_steps.append(float(np.mean(curve["steps"][-fal_cfg["learned_window"] :])))
    ev = results.read_evaluation(eval_file)[0]
    hard = "steps_-0.04_0.02"  # the paper's floor as docs/model.md reads it
    rate = {c: float(ev[hard][c]["success_rate"]) for c in ev[hard]}
    steps = {c: float(ev[hard][c]["mean_steps"]) for c in ev[hard]}
    n_floors = int(ev[hard]["fal"]["steps"].shape[0])
    harder = "uniform_-0.04_0.02"
    rate_u = {c: float(ev[harder][c]["success_rate"]) for c in ev[harder]}
    sweep_rows = {r: {c: float(ev[r][c]["success_rate"]) for c in ev[r]} for r in ev}
    mod_fal, mod_open, mod_floors = _per_seed(moderate, MODERATE)
    size_text = str(
        yaml.safe_load(str(results.root_attrs(moderate[0])["config_yaml"]))["fal"]["trials"]
    )
    t = np.array(trials, dtype=float)
    spread = (
        f"median {np.median(t):.0f}, sd {t.std(ddof=1):.0f}, range {t.min():.0f}–{t.max():.0f}"
        if t.size > 1
        else "one seed"
    )
    learned_text = ", ".join(str(x) if x > 0 else "not learned" for x in learned)
    img = lambda key, alt: f"![{alt}]({figures[key].as_posix()})" if key in figures else ""  # noqa: E731
    commit = results.source_commit() or "not a git checkout"
    rows = [
        (
            "Q(λ) finds a stable gait on flat floor",
            "after an average of 2,000 trials",
            f"mean {t.mean():.0f} trials ({spread}); {found}/{len(gait_files)} seeds found one; "
            f"max \\|λ\\| {min(mults):.2f}–{max(mults):.2f}"
            if t.size
            else "no seed found one",
        ),
        (
            "The learned gait (Figs. 6–8)",
            "a stable walking gait; figures only",
            f"step {g['step_length']:.3f} m, period {g['step_period']:.3f} s, speed "
            f"{g['speed']:.3f} m/s, cost of transport {g['cost_of_transport']:.3f}",
        ),
        (
            "FAL learns to walk the uneven floor",
            "within 100 trials",
            f"learned at ({learned_criterion(fal_cfg)}): {learned_text}; mean steps "
            f"of the last {fal_cfg['learned_window']} trials {np.mean(last_steps):.1f}",
        ),
        (
            "Walking on the −4/+2 cm floor (Figs. 9–11), `steps`: height changes in [−4, +2] cm",
            "walks it",
            f"FAL {rate.get('fal', 0):.0%} of {n_floors} held-out floors walk 20 steps "
            f"({steps.get('fal', 0):.2f} steps on average); open loop {rate['open_loop']:.0%} "
            f"({steps['open_loop']:.2f}); baseline {rate['baseline']:.0%} "
            f"({steps['baseline']:.2f})",
        ),
        (
            "The same, `uniform`: each foothold in [−4, +2] cm (harder)",
            "—",
            f"FAL {rate_u.get('fal', 0):.0%}, open loop {rate_u['open_loop']:.0%}, baseline "
            f"{rate_u['baseline']:.0%}",
        ),
        (
            "Beyond the paper: FAL where it can work",
            "—",
            f"trained {size_text} trials on ±1 cm floors (experiments/fal-moderate.yaml), "
            f"{len(moderate)} seeds: "
            + ", ".join(f"{r:.0%}" for r in mod_fal)
            + f" of {mod_floors} held-out ±1 cm floors walk 20 steps (mean "
            f"{np.mean(mod_fal):.0%}); open loop {np.mean(mod_open):.0%}",
        ),
    ]
    lines = [
        '# Reproduction of "A Reinforcement Learning Based Dynamic Walking Control"',
        "",
        f"{'Quick (reduced) run' if quick else 'Full run'}: `pdwctl reproduce"
        f"{' --quick' if quick else ''}`, pdwctl {__version__}, commit `{commit}`, "
        f"{dt.datetime.now(dt.UTC).isoformat(timespec='seconds')}, wall time {wall:.0f} s on "
        f"this machine. Command line: `{' '.join(sys.argv)}`.",
        "",
        "| claim | the paper | pdwctl |",
        "| --- | --- | --- |",
        *[f"| {a} | {b} | {c} |" for a, b, c in rows],
        "",
        "## Success rate against floor range (held-out floors)",
        "",
        "| floor | " + " | ".join(sorted(next(iter(sweep_rows.values())))) + " |",
        "| --- |" + " --- |" * len(next(iter(sweep_rows.values()))),
        *[
            f"| {r} | " + " | ".join(f"{v[c]:.0%}" for c in sorted(v)) + " |"
            for r, v in sweep_rows.items()
        ],
        "",
        "## Figures",
        "",
        img("gait/learning_curve", "learn-gait learning curve"),
        img("gait/hip_angles", "hip angles, Fig. 6"),
        img("gait/knee_angles", "knee angles, Fig. 7"),
        img("gait/hip_phase_portrait", "hip phase portrait, Fig. 8"),
        img("fal/hip_angles", "hip angles on uneven floor, Fig. 10"),
        img("fal/learning_curve", "FAL reward, Fig. 11"),
        img("evaluation/success_by_floor", "success rate against floor range"),
        "",
    ]
    return "\n".join(lines)


def report_is_filled(text: str) -> bool:
    """Every claim row of the table has our number (its last cell is not empty)."""
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    if len(rows) < 5:
        return False
    return all(line.strip().strip("|").split("|")[-1].strip() for line in rows[1:5])
