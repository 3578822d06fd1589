"""The oracles: each compiled trial as it was before it was compiled, phase by phase in
Python. Tests hold the package's compiled trials to them bit for bit
(tests/learning/test_learn_gait.py, test_train_fal.py), by putting them in place of the
learner's ``trial`` (and ``validate``): each takes the learner as ``self``."""

from __future__ import annotations

import numpy as np

from pdwctl.analysis import Gait
from pdwctl.learning import gait as g
from pdwctl.learning.gait import GaitLearner
from pdwctl.learning.gait_kernel import REWARD_FAIL, REWARD_GAIT, REWARD_STEP
from pdwctl.learning.train_fal import FALWalker, greedy_controller
from pdwctl.policy.target import apply_offsets
from pdwctl.walker import hybrid as hy
from pdwctl.walker.engine import Stepper, simulate
from pdwctl.walker.terrain import Terrain


def gait_trial(self: GaitLearner) -> tuple[float, int, Gait | None, tuple[int, int, int] | None]:
    """``trial`` driven from Python, one ``Stepper.advance`` per phase."""
    cfg = self.cfg
    st = Stepper(self.engine, self.s0, self.heights)
    self.q.reset()
    s = self.state(st.phase, st.y)
    a = self.q.act(s)
    total = 0.0
    used: list[list[int]] = [[-1, -1, -1]]
    while True:
        phase = st.phase
        used[-1][phase - 1] = a
        if st.advance(self.sets[phase - 1][a]) != hy.OK:
            self.q.update(s, a, REWARD_FAIL, None, None)
            return total + REWARD_FAIL, st.step, None, None
        r = 0.0
        if phase == 3:
            r = REWARD_STEP
            gait = _fixed_point(self, st, used)
            if gait is not None:
                self.q.update(s, a, REWARD_GAIT, None, None)
                return total + REWARD_GAIT, st.step, gait, tuple(used[-1])
            used.append([-1, -1, -1])
        total += r
        s2 = self.state(st.phase, st.y)
        a2 = self.q.act(s2)
        self.q.update(s, a, r, s2, a2)
        if st.step >= cfg.steps_per_trial:
            return total, st.step, None, None
        s, a = s2, a2


def _fixed_point(self: GaitLearner, st: Stepper, used: list[list[int]]) -> Gait | None:
    """A gait when the last two sections agree under the same per-phase actions."""
    same = len(used) >= 2 and used[-1] == used[-2]
    return g.detect_gait(  # looked up where tests may patch it
        st.post_heel,
        same,
        self.actions_of(tuple(used[-1])),
        self.cfg.fixed_point,
        self.refine_engine,
    )


def fal_validate(self: FALWalker, floors: list[Terrain]) -> float:
    """``validate`` through ``simulate`` and ``greedy_controller``."""
    values = [lr.values for lr in self.fal.learners]
    w = [lr.w_ for lr in self.fal.learners]
    policy = greedy_controller(w, values, self.centres, self.target, self.cfg)
    cap = self.cfg.steps_per_trial
    walks = [
        simulate(self.engine, policy, self.target.fixed_point, t, cap, record=False) for t in floors
    ]
    return float(np.mean([min(walk.steps, cap) for walk in walks]))


def fal_trial(self: FALWalker, terrain: Terrain) -> tuple[float, int]:
    """``trial`` driven from Python, one ``Stepper.advance`` and one FAL call per event."""
    cap = self.cfg.steps_per_trial
    st = Stepper(self.engine, self.target.fixed_point, terrain.footholds(cap))
    self.fal.reset()
    total = 0.0
    e_last = None
    per_step = self.cfg.decisions == "per_step"
    u = np.zeros(3)
    while True:
        phase = st.phase
        decide = phase == 1 or not per_step
        if decide:
            err = self.error(phase, st.y)
            alpha = self.alpha(st.step, phase, err)
            e_now = self.norm(err)
            if e_last is not None:
                r = self.reward(e_now, e_last)
                self.fal.update(r, alpha)
                total += r
            u = self.fal.act(alpha)
        if st.advance(apply_offsets(self.target.actions[phase - 1], u)) != hy.OK:
            self.fal.update(-1.0, None)
            return total - 1.0, st.step
        if st.step >= cap:
            err = self.error(st.phase, st.y)
            r = self.reward(self.norm(err), e_now)
            self.fal.update(r, self.alpha(st.step, st.phase, err))
            return total + r, st.step
        if decide:
            e_last = e_now
