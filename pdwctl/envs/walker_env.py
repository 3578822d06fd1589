"""``WalkerPhaseEnv``: one ``step()`` per phase decision of the paper's walker.

Action: [k1, k3, k4, φ̄1, φ̄3, φ̄4] scaled to [−1, 1]: −1 … 1 maps linearly onto the ranges
[0, k_max]³ × [−φ_max, φ_max]³ (``scale`` and ``unscale`` convert). With ``normalized=False``
the action space is those ranges themselves, for learners with their own (physical) action
sets: a float round trip through the scaling can tip an outcome, and one changed trial
changes everything learned after it.
Observation: phase one-hot (3), K = ½ m |v_com|² (J), and the FAL inputs θ_p^d − θ (4).
Reward: "gait" is stage 1's (−1 fall, +1 a step, +100 a stable fixed point, which ends the
episode); "fal" is eq. 16 (−1 fall, exp(−ΔE) − 1 capped, per event) over floors drawn from
``self.np_random``. ``terminated`` on a failure (or a gait found), ``truncated`` at the step cap.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ..analysis import find_gait
from ..config import Experiment, load_experiment
from ..learning.fal_kernel import eq16_reward, section_error
from ..learning.gait import detect_gait, refine_engine
from ..learning.gait_kernel import REWARD_FAIL, REWARD_GAIT, REWARD_STEP
from ..policy.target import TargetGait
from ..walker import hybrid as hy
from ..walker import model as m
from ..walker.engine import Stepper, section_of
from ..walker.terrain import Terrain

# observation bounds: phase one-hot, K (J), angle errors (rad), rate errors (rad/s); the
# failure checks end an episode long before a walker gets near them
OBS_LOW = np.array([0.0, 0.0, 0.0, 0.0, -2 * np.pi, -2 * np.pi, -100.0, -100.0])
OBS_HIGH = np.array([1.0, 1.0, 1.0, 1e4, 2 * np.pi, 2 * np.pi, 100.0, 100.0])


class WalkerPhaseEnv(gym.Env):
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        experiment: str | Path | Experiment | None = None,
        reward: str = "gait",
        max_steps: int = 40,
        gait: dict[str, np.ndarray] | None = None,
        normalized: bool = True,
        k_max: float = 20.0,
        phi_max: float = 1.5,
        render_mode: str | None = None,
    ) -> None:
        if reward not in ("gait", "fal"):
            raise ValueError("reward must be 'gait' or 'fal'")
        self.exp = (
            experiment
            if isinstance(experiment, Experiment)
            else load_experiment(experiment or "paper-flat")
        )
        self.reward_kind = reward
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.engine = self.exp.engine()
        self.refine_engine = refine_engine(self.exp)
        if gait is None:
            g = find_gait(self.engine, self.exp.actions.array(), self.exp.initial.section())
            gait = {"state": g.state, "actions": g.actions, "fixed_point": g.fixed_point}
        self.target = TargetGait(
            np.asarray(gait["state"]), np.asarray(gait["actions"]), np.asarray(gait["fixed_point"])
        )
        self.states = np.ascontiguousarray(self.target.state, dtype=np.float64)  # θ_p^d
        self.widths = np.ascontiguousarray(self.exp.fal.widths(), dtype=np.float64)
        self.low = np.array([0, 0, 0, -phi_max, -phi_max, -phi_max], dtype=np.float64)
        self.high = np.array([k_max] * 3 + [phi_max] * 3, dtype=np.float64)
        self.normalized = normalized
        if normalized:
            self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float64)
        else:  # physical units: learners with their own action sets, bit-exact
            self.action_space = gym.spaces.Box(self.low, self.high, dtype=np.float64)
        self.observation_space = gym.spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float64)
        self.stepper: Stepper | None = None
        self._done = False

    # --- gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options and "terrain" in options:
            terrain = options["terrain"]
            start = (
                self.target.fixed_point
                if self.reward_kind == "fal"
                else (self.exp.initial.section())
            )
        elif self.reward_kind == "fal":
            terrain = Terrain(
                kind=self.exp.fal.kind,
                low=self.exp.fal.low,
                high=self.exp.fal.high,
                seed=int(self.np_random.integers(2**31)),
            )
            start = self.target.fixed_point
        else:
            terrain = self.exp.terrain.to_terrain()
            start = self.exp.initial.section()
        self.terrain = terrain
        self.stepper = Stepper(
            self.engine,
            start,
            terrain.footholds(self.max_steps),
            record=self.render_mode == "rgb_array",
        )
        self._used: list[np.ndarray] = [np.full((3, 6), np.nan)]
        self._e_last = self._error_norm()
        self._done = False
        return self._obs(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        st = self.stepper
        if st is None or self._done:
            raise RuntimeError(
                "WalkerPhaseEnv.step() after the episode ended (or before reset()): call reset()"
            )
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape or np.isnan(a).any():
            raise ValueError(
                f"action {action!r}: expected {self.action_space.shape[0]} numbers, none NaN "
                "(out-of-range values are clipped)"
            )
        if self.normalized:
            a = self.scale(np.clip(a, -1.0, 1.0))
        else:
            a = np.clip(a, self.low, self.high)
        phase = st.phase
        self._used[-1][phase - 1] = a
        code = st.advance(a)
        if code != hy.OK:
            self._done = True
            return self._obs(), REWARD_FAIL, True, False, self._info()
        reward, terminated = 0.0, False
        if self.reward_kind == "gait":
            if phase == 3:
                reward = REWARD_STEP
                if self._stable_fixed_point():
                    reward, terminated = REWARD_GAIT, True
                self._used.append(np.full((3, 6), np.nan))
        else:
            e_now = self._error_norm()
            reward = eq16_reward(e_now, self._e_last, self.exp.fal.reward_cap)
            self._e_last = e_now
        truncated = not terminated and st.step >= self.max_steps
        self._done = terminated or truncated
        return self._obs(), reward, terminated, truncated, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.stepper is None:
            return None
        from ..plots import _pyplot, stick_figure

        plt = _pyplot()
        q, _ = m.full_state(self.stepper.y, self.stepper.par)
        pts = stick_figure(q, self.exp)
        fig, ax = plt.subplots(figsize=(4, 3), dpi=64)
        for key, colour in (("stance", "tab:blue"), ("swing", "tab:orange"), ("trunk", "0.3")):
            if pts[key].size:
                ax.plot(pts[key][:, 0], pts[key][:, 1], color=colour, lw=3)
        for arc in pts["arcs"]:
            ax.plot(arc[:, 0], arc[:, 1], color="0.2", lw=2)
        ax.axhline(0.0, color="0.2", lw=1)
        ax.set_xlim(q[0] - 1.0, q[0] + 1.0)
        ax.set_ylim(-0.2, 1.2)
        ax.set_aspect("equal")
        ax.axis("off")
        fig.canvas.draw()
        image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        return image

    # --- helpers
    def scale(self, u: np.ndarray) -> np.ndarray:
        """An action of the action space → physical settings."""
        if not self.normalized:
            return np.asarray(u)
        return self.low + (np.asarray(u) + 1.0) * 0.5 * (self.high - self.low)

    def unscale(self, a: np.ndarray) -> np.ndarray:
        """Physical settings → an action of the action space."""
        if not self.normalized:
            return np.asarray(a)
        return 2.0 * (np.asarray(a) - self.low) / (self.high - self.low) - 1.0

    def _obs(self) -> np.ndarray:
        st = self.stepper
        onehot = np.zeros(3)
        onehot[st.phase - 1] = 1.0
        k = m.com_kinetic_energy(st.y, st.par)
        err = self.target.state[st.phase - 1] - section_of(st.y)
        # within the space's bounds (a walker that still stands is far inside them)
        return np.clip(np.concatenate([onehot, [k], err]), OBS_LOW, OBS_HIGH)

    def _error_norm(self) -> float:
        st = self.stepper
        return section_error(self.states, st.phase, st.y, self.widths, np.empty(4))

    def _stable_fixed_point(self) -> bool:
        """docs/learning.md's detection, exactly as learn-gait applies it."""
        used = self._used
        same = len(used) >= 2 and np.array_equal(used[-1], used[-2])
        gait = detect_gait(
            self.stepper.post_heel,
            same,
            used[-1],
            self.exp.learn_gait.fixed_point,
            self.refine_engine,
        )
        return gait is not None

    def _info(self) -> dict[str, Any]:
        st = self.stepper
        return {"phase": st.phase, "steps": st.step, "failure": st.failure}
