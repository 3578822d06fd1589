"""The Gymnasium environment: the checker, determinism, and the simulator's own transitions."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import pdwctl.envs  # noqa: E402, F401  (registers the environment)
from pdwctl.walker import hybrid as hy  # noqa: E402
from pdwctl.walker.engine import Stepper  # noqa: E402


@pytest.mark.parametrize(("reward", "normalized"), [("gait", True), ("fal", True), ("gait", False)])
def test_passes_gymnasiums_env_checker_without_a_warning(reward, normalized):
    import warnings

    from gymnasium.utils.env_checker import check_env

    env = gym.make(
        "pdwctl/WalkerPhaseEnv-v0", reward=reward, render_mode="rgb_array", normalized=normalized
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if not normalized:  # physical units on purpose (bit-exact learners): the one we accept
            warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env.unwrapped)


def test_registered_with_a_time_limit_and_refuses_a_step_after_the_end():
    env = gym.make("pdwctl/WalkerPhaseEnv-v0", reward="gait")
    assert env.spec.max_episode_steps == 120
    env.reset(seed=0)
    flop = env.unwrapped.unscale(np.zeros(6))  # no springs at all: it falls
    for _ in range(200):
        _, _, term, trunc, _ = env.step(flop)
        if term or trunc:
            break
    assert term
    with pytest.raises(RuntimeError, match="call reset"):
        env.unwrapped.step(flop)
    env.reset(seed=0)
    env.step(flop)  # a reset starts a new episode


@pytest.mark.parametrize("action", [np.full(6, np.nan), np.zeros(2), np.zeros((2, 6))])
def test_an_action_of_the_wrong_shape_or_nan_is_refused_not_walked(action):
    """A NaN action was walked and scored as a fall (-1, terminated): a diverged policy's
    NaN looked like a learnable outcome. A wrong shape was NumPy's broadcast error."""
    env = gym.make("pdwctl/WalkerPhaseEnv-v0", reward="gait")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected 6 numbers, none NaN"):
        env.unwrapped.step(action)
    _, reward, *_ = env.unwrapped.step(np.zeros(6))  # the episode is still there to walk
    assert np.isfinite(reward)


def rollout(seed, reward="fal", n=30):
    env = gym.make("pdwctl/WalkerPhaseEnv-v0", reward=reward)
    obs, _ = env.reset(seed=seed)
    act = np.random.default_rng(seed)
    out = [obs]
    for _ in range(n):
        hand = env.unwrapped.exp.actions.array()[env.unwrapped.stepper.phase - 1]
        u = env.unwrapped.unscale(hand) + act.normal(0, 0.02, 6)
        obs, r, term, trunc, _ = env.step(u)
        out.append(np.append(obs, r))
        if term or trunc:
            break
    return out


def test_the_same_seed_gives_the_same_rollout():
    a, b, c = rollout(3), rollout(3), rollout(4)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert any(not np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_transitions_equal_the_simulator_step_by_step():
    env = gym.make("pdwctl/WalkerPhaseEnv-v0", reward="gait").unwrapped
    env.reset(seed=0)
    direct = Stepper(env.engine, env.exp.initial.section(), env.terrain.footholds(env.max_steps))
    actions = env.exp.actions.array()
    for _ in range(3 * 5):
        phase = direct.phase
        assert env.stepper.phase == phase
        a = actions[phase - 1]
        _, reward, term, _, info = env.step(env.unscale(a))
        assert direct.advance(env.scale(env.unscale(a))) == hy.OK
        np.testing.assert_array_equal(env.stepper.y, direct.y)
        assert not term
        assert reward == (1.0 if phase == 3 else 0.0)
    assert info["steps"] == 5


def test_a_fall_terminates_with_minus_one():
    env = gym.make("pdwctl/WalkerPhaseEnv-v0", reward="gait")
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(-np.ones(6))  # no springs at all: it cannot walk on
    for _ in range(6):
        if term:
            break
        _, r, term, trunc, info = env.step(-np.ones(6))
    assert term and not trunc and r == -1.0 and info["failure"]


def test_render_draws_the_stick_figure():
    env = gym.make("pdwctl/WalkerPhaseEnv-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0


@pytest.mark.parametrize("seed", [6, 8])
def test_q_lambda_through_the_env_gives_the_direct_paths_numbers(seed):
    from conftest import experiment
    from env_drivers import q_lambda_via_env

    from pdwctl.learning.gait import learn_gait

    exp = experiment("paper-flat")
    direct = learn_gait(exp, seed)
    via = q_lambda_via_env(exp, seed)
    assert via.trials_to_gait == direct.trials_to_gait is not None
    assert via.steps == direct.steps
    np.testing.assert_array_equal(via.q, direct.q)


def test_fal_through_the_env_gives_the_direct_paths_numbers():
    from conftest import experiment
    from env_drivers import fal_via_env

    from pdwctl.analysis import find_gait
    from pdwctl.config import apply_overrides
    from pdwctl.learning.train_fal import train_fal
    from pdwctl.policy.target import target_from

    # the env walks the learning loop; fal.keep's selection is the trainer's, above it
    exp = apply_overrides(experiment("paper-uneven"), {"fal.trials": 12, "fal.keep": "last"})
    g = find_gait(exp.engine(), exp.actions.array(), exp.initial.section())
    gait = {"state": g.state, "actions": g.actions, "fixed_point": g.fixed_point}
    direct = train_fal(exp, target_from(gait), 2)
    via = fal_via_env(exp, gait, 2)
    for a, b in zip(direct.w, via, strict=True):
        np.testing.assert_array_equal(a, b)
