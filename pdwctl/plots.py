"""Figures and animations of result files (matplotlib is imported only here, and lazily)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import files, results
from .config import apply_overrides
from .errors import WriteError
from .walker.terrain import FloorRange


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def physical_joints(q: np.ndarray, qd: np.ndarray, stance: np.ndarray) -> dict[str, np.ndarray]:
    """Hip and knee joint angles and rates per physical leg (the stance knee is straight)."""
    from .walker.record import joint_angle_rows

    n = q.shape[0]
    hip = np.zeros((n, 2))
    hipd = np.zeros((n, 2))
    knee = np.zeros((n, 2))
    rows = np.arange(n)
    phi, phid = joint_angle_rows(q), joint_angle_rows(qd)
    hip[rows, stance], hip[rows, 1 - stance] = phi[:, 0], phi[:, 1]
    hipd[rows, stance], hipd[rows, 1 - stance] = phid[:, 0], phid[:, 1]
    knee[rows, 1 - stance] = phi[:, 2]
    return {"hip": hip, "hip_rate": hipd, "knee": knee}


def _read(path: Path) -> dict[str, Any]:
    return results.read_trajectory(path)


def caption(path: Path, walk: bool = True) -> str:
    """Which run a figure shows: the experiment, the seed, and (``walk``) the recorded walk's
    outcome ("walked 15 steps", "slip at step 2")."""
    import yaml

    attrs = results.root_attrs(path)
    try:
        name = yaml.safe_load(str(attrs.get("config_yaml", ""))).get("name", path.stem)
    except (yaml.YAMLError, AttributeError):
        name = path.stem
    text = f"{name}, seed {int(attrs.get('seed', 0))}"
    if walk and "trajectory" in results.groups(path):
        t = results.read_trajectory(path, data=False)["attrs"]
        steps, failure = int(t.get("steps", 0)), str(t.get("failure", ""))
        text += (
            f": {failure.replace('_', ' ')} at step {steps + 1}"
            if failure
            else (f": walked {steps} steps")
        )
    return text


def _legend_outside(ax: Any, **kw: Any) -> None:
    """The legend beside the axes, never over the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def plot_result(path: Path, outdir: Path) -> list[Path]:
    """Every figure a result file supports, by its kind (``FIGURES``): Figs. 6–8 of its
    trajectory, its learning curve (Fig. 11 for train-fal), a gait's limit cycle, success by
    floor range, first-passage times, a sweep's headlines, telemetry."""
    plt = _pyplot()
    kind = results.root_attrs(path).get("kind")
    figures = FIGURES.get(str(kind))
    if figures is None:
        raise results.ResultFileError(f"{path}: a {kind} result has no figures")
    files.check_folder(outdir)  # before any figure is drawn
    held = results.groups(path)
    written = [p for draw in figures for p in draw(path, outdir, plt, held)]
    if not written:
        raise results.ResultFileError(f"{path}: nothing to plot")
    return written


def _walk_figures(path: Path, outdir: Path, plt: Any, held: frozenset[str]) -> list[Path]:
    """Figs. 6–8 of the recorded walk and the learning curve; the curve alone without one."""
    if "trajectory" in held:
        return _trajectory_plots(path, outdir, plt)
    curve = _learning_curve(path, outdir, plt) if "learning" in held else None
    return [curve] if curve is not None else []


def _one(draw: Any, needs: str) -> Any:
    """A figure that needs group ``needs``, as FIGURES calls it."""
    return lambda path, outdir, plt, held: [draw(path, outdir, plt)] if needs in held else []


def _sweep_figures(path: Path, outdir: Path, plt: Any, held: frozenset[str]) -> list[Path]:
    return _sweep_plots(path, outdir, plt) if "sweep" in held else []


