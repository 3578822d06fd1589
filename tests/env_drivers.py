"""learn-gait's and train-fal's learners driven through the Gymnasium environment, as a
cross-check: the env is an independent copy of the phase-decision task, and these drivers must
give the direct paths' numbers exactly (tests/envs/test_env.py). Any other learner can then be
compared with ours on equal terms: same observations, same rewards.
"""

from __future__ import annotations

import numpy as np

from pdwctl.config import Experiment
from pdwctl.envs.walker_env import WalkerPhaseEnv
from pdwctl.learning.gait import GaitLearner, GaitLearning, q_learner
from pdwctl.learning.gait_kernel import REWARD_GAIT


def q_lambda_via_env(exp: Experiment, seed: int) -> GaitLearning:
    """learn-gait's trials, driven through ``WalkerPhaseEnv(reward="gait")``."""
    cfg = exp.learn_gait
    env = WalkerPhaseEnv(exp, reward="gait", max_steps=cfg.steps_per_trial, normalized=False)
    sets = cfg.actions.arrays()
    bins = cfg.energy_bins.count
    q = q_learner(cfg, np.random.default_rng(seed))
    valid = q.valid

    def state(obs: np.ndarray) -> int:
        phase = int(np.argmax(obs[:3]))
        return phase * bins + min(int(obs[3] / cfg.energy_bins.width), bins - 1)

    out = GaitLearning(seed=seed, q=q.q_, valid=valid)
    judge = GaitLearner(exp, seed)  # learn-gait's stopping rule: the greedy episode settles
    for trial in range(1, cfg.trials + 1):
        obs, _ = env.reset(seed=seed)
        q.reset()
        s = state(obs)
        a = q.act(s)
        total = 0.0
        while True:
            phase = int(np.argmax(obs[:3]))
            obs, r, term, trunc, info = env.step(env.unscale(sets[phase][a]))
            total += r
            if term:
                q.update(s, a, r, None, None)
                break
            s2 = state(obs)
            a2 = q.act(s2)
            q.update(s, a, r, s2, a2)
            if trunc:
                break
            s, a = s2, a2
        found = term and r == REWARD_GAIT
        out.returns.append(total)
        out.steps.append(info["steps"])
        out.success.append(found)
        if found:
            judge.q.q_[...] = q.q_
            settled = judge.settled()
            if settled is not None:
                out.gait, out.action_index, out.settled_distance = settled
                out.trials_to_gait = trial
                break
    out.q = q.q_.copy()
    return out


def fal_via_env(exp: Experiment, gait: dict[str, np.ndarray], seed: int) -> list[np.ndarray]:
    """train-fal's trials (same floors, same eq. 17 start), driven through the env.

    Returns the three advantage tables.
    """
    from pdwctl.learning.train_fal import FALWalker
    from pdwctl.policy.fis import truth_values
    from pdwctl.policy.target import apply_offsets, target_from

    target = target_from(gait)
    walker = FALWalker(exp, target, seed)
    walker.initialise()
    fal = walker.fal
    env = WalkerPhaseEnv(
        exp, reward="fal", max_steps=exp.fal.steps_per_trial, gait=gait, normalized=False
    )
    for trial in range(exp.fal.trials):
        obs, _ = env.reset(seed=seed, options={"terrain": walker.floor(trial)})
        fal.reset()
        u = fal.act(truth_values(obs[4:], walker.centres))
        while True:
            phase = int(np.argmax(obs[:3]))
            a = apply_offsets(target.actions[phase], u)
            obs, r, term, trunc, _ = env.step(env.unscale(a))
            if term:
                fal.update(-1.0, None)
                break
            alpha = truth_values(obs[4:], walker.centres)
            fal.update(r, alpha)
            if trunc:
                break
            u = fal.act(alpha)
    return [lr.w_.copy() for lr in fal.learners]
