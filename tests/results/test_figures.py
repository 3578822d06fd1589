"""Every kind of figure pdwctl draws, checked through matplotlib's own layout: no two tick
labels of an axis overlap, and no text (titles, labels, tick labels, legends) runs off the
figure. The GIF's frames are checked as they are grabbed, the stick figure inside its axes."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from conftest import EXPERIMENTS, SMALL_ANALYZE
from typer.testing import CliRunner

from pdwctl import plots
from pdwctl.cli import app

PAPER_UNEVEN = str(EXPERIMENTS / "paper-uneven.yaml")
SLACK = 1.0  # px: matplotlib's extents are rounded outwards


def _run(*args: str) -> None:
    r = CliRunner().invoke(app, list(args))
    assert r.exit_code == 0, r.output


def _drawn_labels(ax, axis: str):
    """The tick labels an axis draws: within its view limits, visible, with text."""
    lo, hi = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    ticks = ax.get_xticks() if axis == "x" else ax.get_yticks()
    labels = ax.get_xticklabels() if axis == "x" else ax.get_yticklabels()
    span = (hi - lo) * 1e-9
    return [
        t
        for x, t in zip(ticks, labels, strict=False)
        if lo - span <= x <= hi + span and t.get_visible() and t.get_text()
    ]


def layout_problems(fig, what: str) -> list[str]:
    """Overlapping tick labels and text outside the figure, as the renderer places them."""
    from matplotlib.text import Text

    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    problems = []
    for k, ax in enumerate(fig.axes):
        for axis in ("x", "y"):
            boxes = sorted(
                ((t.get_window_extent(r), t.get_text()) for t in _drawn_labels(ax, axis)),
                key=lambda b: b[0].x0 if axis == "x" else b[0].y0,
            )
            for (a, ta), (b, tb) in itertools.pairwise(boxes):
                gap = b.x0 - a.x1 if axis == "x" else b.y0 - a.y1
                if gap < -SLACK:
                    problems.append(
                        f"{what}: axes {k} {axis} tick labels {ta!r} and {tb!r} overlap"
                    )
    page = fig.bbox
    ticks = {  # every tick label object, drawn or not: only the drawn ones are checked
        id(t)
        for ax in fig.axes
        for axis in (ax.xaxis, ax.yaxis)
        for tick in [*axis.majorTicks, *axis.minorTicks]
        for t in (tick.label1, tick.label2)
    }
    drawn = [t for ax in fig.axes for axis in ("x", "y") for t in _drawn_labels(ax, axis)]
    texts = [t for t in fig.findobj(Text) if id(t) not in ticks] + drawn
    for t in texts:
        if not (t.get_visible() and t.get_text().strip()) or t.figure is None:
            continue
        if t.axes is not None and t.get_clip_on() and t.get_clip_box() is not None:
            continue  # text clipped to its axes by design
        e = t.get_window_extent(r)
        if (
            e.x0 < page.x0 - SLACK
            or e.y0 < page.y0 - SLACK
            or e.x1 > page.x1 + SLACK
            or e.y1 > page.y1 + SLACK
        ):
            problems.append(f"{what}: text {t.get_text()!r} runs off the figure")
    return problems


@pytest.fixture(scope="module")
def every_kind(tmp_path_factory, learned_gait, found_gait, walking_policy) -> dict[str, Path]:
    """A result file of every kind that has figures."""
    d = tmp_path_factory.mktemp("figures")
    files = {
        "simulation": d / "sim.h5",
        "learn-gait": learned_gait,
        "find-gait": found_gait,
        "train-fal": walking_policy,
        "evaluation": d / "eval.h5",
        "robustness": d / "rb.h5",
        "sweep": d / "sweep" / "summary.h5",
        "telemetry": d / "tele.h5",
    }
    _run("simulate", PAPER_UNEVEN, "--steps", "6", "-o", str(files["simulation"]))
    _run(
        "evaluate", PAPER_UNEVEN, "--policy", str(walking_policy), "--terrains", "2",
        "-o", str(files["evaluation"]),
    )  # fmt: skip
    rb = ["analyze", str(learned_gait), "-o", str(files["robustness"]), "--workers", "1"]
    _run(*rb, *SMALL_ANALYZE)
    sweep = d / "sweep.yaml"
    sweep.write_text(
        f"name: s\nexperiment: {PAPER_UNEVEN}\ncommand: simulate\n"
        "axes: {seed: [0, 1, 2], simulation.steps: [4]}\n"
    )
    _run("sweep", str(sweep), "-o", str(d / "sweep"), "--workers", "1")
    _telemetry_file(walking_policy, files["telemetry"])
    return files


def _telemetry_file(policy: Path, out: Path) -> None:
    """A telemetry record of the policy's image, as the device streams it (monitor's file)."""
    from pdwctl.app.core import write_telemetry_file
    from pdwctl.config import load_experiment
    from pdwctl.deploy.export import export_image
    from pdwctl.deploy.telemetry import parse, payload, walk_samples

    exp = load_experiment(EXPERIMENTS / "paper-flat.yaml")
    image, _ = export_image(policy, created=0)
    walk = walk_samples(exp, image)
    records = [parse(payload(walk, float(x))) for x in np.arange(0.0, 3.0, 0.01)]
    write_telemetry_file(out, exp, records, image)


EXPECTED = {  # the figures each kind gives
    "simulation": {"hip_angles", "knee_angles", "hip_phase_portrait"},
    "learn-gait": {"hip_angles", "knee_angles", "hip_phase_portrait", "learning_curve"},
    "find-gait": {"limit_cycle"},
    "train-fal": {"hip_angles", "knee_angles", "hip_phase_portrait", "learning_curve"},
    "evaluation": {"success_by_floor"},
    "robustness": {"first_passage"},
    "sweep": {"sweep"},
    "telemetry": {"telemetry"},
}


@pytest.mark.parametrize("kind", sorted(EXPECTED))
def test_every_figure_reads_without_overlaps_or_clipping(every_kind, kind, tmp_path, monkeypatch):
    checked: dict[str, list[str]] = {}
    save = plots._save

    def checking_save(fig, path, plt):
        checked[Path(path).stem] = layout_problems(fig, f"{kind}/{Path(path).name}")
        return save(fig, path, plt)

    monkeypatch.setattr(plots, "_save", checking_save)
    written = plots.plot_result(every_kind[kind], tmp_path / "figs")
    assert {p.stem for p in written} >= EXPECTED[kind]
    assert set(checked) == {p.stem for p in written}  # every figure went through the check
    assert [p for problems in checked.values() for p in problems] == []


def test_the_gifs_frames_keep_the_walker_and_every_label_inside(every_kind, tmp_path, monkeypatch):
    """Every grabbed frame: the labels on the figure, the stick figure (the trunk's tip
    included) inside its axes."""
    from matplotlib.animation import PillowWriter

    problems: list[str] = []
    frames = [0]
    grab = PillowWriter.grab_frame

    def checking_grab(self, **kw):
        frames[0] += 1
        fig = self.fig
        problems.extend(layout_problems(fig, f"frame {frames[0]}"))
        r = fig.canvas.get_renderer()
        ax = fig.axes[0]
        box = ax.get_window_extent(r)
        for line in ax.get_lines():
            xy = line.get_xydata()
            if xy.size == 0 or line.get_linewidth() < 2.5:  # the terrain runs past the view
                continue
            px = ax.transData.transform(xy)
            if (px[:, 1] > box.y1 + SLACK).any() or (px[:, 1] < box.y0 - SLACK).any():
                problems.append(f"frame {frames[0]}: a link of the walker leaves the axes")
        return grab(self, **kw)

    monkeypatch.setattr(PillowWriter, "grab_frame", checking_grab)
    for kind in ("simulation", "train-fal"):
        plots.animate_result(every_kind[kind], tmp_path / f"{kind}.gif", fps=10)
    assert frames[0] > 10
    assert sorted(set(problems)) == []


def _figures_of(path: Path, outdir: Path, monkeypatch) -> dict[str, object]:
    """plot_result's figures by name, as drawn (before they are closed)."""
    figs: dict[str, object] = {}
    save = plots._save

    def keeping_save(fig, out, plt):
        fig.canvas.draw()
        figs[Path(out).stem] = fig
        return save(fig, out, plt)

    monkeypatch.setattr(plots, "_save", keeping_save)
    plots.plot_result(path, outdir)
    return figs