def _telemetry_plot(path: Path, outdir: Path, plt: Any) -> Path:
    """The joint angles the device streamed (φ1 stance hip, φ3 swing hip, φ4 swing knee),
    beside a simulation of the same image's policy in double precision when the record holds
    the image: the simulation starts at the record's first entry into phase 1."""
    from .deploy.telemetry import at, walk_samples

    tele = results.read_telemetry(path)
    t, phi, phase = tele["t"], tele["phi"], tele["phase"]
    stance, image, config_yaml = tele["stance_leg"], tele["image"], tele["config_yaml"]
    if not t.size:
        raise results.ResultFileError(f"{path}: no telemetry frames: nothing to plot")
    labels = ("φ1 stance hip", "φ3 swing hip", "φ4 swing knee")
    sim = None
    if image is not None and config_yaml and t.size:
        entries = np.flatnonzero((phase == 1) & (np.r_[0, phase[:-1]] != 1))
        t0 = t[entries[0]] if entries.size else t[0]
        exp = results.stored_experiment(path, config_yaml)
        shortest_step = 0.3  # s; this robot's gaits take 0.5–0.6 s, so the walk outlasts the record
        steps = max(1, int(np.ceil((t[-1] - t0) / shortest_step)) + 2)
        samples = walk_samples(exp, image, steps=steps, arithmetic="float")
        sim = at(samples, np.clip(t - t0, 0.0, None))
        same = (sim["phase"] == phase) & (sim["stance_leg"] == stance) & (t >= t0)
    rows = 2 if sim is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(8, 3.2 * rows), dpi=120, sharex=True, squeeze=False)
    ax = axes[0, 0]
    for i, label in enumerate(labels):
        (line,) = ax.plot(t, phi[:, i], lw=1.2, label=f"{label} (device)")
        if sim is not None:
            ax.plot(
                t,
                sim["phi"][:, i],
                lw=1.0,
                ls="--",
                color=line.get_color(),
                label=f"{label} (simulation)",
            )
    both = sim is not None
    ax.set(ylabel="joint angle (rad)")
    ax.set_title("Telemetry" + (" (solid) beside the simulation (dashed)" if both else ""), pad=20)
    ax.grid(alpha=0.3)
    lines = ax.get_lines()[:: 2 if both else 1]
    ax.legend(
        lines,
        labels,
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        ncol=3,
        fontsize=7,
        frameon=False,
    )
    if sim is not None:
        ax = axes[1, 0]
        diff = np.where(same[:, None], (phi - sim["phi"]) * 1024, np.nan)
        for i, label in enumerate(labels):
            ax.plot(t, diff[:, i], lw=1.0, label=label)
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
        ax.axhline(-1.0, color="k", lw=0.6, ls=":")
        ax.set(ylabel="device − simulation (Q10 LSB)")
        ax.grid(alpha=0.3)
        _legend_outside(ax, fontsize=7)
    axes[-1, 0].set_xlabel("device time (s)")
    fig.tight_layout()
    return _save(fig, outdir / "telemetry.png", plt)


def _evaluation_plot(path: Path, outdir: Path, plt: Any) -> Path:
    """Success rate of each controller against the floor range, one panel per floor kind
    (flat floor first in each)."""
    ev, ev_attrs = results.read_evaluation(path)
    ranges = list(ev)
    ctrls = sorted({c for r in ranges for c in ev[r]})
    rates = {
        (r, c): float(ev[r][c]["success_rate"]) if c in ev[r] else np.nan
        for r in ranges
        for c in ctrls
    }
    n = int(ev_attrs.get("floors", 0))
    floors = {r: FloorRange.from_name(r) for r in ranges}
    kinds = sorted({f.kind for f in floors.values() if not f.flat}) or ["flat"]
    fig, axes = plt.subplots(
        1, len(kinds), figsize=(5.2 * len(kinds), 4), dpi=120, sharey=True, squeeze=False
    )
    for ax, kind in zip(axes[0], kinds, strict=True):
        mine = [r for r in ranges if floors[r].kind == kind and not floors[r].flat]
        mine.sort(key=lambda r: floors[r].width)
        shown = (["flat"] if "flat" in ranges else []) + mine
        for k, c in enumerate(ctrls):  # own marker, size and dash: coinciding lines both show
            ax.plot(
                [floors[r].span for r in shown],
                [100 * rates[r, c] for r in shown],
                marker="osD^v"[k % 5],
                ms=9 - 2 * (k % 3),
                ls=("-", "--", ":")[k % 3],
                lw=2.2 - 0.6 * (k % 3),
                label=c,
            )
        ax.set(xlabel=f"floor range ({kind})", ylim=(-3, 103), title=f"{kind} floors")
        ax.grid(alpha=0.3)
        if len(shown) > 4:  # more spans than fit side by side at this width
            ax.tick_params(axis="x", labelrotation=35)
            for t in ax.get_xticklabels():
                t.set_horizontalalignment("right")
    axes[0][0].set_ylabel("success rate (%)")
    _legend_outside(axes[0][-1], frameon=True)
    fig.suptitle(
        f"Walks that reach the step count, {n} held-out floors per range — {caption(path)}"
    )
    fig.tight_layout()
    return _save(fig, outdir / "success_by_floor.png", plt)


