"""The report each command prints, as lines of text: the CLI prints them (and adds where the
file went), so that what a report says is computed here, beside the rest of the application
layer, and not in the terminal code."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..analysis import Gait
    from ..config import Experiment


def fal_lines(exp: Experiment, runs: list[Any]) -> list[str]:
    """train-fal's report: every further seed in a line, then the first seed's outcome."""
    import numpy as np

    cfg = exp.fal
    window = cfg.learned_window
    lines = []
    for r in runs[1:]:
        when = f"learned at trial {r.learned_at}" if r.learned_at else "not learned"
        if r.interrupted:
            when = f"stopped after {r.trials} trials, {when}"
        lines.append(
            f"seed {r.seed}: {when}, last {min(window, r.trials)} trials mean steps "
            f"{np.mean(r.steps[-window:]):.1f}"
        )
    run = runs[0]
    learned = (
        f"walking learned at trial {run.learned_at}"
        if run.learned_at
        else (
            f"walking not learned in {run.trials} trials (criterion: {cfg.learned_success:.0%} "
            f"of {window} consecutive trials walk {cfg.steps_per_trial} steps)"
        )
    )
    lines.append(
        f"{learned}; last {window} trials: mean return {np.mean(run.returns[-window:]):.3f}, "
        f"mean steps {np.mean(run.steps[-window:]):.1f} (the paper: within 100 trials)"
    )
    return lines


def training_floors(exp: Experiment) -> str:
    """The floors train-fal trains on, in words: they come from ``fal.kind``, ``fal.low``,
    ``fal.high`` and ``fal.floors``, whatever the experiment's ``terrain:`` says."""
    cfg = exp.fal
    span = f"{cfg.kind} {100 * cfg.low:+g}…{100 * cfg.high:+g} cm"
    if cfg.floors == "fixed":
        return f"training on one {span} floor (seed {cfg.fixed_floor_seed}) every trial"
    return f"training on a fresh {span} floor every trial"


def evaluation_lines(table: dict, attrs: dict[str, Any]) -> list[str]:
    """evaluate's table: which floors, then a line per floor range and controller."""
    lines = [
        f"held-out floors: seeds {attrs['floor_seeds']} (training floors are below 1e9); "
        f"success = {attrs['steps_required']} steps",
        f"{'floor':22s} {'controller':10s} {'success':>8s} {'mean steps (95% CI)':>22s} "
        f"{'speed':>7s} {'CoT':>6s}  failures",
    ]
    for rng_name, controllers in table.items():
        for cname, r in controllers.items():
            lo, hi = r["mean_steps_ci"]
            fails = ", ".join(
                f"{k} {v}"
                for k, v in sorted(r["failure_counts"].items(), key=lambda kv: -kv[1])[:3]
            )
            lines.append(
                f"{rng_name:22s} {cname:10s} {r['success_rate']:8.1%} "
                f"{r['mean_steps']:8.2f} ({lo:5.2f}–{hi:5.2f}) {r['speed']:7.3f} "
                f"{r['cost_of_transport']:6.3f}  {fails}"
            )
    return lines


def robustness_lines(path: Path) -> list[str]:
    """analyze's report of the file it wrote: a line per controller, one per first-passage
    range, the bounds."""
    from .. import results
    from ..walker.terrain import FloorRange

    rb = results.read_robustness(path)
    a = rb["attrs"]
    lines: list[str] = []
    lines.append(
        f"floors: {a['floors']}; first passage over {a['walks']} walks of at most "
        f"{a['max_steps']} steps; single steps walked for {a['step_steps']} steps"
    )
    lines.append(f"{'controller':10s} {'GSN (s/m)':>10s} {'step down':>10s} {'step up':>8s}")
    for cname, c in rb["controllers"].items():
        lines.append(
            f"{cname:10s} {c['gait_sensitivity_norm']:10.2f} "
            f"{100 * c['largest_step_down']:8.2f}cm {100 * c['largest_step_up']:6.2f}cm"
        )
    lines.append("mean first-passage time, steps (95% CI):")
    names = list(next(iter(rb["controllers"].values()), {}).get("first_passage", {}))
    for name in names:
        cells = []
        for cname, c in rb["controllers"].items():
            p = c["first_passage"].get(name)
            if p is not None:
                lo, hi = p["mean_ci"]
                cells.append(f"{cname} {p['mean']:.1f} ({lo:.1f}–{hi:.1f})")
        lines.append(f"  {FloorRange.from_name(name).label:24s} " + "; ".join(cells))
    b = rb["bounds"]
    if b:
        n = b["floors"]
        lines.append(
            f"bounds on {n} {FloorRange.from_name(b['range']).label} floors, {b['steps']} steps, "
            f"{b['offsets']} offsets: search with foresight {b['greedy_walked']}/{n}, "
            f"without {b['reactive_walked']}/{n}; trial bound (B = {b['trial_branch']}) "
            f"{b['trial_walked']}/{n} within {b['trial_budget']} trials"
        )
    return lines


