"""Gymnasium environments of the walker (extra ``pdwctl[gym]``).

``gymnasium.make("pdwctl/WalkerPhaseEnv-v0", experiment=..., reward="gait" | "fal")``, with a
TimeLimit of 120 decisions (three per walking step of the default ``max_steps=40``).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    from ..errors import MissingExtraError

    raise MissingExtraError("pdwctl.envs needs gymnasium: pip install 'pdwctl[gym]'") from exc

from .walker_env import WalkerPhaseEnv

# A TimeLimit of three decisions per walking step of the default max_steps (40): an env made
# with another max_steps wants max_episode_steps=3 * max_steps beside it.
gymnasium.register(
    id="pdwctl/WalkerPhaseEnv-v0", entry_point=WalkerPhaseEnv, max_episode_steps=3 * 40
)

__all__ = ["WalkerPhaseEnv"]