def _robustness_plot(path: Path, outdir: Path, plt: Any) -> Path:
    """Mean first-passage time (log scale, 95 % interval) against the floor range, one line
    per controller; a range no walk fell on is drawn at the walks' cap with an arrow up."""
    rb = results.read_robustness(path)
    fig, ax = plt.subplots(figsize=(7.5, 4.2), dpi=120)
    for cname, c in rb["controllers"].items():
        names = list(c["first_passage"])
        if not names:
            continue
        x = np.arange(len(names))
        p = [c["first_passage"][n] for n in names]
        cap = [float(q["attempted"]) for q in p]
        mean = np.array([q["mean"] if np.isfinite(q["mean"]) else cap[i] for i, q in enumerate(p)])
        lo = np.array([q["mean_ci"][0] for q in p])
        hi = np.array(
            [
                q["mean_ci"][1] if np.isfinite(q["mean_ci"][1]) else m
                for q, m in zip(p, mean, strict=True)
            ]
        )
        line = ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], marker="o", capsize=3, label=cname)
        for i, q in enumerate(p):
            if not np.isfinite(q["mean"]):
                ax.annotate(
                    "no fall",
                    (x[i], mean[i]),
                    textcoords="offset points",
                    xytext=(4, 6),
                    color=line[0].get_color(),
                    fontsize=8,
                )
        ax.set_xticks(x, [FloorRange.from_name(n).label for n in names])
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))  # 2, 5, 10, 20, …
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set(xlabel="floor range", ylabel="mean first-passage time (steps)")
    ax.grid(alpha=0.3, which="both")
    _legend_outside(ax, frameon=True)
    a = rb["attrs"]
    ax.set_title(
        f"Steps to a fall, {a['walks']} walks of up to {a['max_steps']} steps per range\n"
        f"the gait of {a.get('source', '?')} — {caption(path)}",
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, outdir / "first_passage.png", plt)


def _trajectory_plots(path: Path, outdir: Path, plt: Any) -> list[Path]:
    d = _read(path)
    j = physical_joints(d["q"], d["qd"], d["stance_leg"].astype(int))
    written = []
    run = caption(path)
    colours = ("tab:blue", "tab:orange")
    figures = [
        ("hip_angles.png", "Hip joint angles", "hip joint angle φ (rad)", j["hip"]),
        ("knee_angles.png", "Knee joint angles", "knee joint angle φ (rad)", j["knee"]),
    ]
    for name, title, ylabel, series in figures:
        fig, ax = plt.subplots(figsize=(8, 3.5), dpi=120)
        for leg in (0, 1):
            ax.plot(d["t"], series[:, leg], color=colours[leg], lw=1.2, label=f"leg {leg}")
        ax.set(xlabel="time (s)", ylabel=ylabel)
        ax.set_title(f"{title}\n{run}", fontsize=10)
        ax.grid(alpha=0.3)
        _legend_outside(ax)
        fig.tight_layout()
        written.append(_save(fig, outdir / name, plt))
    fig = _hip_phase_plane(j, f"Hip phase portrait\n{run}", plt)
    written.append(_save(fig, outdir / "hip_phase_portrait.png", plt))
    curve = _learning_curve(path, outdir, plt)
    if curve is not None:
        written.append(curve)
    return written


def _hip_phase_plane(j: dict[str, np.ndarray], title: str, plt: Any, start: bool = False) -> Any:
    """Both legs' hip joints in their phase plane; ``start``: the first sample marked (s*
    when the walk starts on a gait's fixed point)."""
    fig, ax = plt.subplots(figsize=(5.5, 5), dpi=120)
    for leg, colour, lw, ls in ((0, "tab:blue", 2.4, "-"), (1, "tab:orange", 1.0, "--")):
        # leg 0 wide and solid under leg 1 dashed: a symmetric gait's two legs share one curve
        ax.plot(
            j["hip"][:, leg], j["hip_rate"][:, leg], color=colour, lw=lw, ls=ls, label=f"leg {leg}"
        )
    if start:
        ax.plot(j["hip"][0], j["hip_rate"][0], "k*", ms=10, ls="none", label="s* (heel strike)")
    ax.set(xlabel="hip joint angle φ (rad)", ylabel="hip joint velocity φ̇ (rad/s)")
    ax.set_title(title, fontsize=10)  # what, then the run on its own line
    ax.grid(alpha=0.3)
    _legend_outside(ax)
    fig.tight_layout()
    return fig


