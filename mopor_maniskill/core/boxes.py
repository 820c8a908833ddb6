"""Upright 3D boxes (yaw about +z only), their floor footprints, and vectorised overlap tests.

A :class:`Box3D` is one object's bounding box: world centre, extents in its own frame and a
heading. :class:`BoxArray` holds many boxes as arrays so that all-pairs tests over 40-100
objects are a few numpy operations. Two boxes *overlap* when their footprints (oriented
rectangles in the xy plane) and their z intervals both interpenetrate by more than a tolerance,
so boxes that merely touch, or sit on different shelves one above the other, do not collide.

``mode="aabb"`` replaces each footprint by the smallest axis-aligned rectangle enclosing it (the
paper projects boxes onto the grid and takes the enclosing rectangle); ``mode="obb"`` tests the
rotated rectangles exactly (separating-axis theorem).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "Box3D",
    "BoxArray",
    "FootprintMode",
    "boxes_overlap",
    "boxes_overlap_matrix",
    "points_in_footprints",
    "rect_overlap",
]

FootprintMode = Literal["obb", "aabb"]


@dataclass(frozen=True)
class Box3D:
    """An upright box: world ``center`` (x, y, z) in metres, ``size`` (x, y, z) extents in its
    own frame, heading ``yaw`` (radians about +z)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self):
        if len(self.center) != 3 or len(self.size) != 3:
            raise ValueError(
                f"Box3D needs 3 centre and 3 size values, got {self.center!r}, {self.size!r}"
            )
        if not all(math.isfinite(v) for v in (*self.center, *self.size, self.yaw)):
            raise ValueError(
                f"Box3D has a non-finite value: centre {self.center}, size {self.size}, "
                f"yaw {self.yaw}"
            )
        if not all(s > 0 for s in self.size):
            raise ValueError(f"Box3D size must be positive in every axis, got {self.size}")

    @property
    def half_extents(self) -> tuple[float, float, float]:
        return (self.size[0] / 2, self.size[1] / 2, self.size[2] / 2)

    @property
    def z_min(self) -> float:
        return self.center[2] - self.size[2] / 2

    @property
    def z_max(self) -> float:
        return self.center[2] + self.size[2] / 2

    def moved_to(self, center: Sequence[float], yaw: float | None = None) -> Box3D:
        """The same box with a new centre (and optionally a new heading)."""
        c = tuple(float(v) for v in center)
        return Box3D(c, self.size, self.yaw if yaw is None else float(yaw))

    def corners_xy(self) -> np.ndarray:
        """The four footprint corners, (4, 2), counter-clockwise."""
        return BoxArray.from_boxes([self]).corners_xy()[0]

    def enclosing_half_extents_xy(self) -> tuple[float, float]:
        """Half extents of the smallest axis-aligned rectangle that encloses the footprint."""
        c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
        hx, hy = self.size[0] / 2, self.size[1] / 2
        return (c * hx + s * hy, s * hx + c * hy)


@dataclass(frozen=True, eq=False)
class BoxArray:
    """Many upright boxes as arrays: ``center`` (N, 3), ``half`` (N, 3) half extents, ``yaw``
    (N,)."""

    center: np.ndarray
    half: np.ndarray
    yaw: np.ndarray

    def __post_init__(self):
        c, h, y = (
            np.asarray(self.center, float),
            np.asarray(self.half, float),
            np.asarray(self.yaw, float),
        )
        if c.ndim != 2 or c.shape[1] != 3 or h.shape != c.shape or y.shape != (c.shape[0],):
            raise ValueError(
                f"BoxArray shapes: center {c.shape}, half {h.shape}, yaw {y.shape}; "
                "want (N,3),(N,3),(N,)"
            )
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "half", h)
        object.__setattr__(self, "yaw", y)

    @classmethod
    def from_boxes(cls, boxes: Sequence[Box3D]) -> BoxArray:
        if len(boxes) == 0:
            return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        return cls(
            np.array([b.center for b in boxes], float),
            np.array([b.size for b in boxes], float) / 2,
            np.array([b.yaw for b in boxes], float),
        )

    @classmethod
    def concat(cls, parts: Sequence[BoxArray]) -> BoxArray:
        return cls(
            np.concatenate([p.center for p in parts]),
            np.concatenate([p.half for p in parts]),
            np.concatenate([p.yaw for p in parts]),
        )

    def __len__(self) -> int:
        return int(self.center.shape[0])

    def __getitem__(self, idx) -> BoxArray:
        idx = np.atleast_1d(np.arange(len(self))[idx])
        return BoxArray(self.center[idx], self.half[idx], self.yaw[idx])

    def box(self, i: int) -> Box3D:
        return Box3D(
            tuple(float(v) for v in self.center[i]),
            tuple(float(v) for v in 2 * self.half[i]),
            float(self.yaw[i]),
        )

    def aabb(self) -> BoxArray:
        """Each footprint replaced by its enclosing axis-aligned rectangle (yaw 0)."""
        c, s = np.abs(np.cos(self.yaw)), np.abs(np.sin(self.yaw))
        hx = c * self.half[:, 0] + s * self.half[:, 1]
        hy = s * self.half[:, 0] + c * self.half[:, 1]
        return BoxArray(
            self.center, np.stack([hx, hy, self.half[:, 2]], axis=1), np.zeros(len(self))
        )

    def corners_xy(self) -> np.ndarray:
        """Footprint corners, (N, 4, 2), counter-clockwise."""
        signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
        local = signs[None] * self.half[:, None, :2]
        c, s = np.cos(self.yaw)[:, None], np.sin(self.yaw)[:, None]
        x = c * local[..., 0] - s * local[..., 1]
        y = s * local[..., 0] + c * local[..., 1]
        return np.stack([x, y], axis=-1) + self.center[:, None, :2]


