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


@dataclass(frozen=True)
class FloorRange:
    """A distribution of floors, [kind, low, high] as experiments give it (evaluate.ranges,
    analyze.ranges, fal's training floors), and its two spellings: ``name``, the result
    files' key (docs/results.md: ``steps_-0.04_0.02``, ``uniform_-0.01_0.01``, ``flat``), and
    ``label``, as a reader says it ("−4/+2 cm (steps)"). ``from_name`` reads a name back."""

    kind: str
    low: float
    high: float

    @property
    def flat(self) -> bool:
        return self.kind == "flat" or self.low == self.high == 0.0

    @property
    def name(self) -> str:
        return "flat" if self.flat else f"{self.kind}_{self.low:g}_{self.high:g}"

    @property
    def span(self) -> str:
        """The heights as a reader says them: "±1 cm", "−4/+2 cm", "flat"."""
        if self.flat:
            return "flat"
        lo, hi = 100 * self.low, 100 * self.high
        return f"±{hi:g} cm" if lo == -hi else f"{lo:+g}/{hi:+g} cm".replace("-", "−")

    @property
    def label(self) -> str:
        return "flat" if self.flat else f"{self.span} ({self.kind})"

    @property
    def width(self) -> float:
        return self.high - self.low

    @classmethod
    def from_name(cls, name: str) -> FloorRange:
        """The range a result file's key names (``name``'s inverse; ValueError if it is
        not one)."""
        if name == "flat":
            return cls("flat", 0.0, 0.0)
        kind, low, high = name.rsplit("_", 2)
        return cls(kind, float(low), float(high))

    def floor(self, seed: int) -> Terrain:
        """The floor of this range drawn with ``seed`` (flat whatever the seed)."""
        return Terrain() if self.flat else Terrain(self.kind, self.low, self.high, seed)