def _limit_cycle(path: Path, outdir: Path, plt: Any) -> Path:
    """A gait's limit cycle: two steps walked from its fixed point s* with its actions, in
    the hip joints' phase plane, s* marked (one closed loop per leg when the gait is periodic)."""
    from .app.core import gait_overrides, run_simulation

    attrs = results.root_attrs(path)
    exp = results.stored_experiment(path, attrs["config_yaml"])
    gait = results.read_gait(path)
    sim = run_simulation(apply_overrides(exp, gait_overrides(gait)), 2)
    ex = sim.expanded
    j = physical_joints(ex.q, ex.qd, ex.stance_leg.astype(int))
    fig = _hip_phase_plane(j, f"Limit cycle, two steps from s*\n{caption(path)}", plt, True)
    return _save(fig, outdir / "limit_cycle.png", plt)


def _sweep_plots(path: Path, outdir: Path, plt: Any) -> list[Path]:
    """A sweep summary: each numeric headline figure against the first axis that varies."""
    summary = results.read_sweep_summary(path)
    axes, heads = summary["axes"], summary["headline"]
    varied = [a for a, v in axes.items() if v.dtype.kind in "iuf" and np.unique(v).size > 1]
    numeric = {k: v for k, v in heads.items() if v.dtype.kind in "iufb"}
    if not varied or not numeric:
        raise results.ResultFileError(f"{path}: no numeric axis or headline to plot")
    x_name = varied[0]
    x = axes[x_name]
    fig, panels = plt.subplots(
        len(numeric), 1, figsize=(7, 2.6 * len(numeric)), dpi=120, sharex=True, squeeze=False
    )
    from matplotlib.ticker import MaxNLocator

    order = np.argsort(x, kind="stable")
    for ax, (name, y) in zip(panels[:, 0], numeric.items(), strict=True):
        if y.dtype.kind == "b":  # a yes/no figure: points, not a line through 0.5
            ax.plot(x[order], y[order].astype(float), marker="o", ls="none")
            ax.set_yticks([0, 1], ["no", "yes"])
            ax.set_ylim(-0.3, 1.3)
        else:
            ax.plot(x[order], y[order].astype(float), marker="o", lw=1.0)
            if y.dtype.kind in "iu":
                ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set(ylabel=name)
        ax.grid(alpha=0.3)
    if x.dtype.kind in "iu" or np.all(x == np.round(x)):  # seeds, step counts: whole ticks
        panels[-1, 0].xaxis.set_major_locator(MaxNLocator(integer=True))
    panels[-1, 0].set_xlabel(x_name)
    panels[0, 0].set_title(f"Sweep: headline figures against {x_name} ({x.size} runs)")
    fig.tight_layout()
    return [_save(fig, outdir / "sweep.png", plt)]


PAPER_FAL_TRIALS = 100  # the paper: FAL learns to walk the uneven floor within 100 trials