def test_the_figures_say_what_they_show(every_kind, tmp_path, monkeypatch):
    """Both legs of a symmetric limit cycle show; a seed axis has whole ticks; FAL's curve
    is titled by whether walking was learned, with the paper's 100 trials marked."""
    cycle = _figures_of(every_kind["find-gait"], tmp_path / "a", monkeypatch)["limit_cycle"]
    legs = [ln for ln in cycle.axes[0].get_lines() if ln.get_label().startswith("leg")]
    assert len({(ln.get_linestyle(), ln.get_linewidth()) for ln in legs}) == 2
    sweep = _figures_of(every_kind["sweep"], tmp_path / "b", monkeypatch)["sweep"]
    ticks = [t.get_text().replace("−", "-") for t in _drawn_labels(sweep.axes[-1], "x")]
    assert ticks and all(t.lstrip("-").isdigit() for t in ticks), ticks
    curve = _figures_of(every_kind["train-fal"], tmp_path / "c", monkeypatch)["learning_curve"]
    ax = curve.axes[0]
    assert "learned" in ax.get_title() and "walked" not in ax.get_title()
    if len(ax.get_lines()[0].get_xdata()) >= plots.PAPER_FAL_TRIALS:
        assert any(ln.get_label().startswith("the paper") for ln in ax.get_lines())
