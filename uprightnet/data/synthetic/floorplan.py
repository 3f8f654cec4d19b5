"""A synthetic room's floor plan: its walls (:class:`Wall`) and the rectangles whose union is the
room, with the footprints already taken (:class:`Room`); what the furniture is placed against
(:mod:`~uprightnet.data.synthetic.furniture`) and the room is built from
(:mod:`~uprightnet.data.synthetic.rooms`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Room", "Wall"]


@dataclass
class Wall:
    """A wall segment from ``start`` to ``end`` (floor plane), interior on its left."""

    start: np.ndarray
    end: np.ndarray
    used_low: list[tuple[float, float]] = field(default_factory=list)  # floor-level intervals
    used_high: list[tuple[float, float]] = field(default_factory=list)  # eye-level intervals
    doors: list[tuple[float, float]] = field(default_factory=list)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def tangent(self) -> np.ndarray:
        d = (self.end - self.start) / self.length
        return np.array([d[0], d[1], 0.0])

    @property
    def inward(self) -> np.ndarray:
        t = self.tangent
        return np.array([-t[1], t[0], 0.0])

    @property
    def yaw(self) -> float:
        """Yaw of a piece whose local x runs along the wall and local y into the room."""
        t = self.tangent
        return float(np.arctan2(t[1], t[0]))

    def point(self, s: float) -> np.ndarray:
        return np.array([*(self.start + (self.end - self.start) * (s / self.length)), 0.0])

    def free(self, lo: float, hi: float, low: bool, high: bool, margin: float = 0.05) -> bool:
        if lo < margin or hi > self.length - margin:
            return False
        spans = (self.used_low if low else []) + (self.used_high if high else [])
        return all(hi + margin <= a or lo - margin >= b for a, b in spans)

    def reserve(self, lo: float, hi: float, low: bool, high: bool) -> None:
        if low:
            self.used_low.append((lo, hi))
        if high:
            self.used_high.append((lo, hi))


@dataclass
class Room:
    """The floor plan: axis-aligned rectangles ``(x0, y0, x1, y1)`` whose union is the room."""

    rects: list[tuple[float, float, float, float]]
    height: float
    walls: list[Wall]
    footprints: list[tuple[float, float, float, float]] = field(default_factory=list)  # taken AABBs

    def inside(self, box: tuple[float, float, float, float], margin: float = 0.02) -> bool:
        x0, y0, x1, y1 = box
        return any(
            x0 >= a + margin and y0 >= b + margin and x1 <= c - margin and y1 <= d - margin
            for a, b, c, d in self.rects
        )

    def clear(self, box: tuple[float, float, float, float], gap: float = 0.05) -> bool:
        x0, y0, x1, y1 = box
        return all(
            x1 + gap <= a or x0 - gap >= c or y1 + gap <= b or y0 - gap >= d for a, b, c, d in self.footprints
        )

    def try_take(self, box: tuple[float, float, float, float], gap: float = 0.05) -> bool:
        if self.inside(box) and self.clear(box, gap):
            self.footprints.append(box)
            return True
        return False

    def random_point(self, rng: np.random.Generator, margin: float) -> np.ndarray:
        areas = np.array([(c - a) * (d - b) for a, b, c, d in self.rects])
        a, b, c, d = self.rects[rng.choice(len(self.rects), p=areas / areas.sum())]
        mx, my = min(margin, 0.45 * (c - a)), min(margin, 0.45 * (d - b))
        return np.array([rng.uniform(a + mx, c - mx), rng.uniform(b + my, d - my)])