def rect_overlap(
    ca: np.ndarray,
    ha: np.ndarray,
    yaw_a: np.ndarray,
    cb: np.ndarray,
    hb: np.ndarray,
    yaw_b: np.ndarray,
    tol_m: float = 1e-3,
) -> np.ndarray:
    """Do oriented rectangles interpenetrate by more than ``tol_m``? Separating-axis test.

    ``ca``/``cb`` (..., 2) centres, ``ha``/``hb`` (..., 2) half extents, ``yaw_a``/``yaw_b`` (...).
    All leading shapes broadcast; returns a bool array of the broadcast shape.
    """
    ua = np.stack([np.cos(yaw_a), np.sin(yaw_a)], axis=-1)  # a's local x axis
    va = np.stack([-np.sin(yaw_a), np.cos(yaw_a)], axis=-1)  # a's local y axis
    ub = np.stack([np.cos(yaw_b), np.sin(yaw_b)], axis=-1)
    vb = np.stack([-np.sin(yaw_b), np.cos(yaw_b)], axis=-1)
    d = cb - ca
    ha_x, ha_y, hb_x, hb_y = ha[..., 0], ha[..., 1], hb[..., 0], hb[..., 1]

    def dot(p, q):
        return p[..., 0] * q[..., 0] + p[..., 1] * q[..., 1]

    ok = np.ones(
        np.broadcast_shapes(d.shape[:-1], ha_x.shape, hb_x.shape, np.shape(yaw_a), np.shape(yaw_b)),
        bool,
    )
    for axis, r_self, is_a in (
        (ua, ha_x, True),
        (va, ha_y, True),
        (ub, hb_x, False),
        (vb, hb_y, False),
    ):
        if is_a:
            r_other = hb_x * np.abs(dot(ub, axis)) + hb_y * np.abs(dot(vb, axis))
        else:
            r_other = ha_x * np.abs(dot(ua, axis)) + ha_y * np.abs(dot(va, axis))
        ok &= np.abs(dot(d, axis)) < r_self + r_other - tol_m
    return ok


def _z_overlap(ca_z, ha_z, cb_z, hb_z, tol_m):
    return np.minimum(ca_z + ha_z, cb_z + hb_z) - np.maximum(ca_z - ha_z, cb_z - hb_z) > tol_m


def boxes_overlap(
    a: BoxArray, b: BoxArray, tol_m: float = 1e-3, mode: FootprintMode = "obb"
) -> np.ndarray:
    """Element-wise overlap of equally long arrays ``a[k]`` vs ``b[k]``, (N,) bool."""
    if len(a) != len(b):
        raise ValueError(f"boxes_overlap needs equal lengths, got {len(a)} and {len(b)}")
    if mode == "aabb":
        a, b = a.aabb(), b.aabb()
    xy = rect_overlap(
        a.center[:, :2], a.half[:, :2], a.yaw, b.center[:, :2], b.half[:, :2], b.yaw, tol_m
    )
    return xy & _z_overlap(a.center[:, 2], a.half[:, 2], b.center[:, 2], b.half[:, 2], tol_m)


def boxes_overlap_matrix(
    a: BoxArray, b: BoxArray, tol_m: float = 1e-3, mode: FootprintMode = "obb"
) -> np.ndarray:
    """All pairs: ``out[i, j]`` is true when box ``a[i]`` overlaps box ``b[j]``, (Na, Nb) bool."""
    if mode not in ("obb", "aabb"):
        raise ValueError(f"footprint mode must be 'obb' or 'aabb', got {mode!r}")
    if mode == "aabb":
        a, b = a.aabb(), b.aabb()
    xy = rect_overlap(
        a.center[:, None, :2],
        a.half[:, None, :2],
        a.yaw[:, None],
        b.center[None, :, :2],
        b.half[None, :, :2],
        b.yaw[None, :],
        tol_m,
    )
    z = _z_overlap(
        a.center[:, None, 2], a.half[:, None, 2], b.center[None, :, 2], b.half[None, :, 2], tol_m
    )
    return xy & z


def points_in_footprints(points_xy: np.ndarray, boxes: BoxArray) -> np.ndarray:
    """``out[k, i]``: does point ``k`` lie inside the footprint of box ``i`` (boundary included)?"""
    d = points_xy[:, None, :] - boxes.center[None, :, :2]
    c, s = np.cos(boxes.yaw)[None], np.sin(boxes.yaw)[None]
    lx = c * d[..., 0] + s * d[..., 1]
    ly = -s * d[..., 0] + c * d[..., 1]
    return (np.abs(lx) <= boxes.half[None, :, 0]) & (np.abs(ly) <= boxes.half[None, :, 1])
