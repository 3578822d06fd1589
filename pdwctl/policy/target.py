"""The target gait of stage 2 and eq. 15's corrected action."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class TargetGait:
    state: np.ndarray  # (3, 4) θ_p^d
    actions: np.ndarray  # (3, 6) A_p^d
    fixed_point: np.ndarray  # (4,)


def target_from(gait: dict[str, Any]) -> TargetGait:
    """A TargetGait from a result's /gait (or /fal/gait) arrays."""
    return TargetGait(
        state=np.asarray(gait["state"]),
        actions=np.asarray(gait["actions"]),
        fixed_point=np.asarray(gait["fixed_point"]),
    )


def apply_offsets(base: np.ndarray, u: np.ndarray) -> np.ndarray:
    """A = A_p^d + U: U = (φ̄3 offset, k3 offset, φ̄4 offset); stiffness kept ≥ 0
    (``kernel.apply_offsets_into``, imported here when first asked: reading a result's
    target gait needs no compiler)."""
    from .kernel import apply_offsets_into

    a = np.empty(6)
    apply_offsets_into(
        np.ascontiguousarray(base, dtype=np.float64),
        np.ascontiguousarray(u, dtype=np.float64),
        a,
    )
    return a