def moving_average(x: np.ndarray, n: int = 20) -> np.ndarray:
    """Mean of the last up-to-n values at every index (the paper's 20-trial filter)."""
    c = np.cumsum(np.insert(np.asarray(x, dtype=float), 0, 0.0))
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(idx - n, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def _learning_curve(path: Path, outdir: Path, plt: Any) -> Path | None:
    """Return per trial and its 20-trial moving average, when the file has /learning."""
    curve = results.read_learning_curve(path)
    if curve is None:
        return None
    ret, attrs, every, seeds = curve["return"], curve["attrs"], curve["return_all"], curve["seeds"]
    found = int(attrs.get("trials_to_gait", attrs.get("learned_at", -1)))
    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=120)
    trials = np.arange(1, ret.size + 1)
    if every is None:
        ax.plot(trials, ret, color="0.75", lw=0.6, label="return per trial")
        ax.plot(
            trials, moving_average(ret), color="tab:blue", lw=1.5, label="20-trial moving average"
        )
    else:
        for sd, curve in zip(seeds, every, strict=True):
            ran = curve[np.isfinite(curve)]  # a seed stopped early is padded with NaN
            ax.plot(
                np.arange(1, ran.size + 1),
                moving_average(ran),
                lw=1.0,
                label=f"seed {sd} (20-trial average)",
            )
    fal = "learned_at" in attrs  # train-fal's curve; learn-gait's has trials_to_gait
    word = "walking learned" if fal else "gait found"
    if found > 0:
        ax.axvline(found, color="tab:green", ls="--", lw=1, label=f"{word} (trial {found})")
    if fal and ret.size >= PAPER_FAL_TRIALS:
        ax.axvline(
            PAPER_FAL_TRIALS,
            color="k",
            ls=":",
            lw=0.8,
            label="the paper: learned within 100 trials",
        )
    if found > 0:
        outcome = f"{word} at trial {found}"
    else:
        outcome = f"{'not learned' if fal else 'no gait'} in {ret.size} trials"
    ax.set(xlabel="trial", ylabel="return")
    ax.set_title(f"Learning curve\n{caption(path, walk=False)}: {outcome}", fontsize=10)
    if ret.size and np.max(np.abs(ret)) > 20:  # a +100 gait trial: the averages stay readable
        shown = (
            moving_average(ret)
            if every is None
            else np.concatenate([moving_average(c) for c in every])
        )
        lo, hi = float(np.min(shown)), float(np.max(shown))
        ax.set_ylim(lo - 0.1 * (hi - lo + 1), hi + 0.1 * (hi - lo + 1))
        ax.text(
            0.01,
            0.97,
            "single trials beyond the axis are clipped",
            transform=ax.transAxes,
            va="top",
            fontsize=7,
            color="0.4",
        )
    ax.grid(alpha=0.3)
    _legend_outside(ax, fontsize=7)
    fig.tight_layout()
    return _save(fig, outdir / "learning_curve.png", plt)


def _save(fig: Any, path: Path, plt: Any) -> Path:
    """A figure written whole or not at all (``files.replacing``)."""
    try:
        with files.replacing(path, ".part.png") as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)
    return path


def stick_figure(q: np.ndarray, exp: Any) -> dict[str, np.ndarray]:
    """Points of the stick figure at one configuration: the polyline and the foot arcs."""
    r = exp.robot
    lt, ls, ltr, rad = r.thigh.length, r.shin.length, r.trunk.length, r.foot.radius
    hip = q[:2]

    def u(th: float) -> np.ndarray:
        return np.array([-np.sin(th), np.cos(th)])

    st_knee = hip - lt * u(q[2])
    st_tip = hip - (lt + ls) * u(q[2])
    sw_knee = hip - lt * u(q[3])
    sw_tip = sw_knee - ls * u(q[4])
    head = hip + ltr * u(q[5])
    arcs = []
    for centre, leg in ((st_tip + rad * u(q[2]), q[2]), (sw_tip + rad * u(q[4]), q[4])):
        b = np.linspace(-r.foot.half_angle, r.foot.half_angle, 15)
        pts = centre[None, :] - rad * np.stack([-np.sin(leg + b), np.cos(leg + b)], axis=1)
        arcs.append(pts)
    return {
        "stance": np.array([hip, st_knee, st_tip]),
        "swing": np.array([hip, sw_knee, sw_tip]),
        "trunk": np.array([hip, head]) if r.trunk.mass > 0 else np.zeros((0, 2)),
        "arcs": arcs,
    }


