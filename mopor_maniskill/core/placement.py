"""Placing objects on receptacle surfaces without overlap (pure numpy).

Used by the default episode and by the benchmark generator. Receptacle yaws are multiples of
90 degrees, so surface and object footprints are axis-aligned rectangles in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .episode import Placement, ReceptacleSpec, SurfaceSpec

__all__ = ["SurfaceOccupancy", "SurfaceSlot", "footprint_rect", "sample_placement", "surface_rect"]

Rect = tuple[float, float, float, float]


@dataclass(frozen=True)
class SurfaceSlot:
    """A (receptacle, surface) pair objects can be put on."""

    receptacle: ReceptacleSpec
    surface: SurfaceSpec

    @property
    def key(self) -> tuple[str, str]:
        return (self.receptacle.id, self.surface.id)


def _yaw_extents(yaw: float, sx: float, sy: float) -> tuple[float, float]:
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return ((c * sx + s * sy) / 2, (s * sx + c * sy) / 2)


def surface_rect(rec: ReceptacleSpec, surf: SurfaceSpec) -> Rect:
    """World axis-aligned rectangle (x0, y0, x1, y1) of a surface with all joints closed."""
    cx, cy = rec.pose.transform(surf.cx, surf.cy)
    ex, ey = _yaw_extents(rec.pose.yaw, 2 * surf.hx, 2 * surf.hy)
    return (cx - ex, cy - ey, cx + ex, cy + ey)


def footprint_rect(x: float, y: float, yaw: float, size: tuple[float, float, float]) -> Rect:
    ex, ey = _yaw_extents(yaw, size[0], size[1])
    return (x - ex, y - ey, x + ex, y + ey)


def _overlaps(a: Rect, b: Rect, pad: float) -> bool:
    return not (a[2] + pad <= b[0] or b[2] + pad <= a[0] or a[3] + pad <= b[1] or b[3] + pad <= a[1])


class SurfaceOccupancy:
    """Footprints already placed per surface, keyed by an owner id, to keep new objects apart.

    Adding under an id that is already on the surface replaces that footprint.
    """

    def __init__(self, gap_m: float = 0.03):
        self.gap_m = gap_m
        self._rects: dict[tuple[str, str], dict[object, Rect]] = {}

    def add(self, key: tuple[str, str], owner, rect: Rect) -> None:
        self._rects.setdefault(key, {})[owner] = rect

    def remove(self, key: tuple[str, str], owner) -> None:
        self._rects.get(key, {}).pop(owner, None)

    def hits(self, key: tuple[str, str], rect: Rect, ignore=()) -> list:
        """Owners whose footprints on ``key`` come closer than the gap to ``rect``."""
        return [o for o, r in self._rects.get(key, {}).items() if o not in ignore and _overlaps(rect, r, self.gap_m)]

    def free(self, key: tuple[str, str], rect: Rect) -> bool:
        return not self.hits(key, rect)

    def rects(self, key: tuple[str, str]) -> list[Rect]:
        return list(self._rects.get(key, {}).values())


def sample_placement(slot: SurfaceSlot, size: tuple[float, float, float], occupancy: SurfaceOccupancy,
                     rng: np.random.Generator, tries: int = 30) -> Placement | None:
    """A free resting placement for an object of ``size`` on ``slot``, or None if none fits."""
    rec, surf = slot.receptacle, slot.surface
    if size[2] > surf.max_height:
        return None
    yaw = rec.pose.yaw
    sx0, sy0, sx1, sy1 = surface_rect(rec, surf)
    ex, ey = _yaw_extents(yaw, size[0], size[1])
    lo_x, hi_x = sx0 + ex, sx1 - ex
    lo_y, hi_y = sy0 + ey, sy1 - ey
    if hi_x < lo_x or hi_y < lo_y:
        return None
    for _ in range(tries):
        x = round(float(rng.uniform(lo_x, hi_x)), 4)
        y = round(float(rng.uniform(lo_y, hi_y)), 4)
        rect = (x - ex, y - ey, x + ex, y + ey)
        if occupancy.free(slot.key, rect):
            z = round(surf.z + size[2] / 2, 4)
            return Placement(rec.id, surf.id, (x, y, z), round(float(yaw), 6))
    return None
