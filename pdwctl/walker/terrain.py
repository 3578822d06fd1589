"""Foothold heights per step (docs/model.md, Terrain)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Terrain:
    """A floor of footholds; foothold 0 is where the walk starts, −1 where the trailing foot is.

    Footholds −1 and 0 are at the datum. Both random kinds draw d_k, k ≥ 1, in order from a
    seeded generator, uniform in [low, high], so the first n heights do not depend on how many
    are asked for:
    - ``steps`` (the paper's floor as docs/model.md reads it): each foothold's height changes from
      the last one's by d_k, h_k = h_{k−1} + d_k;
    - ``uniform`` (harder): each foothold's height is d_k itself, so consecutive footholds
      differ by up to high − low.
    """

    kind: str = "flat"  # "flat", "steps", "uniform" or "list"
    low: float = -0.04  # m
    high: float = 0.02  # m
    seed: int = 0
    heights: tuple[float, ...] = ()  # m, footholds 1, 2, ... of a "list" floor

    def footholds(self, n: int) -> np.ndarray:
        """Heights of footholds −1, 0, 1, ..., n (n + 2 values), m."""
        h = np.zeros(n + 2)
        if self.kind in ("uniform", "steps"):
            d = np.random.default_rng(self.seed).uniform(self.low, self.high, size=n)
            h[2:] = np.cumsum(d) if self.kind == "steps" else d
        elif self.kind == "list":
            given = np.asarray(self.heights[:n], dtype=float)
            h[2 : 2 + given.size] = given
        return h