def summary_line(o: dict[str, Any]) -> str:
    tail = (
        f"failure: {o['failure']} in phase {o['failure_phase']}" if o["failure"] else "no failure"
    )
    return f"{o['steps']} steps, {o['distance']:.3f} m in {o['duration']:.3f} s, {tail}"


def trials_lines(runs: list[Any], rows_of: Callable[..., Any], chosen: Any = None) -> list[str]:
    """The terminal report of a learn-gait run (one or many seeds); the gait described is
    ``chosen``'s (learn_gait.select), else the first seed's that found one."""
    rows, stats = rows_of(runs)
    lines = []
    for r in rows:
        if r["interrupted"] and not r["found"]:
            lines.append(f"seed {r['seed']}: stopped after {r['trials']} trials, no gait yet")
        elif r["found"]:
            lines.append(
                f"seed {r['seed']}: stable gait after {r['trials_to_gait']} trials, "
                f"max |λ| {r['max_multiplier']:.3f}, residual {r['residual']:.1e}"
            )
        else:
            lines.append(f"seed {r['seed']}: no gait")
    if len(rows) > 1:
        lines.append(
            f"trials to gait over {stats['seeds']} seeds: mean {stats['mean']:.0f}, median "
            f"{stats['median']:.0f}, sd {stats['std']:.0f}, range {stats['min']:.0f}–"
            f"{stats['max']:.0f}, {stats['failures']} without a gait (the paper: about 2,000)"
            + (f"; {stats['stopped']} stopped early, not counted" if stats["stopped"] else "")
        )
    best = chosen if chosen is not None else next((r for r in runs if r.gait is not None), None)
    if best is not None and best.gait is not None:
        if len(rows) > 1:
            lines.append(f"/gait holds seed {best.seed}'s gait:")
        lines.extend(gait_lines(best.gait))
    return lines


def gait_lines(g: Gait) -> list[str]:
    s = np.round(g.fixed_point, 5).tolist()
    mods = ", ".join(f"{abs(z):.4f}" for z in g.multipliers)
    return [
        f"fixed point s* = (θ1, θ3, θ̇1, θ̇3) = {s}  (residual {g.residual:.1e})",
        f"multipliers |λ| = {mods}: {'stable' if g.stable else 'UNSTABLE'}",
        f"step {g.step_length:.4f} m, period {g.step_period:.4f} s, speed {g.speed:.4f} m/s, "
        f"cost of transport {g.cost_of_transport:.3f} (net {g.cost_of_transport_net:.3f})",
        f"normal force >= {g.min_normal_force:.2f} N, friction demand <= "
        f"{g.max_friction_demand:.3f}",
    ]


def chosen_gait_lines(exp: Experiment, gaits: dict[str, Any]) -> list[str]:
    """learn-gait --seeds: a line per distinct gait, its seeds and its robustness measures,
    the chosen one marked ``*``."""
    lines = []
    for i, (group, m) in enumerate(zip(gaits["groups"], gaits["measures"], strict=True)):
        mark = "*" if i == gaits["chosen"] else " "
        lines.append(
            f"{mark} gait of seeds {', '.join(str(r.seed) for r in group)}: step "
            f"{group[0].gait.step_length:.3f} m, GSN {m['gait_sensitivity_norm']:.1f} s/m, "
            f"step down {100 * m['largest_step_down']:.1f} cm, up "
            f"{100 * m['largest_step_up']:.1f} cm, search with foresight "
            f"{m['validation_walked']:.0f}/{exp.analyze.bound_floors} validation floors"
        )
    return lines


def description_lines(d: dict[str, Any]) -> list[str]:
    """show's text: provenance, then each group's attributes and datasets."""
    prov = d["provenance"]
    lines = [
        f"{d['file']}: {prov.get('kind', '?')} result",
        f"  pdwctl {prov.get('pdwctl_version', '?')}, commit {prov.get('source_commit', '-')}, "
        f"{_seeds_of(prov)}, created {prov.get('created', '?')}",
        f"  command: {prov.get('command', '?')}",
    ]
    for name, group in sorted(d["groups"].items()):
        if not name:
            continue
        lines.append(f"/{name}")
        for key, value in group["attributes"].items():
            lines.append(
                f"  {key} = {value:.6g}" if isinstance(value, float) else f"  {key} = {value}"
            )
        for key, ds in group["datasets"].items():
            units = ds.get("units", ds.get("column_units"))
            shown = f" [{units}]" if units is not None else ""
            lines.append(f"  {key} {tuple(ds['shape'])} {ds['dtype']}{shown}")
    yaml_lines = d["config_yaml"].count("\n")
    lines.append(f"experiment: {yaml_lines} lines of YAML (--config FILE writes it)")
    return lines


def _seeds_of(prov: dict[str, Any]) -> str:
    """``seed 3``, or a file of several runs' ``seeds 0–9`` (``seeds 0, 2, 5``)."""
    seeds = prov.get("seeds")
    if not seeds or len(seeds) < 2:
        return f"seed {prov.get('seed', '?')}"
    if list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"seeds {seeds[0]}–{seeds[-1]}"
    return "seeds " + ", ".join(str(s) for s in seeds)