def animate_result(path: Path, output: Path, fps: int = 25, on_frame: Any = None) -> Path:
    """A GIF of the walk at real time, subsampled to ``fps``; ``on_frame(i, n)`` hears each
    frame drawn."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    d = _read(path)
    files.check_writable(output)  # before the frames are drawn
    exp = results.stored_experiment(path, d["config_yaml"])
    t = d["t"]
    frames = np.searchsorted(t, np.arange(t[0], t[-1], 1.0 / fps))
    frames = np.clip(frames, 0, t.size - 1)
    if d["attrs"].get("failure"):  # end on the moment it failed, held for a second
        frames = np.concatenate([frames, np.full(fps, t.size - 1)])
    slope = exp.terrain.slope
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=90)
    x0, x1 = float(d["q"][:, 0].min()) - 0.6, float(d["q"][:, 0].max()) + 0.6
    contacts = _with_next_foothold(np.unique(np.round(d["foothold"], 9), axis=0), d["footholds"])
    _draw_terrain(ax, contacts, slope, x0, x1)
    leg_len = exp.robot.thigh.length + exp.robot.shin.length
    ax.set_aspect("equal")
    low, high = min(0.0, contacts[:, 1].min()), max(0.0, contacts[:, 1].max())  # the floor's span
    ax.set_ylim(
        low - 0.15 - np.tan(slope) * (x1 - x0), high + leg_len + exp.robot.trunk.length + 0.1
    )
    lines = {
        k: ax.plot([], [], lw=lw, color=c)[0]
        for k, lw, c in (("stance", 3, "tab:blue"), ("swing", 3, "tab:orange"), ("trunk", 4, "0.3"))
    }
    arcs = [ax.plot([], [], lw=2, color=c)[0] for c in ("tab:blue", "tab:orange")]
    label = ax.text(0.02, 0.92, "", transform=ax.transAxes)
    ax.set(xlabel="x (m)", ylabel="height (m)", title=caption(path))
    ax.set_xlim(x0, x0 + 2.0)  # the view's width, as every frame has it, for the layout
    fig.tight_layout()  # the labels inside the frame (they were cut at the bottom)
    failure = str(d["attrs"].get("failure", ""))
    ended = ax.text(
        0.98, 0.92, "", transform=ax.transAxes, ha="right", color="tab:red", fontweight="bold"
    )
    last = int(frames[-1]) if frames.size else t.size - 1

    def draw(i: int) -> list:
        fig_pts = stick_figure(d["q"][i], exp)
        for key, line in lines.items():
            pts = fig_pts[key]
            line.set_data(pts[:, 0], pts[:, 1]) if pts.size else line.set_data([], [])
        for line, pts in zip(arcs, fig_pts["arcs"], strict=True):
            line.set_data(pts[:, 0], pts[:, 1])
        hx = d["q"][i, 0]
        ax.set_xlim(hx - 1.0, hx + 1.0)
        label.set_text(f"t = {t[i]:.2f} s  phase {int(d['phase'][i])}")
        if failure and i == last:  # the walk ends here: say how
            steps = int(d["attrs"].get("steps", 0))
            ended.set_text(f"{failure.replace('_', ' ')} at step {steps + 1}")
        return [*lines.values(), *arcs, label, ended]

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    try:
        with files.replacing(output, ".part.gif") as tmp:
            anim.save(tmp, writer=PillowWriter(fps=fps), progress_callback=on_frame)
    except WriteError:  # files.replacing's, naming the file
        import warnings

        # the animation was never rendered, and matplotlib says so when it is collected, after
        # this error's one line: that is the failure itself, not news
        warnings.filterwarnings("ignore", "Animation was deleted without rendering", UserWarning)
        raise
    finally:
        plt.close(fig)
    return output


def _with_next_foothold(contacts: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Append the foothold the walk was stepping onto (its x one mean step beyond the last)."""
    n = contacts.shape[0]
    if heights.size <= n + 1:
        return contacts
    step = float(np.mean(np.diff(contacts[:, 0]))) if n > 1 else 0.4
    nxt = np.array([[contacts[-1, 0] + step, heights[n + 1]]])
    return np.concatenate([contacts, nxt])


def _draw_terrain(ax: Any, contacts: np.ndarray, slope: float, x0: float, x1: float) -> None:
    """Footholds as flat (or sloped) patches between the midpoints of successive contacts."""
    xs = contacts[:, 0]
    hs = contacts[:, 1]
    edges = np.concatenate([[x0], 0.5 * (xs[1:] + xs[:-1]), [x1]])
    for k in range(xs.size):
        xa, xb = edges[k], edges[k + 1]
        ax.plot(
            [xa, xb], [hs[k] - xa * np.tan(slope), hs[k] - xb * np.tan(slope)], color="0.2", lw=1.5
        )


# What each kind of result (its root ``kind``) is drawn as, in order; each entry draws what
# the file holds (a learn-gait run that found no gait has no /gait to draw a cycle of).
FIGURES: dict[str, tuple[Any, ...]] = {
    "simulation": (_walk_figures,),
    "gait": (_walk_figures, _one(_limit_cycle, "gait")),  # learn-gait's and find-gait's
    "fal": (_walk_figures,),
    "evaluation": (_one(_evaluation_plot, "evaluation"),),
    "robustness": (_one(_robustness_plot, "robustness"),),
    "sweep": (_sweep_figures,),
    "telemetry": (_one(_telemetry_plot, "telemetry"),),
}
