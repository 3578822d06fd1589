"""learn-gait: Q(λ) finds a stable gait; reproducible, resumable, replayable."""

from __future__ import annotations

import signal

import h5py
import numpy as np
import pytest
from conftest import EXPERIMENTS, experiment, result_datasets
from signals import signal_when
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.learning.gait import learn_gait

PAPER = str(EXPERIMENTS / "paper-flat.yaml")


def small(tmp_path, **fields):
    """paper-flat.yaml with learn_gait fields changed, as a file."""
    import yaml

    data = yaml.safe_load((EXPERIMENTS / "paper-flat.yaml").read_text())
    data["learn_gait"] = fields
    p = tmp_path / "exp.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.slow
def test_every_seed_finds_a_stable_gait(tmp_path):
    """The issue's command: 10 seeds (0–9; the default grid was chosen on seeds 10–15)."""
    out = tmp_path / "lg.h5"
    result = CliRunner().invoke(app, ["learn-gait", PAPER, "--seeds", "10", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "trials to gait over 10 seeds" in result.stdout
    with h5py.File(out) as f:
        seeds = f["seeds"]
        assert seeds["found"][()].all()
        assert (seeds["max_multiplier"][()] < 1.0).all()
        assert (seeds["residual"][()] < 1e-9).all()
        assert (seeds["settled_distance"][()] < 1e-3).all()  # every seed's greedy episode
        assert seeds.attrs["mean"] < 2000  # the paper: about 2,000 trials
        # the paper's 15-step episode converges onto the learned gait
        s = f["gait/fixed_point"][()]
        kind = f["events/kind"][()]
        q, qd = f["events/q_plus"][()][kind == b"C"], f["events/qd_plus"][()][kind == b"C"]
        dist = np.abs(np.c_[q[:, 2], q[:, 3], qd[:, 2], qd[:, 3]] - s).max(axis=1)
        assert f["trajectory"].attrs["steps"] == 15
        assert dist[-1] < 1e-3 and dist[-1] < dist[0] / 100


@pytest.mark.slow
def test_the_greedy_policy_walks_onto_the_gait_it_reports_on_untuned_seeds():
    """Fig. 8's claim, on seeds never used to choose anything (the grid was tuned on 10–15, the
    README reports 0–9): the greedy 15-step episode from the predefined initial state, walked
    here again from the learned Q-table, ends within 1e-3 of the reported s*; and learning
    stopped at the first trial where that held."""
    from pdwctl.app.core import learn_many
    from pdwctl.learning.gait import GaitLearner

    exp = experiment("paper-flat")
    seeds = list(range(100, 110))
    for r in learn_many(exp, seeds, 2).runs:
        assert r.gait is not None, f"seed {r.seed}: no gait in {r.trials} trials"
        assert r.trials_to_gait == r.trials and r.gait.stable
        learner = GaitLearner(exp, r.seed)
        learner.q.q_[...] = r.q
        walk = learner.episode(exp.learn_gait.episode_steps, record=False)
        assert walk.steps == 15 and not walk.failure
        assert np.abs(walk.post_heel[-1] - r.gait.fixed_point).max() < 1e-3, r.seed
        np.testing.assert_array_equal(walk.step_actions[-1], r.gait.actions)


def test_settled_gait_refuses_a_walk_that_has_not_settled(paper):
    """The stopping rule's own check: a period-2 walk, a short walk and a converging one."""
    from pdwctl.learning.gait import refine_engine, settled_gait
    from pdwctl.walker.engine import simulate
    from pdwctl.walker.terrain import Terrain

    engine = paper.engine()
    fp = paper.learn_gait.fixed_point
    walk = simulate(engine, paper.actions.array(), paper.initial.section(), Terrain(), 40)
    gait = settled_gait(walk, 40, fp, refine_engine(paper))
    assert gait is not None and np.abs(walk.post_heel[-1] - gait.fixed_point).max() < 1e-3
    assert settled_gait(walk, 41, fp, refine_engine(paper)) is None  # fewer steps than asked
    early = simulate(engine, paper.actions.array(), paper.initial.section(), Terrain(), 3)
    assert settled_gait(early, 3, fp, refine_engine(paper)) is None  # still far from s*
    # alternate two hip settings step by step: the sections never agree under one action set
    acts = paper.actions.array()
    other = acts.copy()
    other[0, 4] += 0.1

    def alternating(step, phase, y, ground):
        return (acts if step % 2 else other)[phase - 1]

    two = simulate(engine, alternating, paper.initial.section(), Terrain(), 40)
    assert settled_gait(two, 40, fp, refine_engine(paper)) is None


def test_same_seed_same_numbers(tmp_path):
    exp = small(tmp_path, trials=60)
    files = []
    for name in ("a.h5", "b.h5"):
        out = tmp_path / name
        result = CliRunner().invoke(app, ["learn-gait", str(exp), "--seed", "5", "-o", str(out)])
        assert result.exit_code == 3, (
            result.output
        )  # no gait in 60 trials: the file still holds them
        files.append(out)
    with h5py.File(files[0]) as a, h5py.File(files[1]) as b:
        for name in ("learning/q_table", "learning/return", "learning/steps", "trajectory/q"):
            np.testing.assert_array_equal(a[name][()], b[name][()])
        same = {k for k in a.attrs if k != "created" and a.attrs[k] == b.attrs[k]}
        assert same == set(a.attrs) - {"created"}


def test_learned_gait_replays_with_simulate(tmp_path):
    out = tmp_path / "lg.h5"
    result = CliRunner().invoke(app, ["learn-gait", PAPER, "--seed", "8", "-o", str(out)])
    assert result.exit_code == 0, result.output
    replay = tmp_path / "replay.h5"
    result = CliRunner().invoke(app, ["simulate", PAPER, "--gait", str(out), "-o", str(replay)])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("15 steps") and "no failure" in result.stdout
    with h5py.File(out) as g, h5py.File(replay) as r:
        np.testing.assert_array_equal(r["trajectory/actuators"][0], g["gait/actions"][0])


def test_interrupted_run_resumes_to_the_same_result():
    exp = experiment("paper-flat")
    straight = learn_gait(exp, 0)

    def stop_after_100(n, *_):
        if n == 100:
            raise KeyboardInterrupt

    part = learn_gait(exp, 0, stop_after_100)
    assert part.interrupted and part.trials == 100 and part.gait is None
    rest = learn_gait(exp, 0, resume=part)
    assert rest.trials_to_gait == straight.trials_to_gait
    np.testing.assert_array_equal(rest.q, straight.q)


def test_a_multi_seed_file_cut_short_resumes_to_the_numbers_of_an_unbroken_run(tmp_path):
    """A --seeds file a stop signal cut short (one seed whole, one stopped after 4 trials,
    one not started), resumed with --resume FILE: written back to FILE, every dataset and
    attribute that of the same seeds run unbroken."""
    from pathlib import Path

    from pdwctl.app.core import SeedRuns
    from pdwctl.app.flows import learned_gait

    exp = experiment("compass-gait")

    def stop_after_4(n, *_):
        if n == 4:
            raise KeyboardInterrupt

    whole, part = learn_gait(exp, 0), learn_gait(exp, 1, stop_after_4)
    assert part.interrupted and part.trials == 4 and whole.gait is not None
    cut = tmp_path / "cut.h5"
    done = learned_gait(exp, SeedRuns([whole, part], [2]), 1, Path("compass-gait"), cut)
    assert f"resume with: pdwctl learn-gait compass-gait --resume {cut}" in done.stopped
    with h5py.File(cut) as f:
        assert f["seeds"].attrs["interrupted"] and f["seeds"].attrs["not_started"] == "2"

    resumed = CliRunner().invoke(app, ["learn-gait", "compass-gait", "--resume", str(cut)])
    assert resumed.exit_code == 0, resumed.output
    assert "trials to gait over 3 seeds" in resumed.stdout
    straight = tmp_path / "straight.h5"
    args = ["learn-gait", "compass-gait", "--seeds", "3", "-o", str(straight)]
    assert CliRunner().invoke(app, args).exit_code == 0
    a, b = result_datasets(cut), result_datasets(straight)
    assert a.keys() == b.keys()
    assert [k for k in a if a[k] != b[k]] == []

    again = CliRunner().invoke(app, ["learn-gait", "compass-gait", "--resume", str(cut)])
    assert again.exit_code == 1 and "nothing to resume" in again.output
    other = CliRunner().invoke(
        app, ["learn-gait", "compass-gait", "--resume", str(cut), "--seeds", "2"]
    )
    assert other.exit_code == 1 and "holds seeds 0–2; drop --seeds" in other.output


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_stop_signal_keeps_a_valid_file_and_says_how_to_resume(tmp_path, sig, status):
    exp = small(tmp_path, trials=100000, fixed_point={"angle_tol": 1e-12, "rate_tol": 1e-12})
    out = tmp_path / "partial.h5"
    # the signal goes once the progress bar shows a finished trial: no sleep to guess it
    code, _, err = signal_when(["learn-gait", str(exp), "-o", str(out)], b"best walk", [sig])
    assert code == status, err
    assert "Traceback" not in err
    assert "--resume" in err
    with h5py.File(out) as f:
        assert f["learning"].attrs["interrupted"]
        assert f["learning"].attrs["trials"] > 0
        assert f["learning/q_table"].shape[0] == 60  # 3 phases × 20 bins


def test_an_explicit_action_list_is_learned_over():
    from pdwctl.config import apply_overrides
    from pdwctl.learning.gait import GaitLearner

    hand = experiment("paper-flat").actions.array()
    exp = apply_overrides(
        experiment("paper-flat"),
        {
            "learn_gait.actions.phase1": [hand[0].tolist(), [3, 3, 0.5, 0.2, -0.2, -0.5]],
            "learn_gait.actions.phase2": [hand[1].tolist()],
            "learn_gait.actions.phase3": [hand[2].tolist()],
        },
    )
    learner = GaitLearner(exp, 0)
    assert [len(a) for a in learner.sets] == [2, 1, 1]
    run = learn_gait(exp, 0)
    assert run.gait is not None and run.gait.stable
    np.testing.assert_array_equal(run.gait.actions, hand)  # the hand-set gait is in the list


def test_a_second_ctrl_c_mid_trial_keeps_every_trial_done(monkeypatch):
    """The first Ctrl-C asks to stop after the trial; a second one interrupts the trial itself.
    What is kept then is exactly the state after the last complete trial."""
    from pdwctl.config import apply_overrides
    from pdwctl.learning.gait import GaitLearner

    exp = apply_overrides(experiment("paper-flat"), {"learn_gait.trials": 4})
    straight = learn_gait(exp, 3)
    real = GaitLearner.trial
    calls = {"n": 0}

    def interrupted_fifth(self):
        calls["n"] += 1
        if calls["n"] == 5:
            real(self)  # runs part of its work (here: all of it), then the Ctrl-C lands
            raise KeyboardInterrupt
        return real(self)

    monkeypatch.setattr(GaitLearner, "trial", interrupted_fifth)
    exp8 = apply_overrides(exp, {"learn_gait.trials": 8})
    cut = learn_gait(exp8, 3)
    assert cut.interrupted and cut.trials == 4
    np.testing.assert_array_equal(cut.q, straight.q)
    assert cut.rng_state == straight.rng_state


def test_ctrl_c_inside_compiled_code_is_an_interruption_not_a_traceback():
    import typer

    from pdwctl.cli import reported

    @reported
    def compiled():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:  # as numba's dispatcher reports it
            raise SystemError("<numba function> returned a result with an exception set") from exc

    with pytest.raises(typer.Exit) as stop:
        compiled()
    assert stop.value.exit_code == 130


def _both_paths(exp, seed, monkeypatch):
    """learn_gait through the compiled trial, and through its oracle (tests/oracles.py)."""
    import oracles

    from pdwctl.learning import gait as g

    compiled = learn_gait(exp, seed)
    with monkeypatch.context() as mp:
        mp.setattr(g.GaitLearner, "trial", oracles.gait_trial)
        python = learn_gait(exp, seed)
    return compiled, python


@pytest.mark.parametrize(
    ("name", "overrides", "seed"),
    [
        ("paper-flat", {}, 7),
        ("paper-flat", {"learn_gait.traces": "replacing", "learn_gait.epsilon": 0.3}, 11),
        ("kneed-walker", {"learn_gait.trials": 150}, 3),
        ("compass-gait", {"learn_gait.trials": 150}, 5),  # knees locked: phases 1 and 3
    ],
    ids=["paper", "replacing", "kneed", "compass"],
)
def test_the_compiled_trial_is_the_python_trial_bit_for_bit(name, overrides, seed, monkeypatch):
    from pdwctl.config import apply_overrides

    exp = apply_overrides(experiment(name), {"learn_gait.trials": 400, **overrides})
    compiled, python = _both_paths(exp, seed, monkeypatch)
    np.testing.assert_array_equal(compiled.q, python.q)
    assert compiled.returns == python.returns and compiled.steps == python.steps
    assert compiled.trials_to_gait == python.trials_to_gait
    assert compiled.rng_state == python.rng_state


def test_a_rejected_candidate_carries_the_compiled_trial_on_as_the_python_one(monkeypatch):
    """Loose tolerances make fixed-point candidates frequent; a root solver that rejects every
    one sends the compiled trial back in to carry on each time."""
    from pdwctl.config import apply_overrides
    from pdwctl.learning import gait as g

    calls = {"n": 0}

    def reject(*_args, **_kw):
        calls["n"] += 1

    monkeypatch.setattr(g, "detect_gait", reject)
    exp = apply_overrides(
        experiment("paper-flat"),
        {
            "learn_gait.trials": 60,
            "learn_gait.fixed_point.angle_tol": 0.5,
            "learn_gait.fixed_point.rate_tol": 5.0,
        },
    )
    compiled, python = _both_paths(exp, 2, monkeypatch)
    assert calls["n"] > 20  # candidates were met, and rejected, on both paths
    np.testing.assert_array_equal(compiled.q, python.q)
    assert compiled.returns == python.returns and compiled.steps == python.steps


def test_learn_gait_on_the_compass_gait_reports_the_phase_it_never_runs_as_minus_one(tmp_path):
    """A walker whose knees are locked walks phases 1 and 3 only: phase 2 has no action (this
    ended in an IndexError traceback when the gait was found)."""
    out = tmp_path / "cg.h5"
    result = CliRunner().invoke(app, ["learn-gait", "compass-gait", "-o", str(out)])
    assert result.exit_code == 0, result.output
    with h5py.File(out) as f:
        index = f["gait"].attrs["action_index"]
        assert index[1] == -1 and index[0] >= 0 and index[2] >= 0
        assert f["gait"].attrs["stable"]


def test_resume_without_o_writes_back_to_the_file_it_continues(tmp_path, monkeypatch):
    """`--resume FILE` without -o wrote to the default results/ path, where it replaced
    another run's gait (issue 33); it now continues FILE in place."""
    from typer.testing import CliRunner

    from pdwctl.cli import app

    monkeypatch.chdir(tmp_path)
    part = tmp_path / "part.h5"
    first = ["learn-gait", "paper-flat", "--set", "learn_gait.trials=40", "-o", str(part)]
    assert CliRunner().invoke(app, first).exit_code == 3  # the cap, no gait yet
    more = ["learn-gait", "paper-flat", "--set", "learn_gait.trials=80", "--resume", str(part)]
    result = CliRunner().invoke(app, more)
    assert result.exit_code == 3, result.output
    assert not (tmp_path / "results").exists()
    with h5py.File(part) as f:
        assert f["learning"].attrs["trials"] == 80
