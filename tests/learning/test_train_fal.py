"""train-fal and evaluate: the contracts of docs/results.md, determinism, held-out floors."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from conftest import EXPERIMENTS
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.walker.terrain import Terrain


@pytest.fixture(scope="module")
def gait_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("gait") / "gait.h5"
    result = CliRunner().invoke(
        app, ["find-gait", str(EXPERIMENTS / "paper-flat.yaml"), "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    return out


def short_experiment(tmp_path, trials=15):
    import yaml

    data = yaml.safe_load((EXPERIMENTS / "paper-uneven.yaml").read_text())
    data["fal"] = {"variant": "paper", "trials": trials, "steps_per_trial": 6}
    data["evaluate"] = {
        "terrains": 8,
        "steps": 6,
        "ranges": [["flat", 0, 0], ["steps", -0.005, 0.005], ["uniform", -0.005, 0.005]],
    }
    p = tmp_path / "exp.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory, gait_file):
    tmp = tmp_path_factory.mktemp("fal")
    out = tmp / "fal.h5"
    result = CliRunner().invoke(
        app,
        [
            "train-fal",
            str(short_experiment(tmp)),
            "--gait",
            str(gait_file),
            "--seed",
            "3",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    return out


def test_policy_file_follows_the_contract(policy_file, gait_file):
    with h5py.File(policy_file) as f, h5py.File(gait_file) as g:
        assert f.attrs["kind"] == "fal" and f.attrs["seed"] == 3
        fal = f["fal"]
        assert fal["centres"].shape == (4, 3)
        for name, n in (("phi_hip", 7), ("k_hip", 7), ("phi_knee", 3)):
            assert fal[f"actions/{name}"].shape == (n,)
            assert fal[f"advantages/{name}"].shape == (81, n)
        assert fal["greedy"].shape == (81, 3) and fal["greedy"].dtype.kind == "i"
        np.testing.assert_array_equal(f["gait/actions"][()], g["gait/actions"][()])
        assert f["learning"].attrs["trials"] == 15
        assert f["learning/return"].shape == (15,)
        assert "trajectory" in f  # a greedy walk over an uneven floor (Figs. 9–10)


def test_same_seed_same_policy(tmp_path, gait_file, policy_file):
    again = tmp_path / "again.h5"
    result = CliRunner().invoke(
        app,
        [
            "train-fal",
            str(short_experiment(tmp_path)),
            "--gait",
            str(gait_file),
            "--seed",
            "3",
            "-o",
            str(again),
        ],
    )
    assert result.exit_code == 0
    with h5py.File(policy_file) as a, h5py.File(again) as b:
        for name in ("phi_hip", "k_hip", "phi_knee"):
            np.testing.assert_array_equal(
                a[f"fal/advantages/{name}"][()], b[f"fal/advantages/{name}"][()]
            )
        np.testing.assert_array_equal(a["learning/return"][()], b["learning/return"][()])


def test_evaluate_writes_every_controller_on_every_range(tmp_path, policy_file):
    out = tmp_path / "eval.h5"
    exp = short_experiment(tmp_path)
    result = CliRunner().invoke(
        app, ["evaluate", str(exp), "--policy", str(policy_file), "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "held-out floors: seeds 1000000000..1000000007" in result.stdout
    with h5py.File(out) as f:
        ev = f["evaluation"]
        assert ev.attrs["floors"] == 8
        assert set(ev) == {"flat", "steps_-0.005_0.005", "uniform_-0.005_0.005"}
        for rng in ev:
            assert set(ev[rng]) == {"open_loop", "fal", "baseline"}
            for c in ev[rng].values():
                assert 0.0 <= c.attrs["success_rate"] <= 1.0
                assert c.attrs["mean_steps_ci"].shape == (2,)
                assert c["steps"].shape == (8,) and c["failure"].shape == (8,)
        # on flat floor the target gait walks: every controller with zero error is open loop
        assert ev["flat/open_loop"].attrs["success_rate"] == 1.0
    figs = tmp_path / "figs"
    assert CliRunner().invoke(app, ["plot", str(out), "-o", str(figs)]).exit_code == 0
    assert (figs / "success_by_floor.png").exists()


def test_evaluate_json_describes_the_written_evaluation(tmp_path, policy_file):
    import json

    out = tmp_path / "ev.h5"
    exp = short_experiment(tmp_path)
    r = CliRunner().invoke(
        app, ["evaluate", str(exp), "--policy", str(policy_file), "-o", str(out), "--json"]
    )
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["provenance"]["kind"] == "evaluation"
    assert 0.0 <= d["groups"]["evaluation/flat/fal"]["attributes"]["success_rate"] <= 1.0
    assert "held-out floors" in r.stderr


def test_held_out_floors_are_not_training_or_validation_floors():
    """The seed streams the learners and the evaluation draw floors from, through the functions
    that draw them, at the corners of their ranges: training seed < 999, trial < 10⁶, at most
    10⁶ held-out floors of evaluation seeds < 999, validation floors k < 10⁶."""
    from pdwctl.evaluate import held_out_seed
    from pdwctl.learning.train_fal import training_seed, validation_seed

    training = [training_seed(s, t) for s in (0, 998) for t in (0, 10**6 - 1)]
    held_out = [held_out_seed(s, i) for s in (0, 998) for i in (0, 10**6 - 1)]
    validation = [validation_seed(k) for k in (0, 10**6 - 1)]
    assert max(training) < min(held_out) and max(held_out) < min(validation)
    assert min(training) >= 0 and max(validation) < 2**32  # numpy seeds; the image stores u32


def test_eq16_reward_is_capped():
    from conftest import experiment

    from pdwctl.learning.train_fal import FALWalker
    from pdwctl.policy.target import TargetGait

    exp = experiment("paper-uneven")
    target = TargetGait(np.zeros((3, 4)), np.zeros((3, 6)), np.zeros(4))
    w = FALWalker(exp, target, 0)
    assert w.reward(1.0, 1.0) == 0.0
    assert w.reward(2.0, 1.0) == pytest.approx(np.exp(-1.0) - 1.0)
    assert w.reward(1.0, 30.0) == exp.fal.reward_cap


def test_fal_trained_on_moderate_floors_walks_them_on_unseen_seeds(tmp_path, learned_gait):
    """experiments/fal-moderate.yaml (400 trials on ±1 cm floors) was run on seeds 0–3 only
    (42–83 % of 200 held-out floors); seeds 4 and 5 must still walk far more held-out ±1 cm
    floors than the open-loop gait does, and on average at least 30 %."""
    import yaml

    data = yaml.safe_load((EXPERIMENTS / "fal-moderate.yaml").read_text())
    data["evaluate"] = {"terrains": 50, "ranges": [["uniform", -0.01, 0.01]]}
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump(data))
    rates = []
    for seed in ("4", "5"):
        policy, table = tmp_path / f"fal{seed}.h5", tmp_path / f"eval{seed}.h5"
        for args in (
            ["train-fal", str(exp), "--gait", str(learned_gait), "--seed", seed, "-o", str(policy)],
            ["evaluate", str(exp), "--policy", str(policy), "-o", str(table)],
        ):
            result = CliRunner().invoke(app, args)
            assert result.exit_code == 0, result.output
        with h5py.File(table) as f:
            g = f["evaluation/uniform_-0.01_0.01"]
            fal, open_loop = (float(g[c].attrs["success_rate"]) for c in ("fal", "open_loop"))
        assert fal >= open_loop + 0.1, (seed, fal, open_loop)
        rates.append(fal)
    assert np.mean(rates) >= 0.3, rates


def test_flat_floor_check_tells_a_policy_that_breaks_the_gait(gait_file):
    from conftest import experiment

    from pdwctl import results
    from pdwctl.learning.train_fal import flat_floor_check
    from pdwctl.policy.target import target_from

    exp = experiment("paper-uneven")
    target = target_from(results.read_gait(gait_file))
    cfg = exp.fal
    sizes = [len(cfg.phi_hip), len(cfg.k_hip), len(cfg.phi_knee)]

    def everywhere(indices):
        w = [np.zeros((81, n)) for n in sizes]
        for k, i in enumerate(indices):
            w[k][:, i] = 1.0
        return w

    zero = [cfg.phi_hip.index(0.0), cfg.k_hip.index(0.0), cfg.phi_knee.index(0.0)]
    assert flat_floor_check(exp, target, everywhere(zero)).steps == cfg.steps_per_trial
    hard_back = [0, zero[1], zero[2]]  # φ̄ hip −1.2 rad in every rule
    assert flat_floor_check(exp, target, everywhere(hard_back)).steps < cfg.steps_per_trial


def test_a_fixed_floor_is_the_same_every_trial_and_fresh_ones_differ():
    from conftest import experiment

    from pdwctl.config import apply_overrides
    from pdwctl.learning.train_fal import FALWalker
    from pdwctl.policy.target import TargetGait

    target = TargetGait(np.zeros((3, 4)), np.zeros((3, 6)), np.zeros(4))
    fresh = FALWalker(experiment("paper-uneven"), target, 0)
    assert fresh.floor(0).kind == "steps"  # docs/learning.md: the paper's floor
    assert not np.array_equal(fresh.floor(0).footholds(5), fresh.floor(1).footholds(5))
    exp = apply_overrides(
        experiment("paper-uneven"), {"fal.floors": "fixed", "fal.fixed_floor_seed": 7}
    )
    fixed = FALWalker(exp, target, 3)
    assert fixed.floor(0) == fixed.floor(99) == Terrain(kind="steps", seed=7)


def test_rule_bases_give_each_phase_and_step_its_own_block():
    from conftest import experiment

    from pdwctl.config import apply_overrides
    from pdwctl.learning.train_fal import block_of, block_truth_values, rule_blocks

    cfg = experiment("paper-uneven").fal
    assert rule_blocks(cfg) == 1 and block_of(cfg, 7, 3) == 0
    cfg = apply_overrides(experiment("paper-uneven"), {"fal.rule_bases": "per_phase_and_step"}).fal
    assert rule_blocks(cfg) == 60
    assert block_of(cfg, 0, 1) == 0 and block_of(cfg, 2, 3) == 8 and block_of(cfg, 99, 1) == 57
    alpha = block_truth_values(np.zeros(4), np.array(cfg.centres), 8, 60)
    assert alpha.shape == (60 * 81,) and alpha.sum() == pytest.approx(1.0)
    assert alpha[8 * 81 : 9 * 81].sum() == pytest.approx(1.0)


def test_a_policy_with_per_phase_rules_is_not_exported_as_the_papers(tmp_path, gait_file):
    import yaml

    data = yaml.safe_load((EXPERIMENTS / "paper-uneven.yaml").read_text())
    data["fal"] = {"variant": "paper", "trials": 2, "steps_per_trial": 4, "rule_bases": "per_phase"}
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump(data))
    policy = tmp_path / "fal.h5"
    args = ["train-fal", str(exp), "--gait", str(gait_file), "-o", str(policy)]
    assert CliRunner().invoke(app, args).exit_code == 0
    with h5py.File(policy) as f:
        assert f["fal/advantages/phi_hip"].shape == (243, 7)
    result = CliRunner().invoke(app, ["export", str(policy), "-o", str(tmp_path / "x.pdwc")])
    assert result.exit_code == 6 and "81 rules" in result.stderr
    ev = tmp_path / "ev.h5"
    data["evaluate"] = {"terrains": 2, "steps": 4, "ranges": [["steps", -0.005, 0.005]]}
    plain = tmp_path / "plain.yaml"  # evaluated under another experiment: the policy's own rules
    data["fal"] = {"variant": "paper", "trials": 2}
    plain.write_text(yaml.safe_dump(data))
    result = CliRunner().invoke(
        app, ["evaluate", str(plain), "--policy", str(policy), "-o", str(ev)]
    )
    assert result.exit_code == 0, result.output


def test_keep_best_holds_the_best_validated_advantages_never_worse_than_the_start(gait_file):
    """fal.keep 'best' (the default): /fal holds the advantages of the best validation, which
    is at least eq. 17's start; 'last' keeps the final trial's and validates nothing."""
    from conftest import experiment

    from pdwctl import results
    from pdwctl.config import apply_overrides
    from pdwctl.learning.train_fal import FALWalker, train_fal
    from pdwctl.policy.target import target_from

    target = target_from(results.read_gait(gait_file))
    over = {"fal.trials": 25, "fal.validate_every": 10, "fal.validation_floors": 4}
    exp = apply_overrides(experiment("paper-uneven"), over)
    run = train_fal(exp, target, 11)
    assert [t for t, _ in run.validation] == [0, 10, 20, 25]
    scores = dict(run.validation)
    assert scores[run.kept_at] == max(scores.values()) >= scores[0]
    walker = FALWalker(exp, target, 11)
    for lr, w in zip(walker.fal.learners, run.w, strict=True):
        lr.w_[...] = w
    assert walker.validate(walker.validation_floors()) == scores[run.kept_at]
    seeds = {t.seed for t in walker.validation_floors()}
    assert not seeds & {walker.floor(k).seed for k in range(25)}  # not a training floor

    last = train_fal(apply_overrides(exp, {"fal.keep": "last"}), target, 11)
    assert last.validation == [] and last.kept_at is None
    assert last.steps == run.steps  # validation walks draw nothing from the learner's stream


@pytest.mark.parametrize(
    ("overrides", "seed"),
    [
        ({"fal.trials": 40, "fal.validate_every": 8, "fal.validation_floors": 5}, 4),
        ({"fal.trials": 40, "fal.low": -0.01, "fal.high": 0.01, "fal.validation_floors": 4}, 9),
        (
            {
                "fal.trials": 30,
                "fal.rule_bases": "per_phase_and_step",
                "fal.decisions": "per_step",
                "fal.steps_per_trial": 8,
                "fal.low": -0.01,
                "fal.high": 0.01,
                "fal.validation_floors": 3,
            },
            5,
        ),
        (
            {
                "fal.trials": 40,
                "fal.floors": "fixed",
                "fal.fixed_floor_seed": 7,
                "fal.rule_bases": "per_phase",
                "fal.keep": "last",
                "fal.epsilon": 0.4,
                "fal.reward_cap": 0.2,
            },
            6,
        ),
    ],
    ids=["paper", "1cm", "per-step-bases", "fixed-floor"],
)
def test_the_compiled_trial_is_the_python_trial_bit_for_bit(
    gait_file, overrides, seed, monkeypatch
):
    """train_fal through the compiled trial and validation, and through their oracles
    (tests/oracles.py): the same returns, steps, validations and advantages."""
    import oracles
    from conftest import experiment

    from pdwctl import results
    from pdwctl.config import apply_overrides
    from pdwctl.learning.train_fal import FALWalker, train_fal
    from pdwctl.policy.target import target_from

    target = target_from(results.read_gait(gait_file))
    exp = apply_overrides(experiment("paper-uneven"), overrides)
    compiled = train_fal(exp, target, seed)
    with monkeypatch.context() as mp:
        mp.setattr(FALWalker, "trial", oracles.fal_trial)
        mp.setattr(FALWalker, "validate", oracles.fal_validate)
        python = train_fal(exp, target, seed)
    assert compiled.returns == python.returns and compiled.steps == python.steps
    assert sum(compiled.steps) > compiled.trials  # the trials walked, not only fell
    assert compiled.validation == python.validation and compiled.kept_at == python.kept_at
    for a, b in zip(compiled.w, python.w, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_start_line_names_the_training_floors_whatever_terrain_says(tmp_path, gait_file):
    """train-fal trains on fal.kind/low/high (and fal.floors), not on `terrain:`; the start
    line said neither, so `train-fal paper-flat` looked like training on flat floor."""
    out = tmp_path / "f.h5"
    args = ["train-fal", "paper-flat", "--gait", str(gait_file), "-o", str(out)]
    sets = ["--set", "fal.trials=1", "--set", "fal.kind=uniform", "--set", "fal.low=-0.01"]
    r = CliRunner().invoke(app, [*args, *sets, "--set", "fal.floors=fixed"])
    assert r.exit_code == 0, r.output
    start = next(line for line in r.stderr.splitlines() if line.startswith("fal: experiment"))
    assert "training on one uniform -1…+2 cm floor (seed 0) every trial" in start, start


def test_train_fal_resumes_an_interrupted_file_to_the_numbers_of_an_unbroken_run(
    found_gait, tmp_path, monkeypatch
):
    """train-fal had no --resume (issue 33): a run stopped by Ctrl-C after 6 trials and
    continued with `--resume FILE` (written back to FILE) holds the curves and advantages of
    one that ran its 30 trials unbroken; another seed or target is refused."""
    from pdwctl.learning.train_fal import FALWalker

    exp = str(EXPERIMENTS / "fal-moderate.yaml")
    sets = ["--set", "fal.trials=30", "--set", "fal.steps_per_trial=8", "--set", "fal.keep=best"]
    sets += ["--set", "fal.validate_every=10", "--set", "fal.validation_floors=2"]
    base = ["train-fal", exp, "--gait", str(found_gait), *sets]
    straight, cut = tmp_path / "straight.h5", tmp_path / "cut.h5"
    assert CliRunner().invoke(app, [*base, "-o", str(straight)]).exit_code == 0
    real, calls = FALWalker.trial, {"n": 0}

    def ctrl_c_in_the_seventh(self, terrain):
        calls["n"] += 1
        if calls["n"] == 7:
            raise KeyboardInterrupt
        return real(self, terrain)

    with monkeypatch.context() as mp:
        mp.setattr(FALWalker, "trial", ctrl_c_in_the_seventh)
        stopped = CliRunner().invoke(app, [*base, "-o", str(cut)])
    assert stopped.exit_code == 130 and f"--resume {cut} --set fal.trials=30" in stopped.stderr
    other = CliRunner().invoke(app, [*base, "--resume", str(cut), "--seed", "4"])
    assert other.exit_code == 1 and "continues seed 0" in other.stderr
    resumed = CliRunner().invoke(app, [*base, "--resume", str(cut)])
    assert resumed.exit_code == 0, resumed.output
    with h5py.File(straight) as a, h5py.File(cut) as b:
        for name in ("learning/return", "learning/steps", "learning/validation"):
            np.testing.assert_array_equal(a[name][()], b[name][()])
        for out in ("phi_hip", "k_hip", "phi_knee"):
            name = f"fal/advantages/{out}"
            np.testing.assert_array_equal(a[name][()], b[name][()])
        assert a["learning"].attrs["kept_at"] == b["learning"].attrs["kept_at"]
    done = CliRunner().invoke(app, [*base, "--resume", str(cut), "-o", str(tmp_path / "x.h5")])
    assert done.exit_code == 1 and "raise it to continue" in done.stderr


def test_the_focused_variant_resumes_to_the_numbers_of_an_unbroken_run(
    found_gait, tmp_path, monkeypatch
):
    """fal.variant 'focused' (the default) refused --resume: a run stopped by Ctrl-C in its
    6th trial and resumed holds the curves, values, known rules and greedy walk of one that
    ran its 20 trials unbroken."""
    from pdwctl.learning.focused import FocusedLearner

    exp = str(EXPERIMENTS / "fal-moderate.yaml")
    sets = ["--set", "fal.variant=focused", "--set", "fal.trials=20"]
    sets += ["--set", "fal.steps_per_trial=8"]
    base = ["train-fal", exp, "--gait", str(found_gait), *sets]
    straight, cut = tmp_path / "straight.h5", tmp_path / "cut.h5"
    assert CliRunner().invoke(app, [*base, "-o", str(straight)]).exit_code == 0
    real, calls = FocusedLearner.trial, {"n": 0}

    def ctrl_c_in_the_sixth(self, terrain):
        calls["n"] += 1
        if calls["n"] == 6:
            raise KeyboardInterrupt
        return real(self, terrain)

    with monkeypatch.context() as mp:
        mp.setattr(FocusedLearner, "trial", ctrl_c_in_the_sixth)
        stopped = CliRunner().invoke(app, [*base, "-o", str(cut)])
    assert stopped.exit_code == 130 and f"--resume {cut}" in stopped.stderr, stopped.output
    with h5py.File(cut) as f:
        assert f["learning/return"].shape == (5,)
    resumed = CliRunner().invoke(app, [*base, "--resume", str(cut)])
    assert resumed.exit_code == 0, resumed.output
    with h5py.File(straight) as a, h5py.File(cut) as b:
        names = ("learning/return", "learning/steps", "learning/success", "fal/known")
        for name in (*names, "fal/advantages/joint", "trajectory/q", "trajectory/t"):
            np.testing.assert_array_equal(a[name][()], b[name][()], err_msg=name)
        assert a["learning"].attrs["learned_at"] == b["learning"].attrs["learned_at"]


PAPER_KEEPING_BEST = {"fal.variant": "paper", "fal.keep": "best", "fal.validate_every": 4}


@pytest.mark.parametrize(
    "variant",
    [
        pytest.param({"fal.variant": "focused"}, id="focused"),
        pytest.param({**PAPER_KEEPING_BEST, "fal.validation_floors": 2}, id="paper-keep-best"),
    ],
)
def test_a_multi_seed_file_cut_short_resumes_to_the_numbers_of_an_unbroken_run(
    found_gait, tmp_path, variant
):
    """A train-fal --seeds 3 file a stop signal cut short (seed 0 whole, seed 1 stopped after
    5 trials, seed 2 not started), resumed with --resume FILE: written back to FILE, every
    dataset and attribute that of the three seeds run unbroken."""
    from conftest import result_datasets

    from pdwctl.app.commands import Inputs, TrainFal
    from pdwctl.app.core import SeedRuns
    from pdwctl.app.flows import trained_fal
    from pdwctl.config import apply_overrides, load_experiment
    from pdwctl.learning.train_fal import train_fal

    path = EXPERIMENTS / "fal-moderate.yaml"
    fields = {"fal.trials": 12, "fal.steps_per_trial": 8, **variant}
    sets = [a for k, v in fields.items() for a in ("--set", f"{k}={v}")]
    exp = apply_overrides(load_experiment(path), fields)
    target = TrainFal(exp, Inputs(gait=found_gait)).target

    def stop_after_5(n, *_):
        if n == 5:
            raise KeyboardInterrupt

    whole, part = train_fal(exp, target, 0), train_fal(exp, target, 1, stop_after_5)
    assert part.interrupted and part.trials == 5 and whole.trials == 12
    cut = tmp_path / "cut.h5"
    got = SeedRuns([whole, part], [2])
    done = trained_fal(exp, target, got, cut, path, found_gait, sets)
    assert f"resume with: pdwctl train-fal {path} --gait {found_gait} --resume {cut}" in (
        done.stopped
    )
    base = ["train-fal", str(path), "--gait", str(found_gait), *sets]
    resumed = CliRunner().invoke(app, [*base, "--resume", str(cut)])
    assert resumed.exit_code == 0, resumed.output
    straight = tmp_path / "straight.h5"
    assert CliRunner().invoke(app, [*base, "--seeds", "3", "-o", str(straight)]).exit_code == 0
    a, b = result_datasets(cut), result_datasets(straight)
    assert a.keys() == b.keys()
    assert [k for k in a if a[k] != b[k]] == []
    again = CliRunner().invoke(app, [*base, "--resume", str(cut)])
    assert again.exit_code == 1 and "nothing to resume" in again.stderr
