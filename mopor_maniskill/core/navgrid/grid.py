"""The 2D occupancy grid ``M2D``: raw obstacles, the inflated grid the robot's centre avoids,
and its constructors (from a layout, an episode or world points)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from ..episode import Layout, Pose2D
from ..walls import wall_segments
from .errors import NavGridError
from .geodesics import Geodesics
from .raster import Raster

if TYPE_CHECKING:
    from ..episode import EpisodeSpec

__all__ = ["DEFAULT_AGENT_RADIUS_M", "DEFAULT_BAND_M", "DEFAULT_RESOLUTION_M", "M2D", "Footprint"]

DEFAULT_RESOLUTION_M = 0.05
DEFAULT_AGENT_RADIUS_M = 0.25
DEFAULT_BAND_M = (0.05, 1.8)


@dataclass(frozen=True)
class Footprint:
    """A rectangular obstacle on the floor: ``width_m`` along local x, ``depth_m`` along local y,
    centred at ``pose`` (local -> world is a rotation by ``pose.yaw`` then a translation)."""

    pose: Pose2D
    width_m: float
    depth_m: float

    def __post_init__(self):
        if not (self.width_m > 0 and self.depth_m > 0):
            raise NavGridError(f"footprint at {self.pose} has a non-positive size "
                               f"({self.width_m} x {self.depth_m} m)")

    def corners(self) -> np.ndarray:
        """(4, 2) world corners, counter-clockwise."""
        hw, hd = self.width_m / 2, self.depth_m / 2
        return np.array([self.pose.transform(lx, ly)
                         for lx, ly in ((-hw, -hd), (hw, -hd), (hw, hd), (-hw, hd))])



@dataclass(frozen=True, eq=False)
class M2D:
    """2D occupancy grid of the floor.

    ``occupied[i, j]`` is true where an obstacle covers cell row ``i`` (y) column ``j`` (x);
    the cell spans ``[ox + j*res, ox + (j+1)*res] x [oy + i*res, oy + (i+1)*res]`` with
    ``(ox, oy) = origin_xy``. ``inflated`` (derived, cached) marks the cells the robot's centre
    must avoid: ``free`` is its complement. Arrays are read-only; build a new map to change one.
    """

    origin_xy: tuple[float, float]
    resolution_m: float
    occupied: np.ndarray
    agent_radius_m: float = DEFAULT_AGENT_RADIUS_M

    def __post_init__(self):
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
            raise NavGridError(f"M2D.occupied must be a non-empty 2D array, got shape {occ.shape}")
        if occ.dtype != bool:
            raise NavGridError(f"M2D.occupied must be a bool array, got dtype {occ.dtype}")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise NavGridError(f"M2D.resolution_m must be > 0, got {self.resolution_m}")
        if not (math.isfinite(self.agent_radius_m) and self.agent_radius_m >= 0):
            raise NavGridError(f"M2D.agent_radius_m must be >= 0, got {self.agent_radius_m}")
        if len(self.origin_xy) != 2 or not all(math.isfinite(v) for v in self.origin_xy):
            raise NavGridError(f"M2D.origin_xy must be two finite numbers, got {self.origin_xy}")
        occ = np.array(occ, dtype=bool, copy=True)
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        object.__setattr__(self, "origin_xy", (float(self.origin_xy[0]), float(self.origin_xy[1])))

    # -------------------------------------------------------------- geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the area the grid covers, metres."""
        h, w = self.shape
        ox, oy = self.origin_xy
        return (ox, oy, ox + w * self.resolution_m, oy + h * self.resolution_m)

    def world_to_cell(self, xy) -> np.ndarray:
        """World ``(x, y)`` (shape (2,) or (N, 2)) -> integer ``(row, col)`` of the containing
        cell (same leading shape). Points outside the grid give indices outside ``shape``."""
        p = np.asarray(xy, dtype=float)
        ox, oy = self.origin_xy
        col = np.floor((p[..., 0] - ox) / self.resolution_m).astype(np.int64)
        row = np.floor((p[..., 1] - oy) / self.resolution_m).astype(np.int64)
        return np.stack([row, col], axis=-1)

    def cell_to_world(self, rc) -> np.ndarray:
        """Integer or fractional ``(row, col)`` -> world ``(x, y)``; integers give cell centres."""
        c = np.asarray(rc, dtype=float)
        ox, oy = self.origin_xy
        return np.stack([ox + (c[..., 1] + 0.5) * self.resolution_m,
                         oy + (c[..., 0] + 0.5) * self.resolution_m], axis=-1)

    def world_to_grid(self, xy) -> np.ndarray:
        """World ``(x, y)`` -> fractional ``(row, col)`` where integers are cell centres."""
        p = np.asarray(xy, dtype=float)
        ox, oy = self.origin_xy
        return np.stack([(p[..., 1] - oy) / self.resolution_m - 0.5,
                         (p[..., 0] - ox) / self.resolution_m - 0.5], axis=-1)

    def in_bounds(self, rc) -> np.ndarray:
        c = np.asarray(rc)
        h, w = self.shape
        return (c[..., 0] >= 0) & (c[..., 0] < h) & (c[..., 1] >= 0) & (c[..., 1] < w)

    # -------------------------------------------------------------- inflation
    @cached_property
    def inflated(self) -> np.ndarray:
        """Cells whose centre is within ``agent_radius_m`` of an occupied cell's square."""
        r = self.agent_radius_m / self.resolution_m
        if r <= 0:
            out = self.occupied.copy()
        else:
            n = math.ceil(r + 0.5)
            d = np.maximum(np.abs(np.arange(-n, n + 1)) - 0.5, 0.0)
            disk = (d[:, None] ** 2 + d[None, :] ** 2) <= r * r + 1e-9
            out = ndimage.binary_dilation(self.occupied, structure=disk)
        out.setflags(write=False)
        return out

    @cached_property
    def free(self) -> np.ndarray:
        """Cells where the robot's centre may be (complement of :attr:`inflated`)."""
        out = ~self.inflated
        out.setflags(write=False)
        return out

    def is_free(self, xy):
        """Whether world point(s) (shape (2,) or (N, 2)) lie in a free cell; False outside."""
        rc = self.world_to_cell(xy)
        ok = self.in_bounds(rc)
        rr = np.where(ok, rc[..., 0], 0)
        cc = np.where(ok, rc[..., 1], 0)
        return ok & self.free[rr, cc]

    @cached_property
    def geodesics(self) -> Geodesics:
        """The map's shared :class:`Geodesics` (default settings), built on first use."""
        return Geodesics(self)

    def with_agent_radius(self, agent_radius_m: float) -> M2D:
        """The same obstacles inflated by another radius."""
        return M2D(self.origin_xy, self.resolution_m, self.occupied, agent_radius_m)

    def with_footprints(self, footprints: Iterable[Footprint]) -> M2D:
        """The same grid with ``footprints`` added as obstacles (e.g. open doors standing out of
        their receptacles' closed footprints); cells outside the grid are ignored."""
        occ = self.occupied.copy()
        r = Raster(self.origin_xy, self.resolution_m, occ.shape)
        for fp in footprints:
            r.fill_polygon(occ, fp.corners())
        return M2D(self.origin_xy, self.resolution_m, occ, self.agent_radius_m)

    # -------------------------------------------------------------- constructors
    @classmethod
    def empty(cls, bounds_xy: tuple[float, float, float, float], *,
              resolution_m: float = DEFAULT_RESOLUTION_M,
              agent_radius_m: float = DEFAULT_AGENT_RADIUS_M) -> M2D:
        """An obstacle-free grid covering ``(x0, y0, x1, y1)``."""
        origin, shape = _grid_frame(bounds_xy, resolution_m, "bounds_xy")
        return cls(origin, resolution_m, np.zeros(shape, dtype=bool), agent_radius_m)

    @classmethod
    def from_layout(cls, layout: Layout, footprints: Iterable[Footprint] = (), *,
                    resolution_m: float = DEFAULT_RESOLUTION_M,
                    agent_radius_m: float = DEFAULT_AGENT_RADIUS_M,
                    margin_m: float = 0.3) -> M2D:
        """Rasterise the walls (the pieces of :func:`~mopor_maniskill.core.walls.wall_segments`:
        room outlines on their centre lines, ``layout.wall_thickness`` thick, doorways cut
        out) and the footprints; cells overlapping any of them, and cells whose centre lies
        outside every room, are occupied. ``margin_m`` pads the grid around the outer walls."""
        if not layout.rooms:
            raise NavGridError("layout has no rooms")
        if not (margin_m >= 0):
            raise NavGridError(f"margin_m must be >= 0, got {margin_m}")
        t = float(layout.wall_thickness)
        if not (t >= 0):
            raise NavGridError(f"layout.wall_thickness must be >= 0, got {t}")
        x0, y0, x1, y1 = layout.bounds
        pad = t / 2 + margin_m
        origin, shape = _grid_frame((x0 - pad, y0 - pad, x1 + pad, y1 + pad), resolution_m,
                                    "layout.bounds")
        r = Raster(origin, resolution_m, shape)
        walls = np.zeros(shape, dtype=bool)
        inside = np.zeros(shape, dtype=bool)
        for room in layout.rooms:
            r.fill_rect(inside, room.x0, room.y0, room.x1, room.y1, touch=False)
        for door in layout.doorways:
            if not (door.width > 0):
                raise NavGridError(f"doorway {door.id} has width {door.width} (must be > 0)")
            if door.axis not in ("x", "y"):
                raise NavGridError(f"doorway {door.id} has axis {door.axis!r} (expected 'x' or 'y')")
        h = t / 2
        for seg in wall_segments(layout):     # the same wall pieces the simulator builds
            if seg.axis == "x":
                r.fill_rect(walls, seg.lo, seg.coord - h, seg.hi, seg.coord + h, touch=True)
            else:
                r.fill_rect(walls, seg.coord - h, seg.lo, seg.coord + h, seg.hi, touch=True)
        occ = walls | ~inside
        for fp in footprints:
            r.fill_polygon(occ, fp.corners())
        return cls(origin, resolution_m, occ, agent_radius_m)

    @classmethod
    def from_episode(cls, spec: EpisodeSpec, *, resolution_m: float = DEFAULT_RESOLUTION_M,
                     agent_radius_m: float = DEFAULT_AGENT_RADIUS_M,
                     margin_m: float = 0.3) -> M2D:
        """The layout's walls and doorways plus every receptacle's closed footprint."""
        fps = [Footprint(rec.pose, rec.size[0], rec.size[1]) for rec in spec.receptacles]
        return cls.from_layout(spec.layout, fps, resolution_m=resolution_m,
                               agent_radius_m=agent_radius_m, margin_m=margin_m)

    @classmethod
    def from_points(cls, points_xyz, *, resolution_m: float = DEFAULT_RESOLUTION_M,
                    agent_radius_m: float = DEFAULT_AGENT_RADIUS_M,
                    floor_z_m: float = 0.0,
                    band_m: tuple[float, float] = DEFAULT_BAND_M,
                    bounds_xy: tuple[float, float, float, float] | None = None,
                    margin_m: float = 0.5,
                    min_points_per_cell: int = 1,
                    min_blob_cells: int = 1,
                    unknown_is_occupied: bool = False) -> M2D:
        """Occupancy from world points (N, 3), e.g. back-projected depth.

        A point is an obstacle when its height above ``floor_z_m`` lies in ``band_m``
        (inclusive): this keeps walls and furniture and drops the floor and the ceiling. A cell
        is occupied when it holds at least ``min_points_per_cell`` obstacle points; occupied
        blobs (8-connected) smaller than ``min_blob_cells`` cells are dropped as speckle (each
        stray blob costs corners, i.e. geodesic build time; 2 points per cell or a blob size of
        a few cells removes depth noise). With
        ``unknown_is_occupied`` a cell is free only if some point shows its floor (height below
        ``band_m[0]``); otherwise cells never seen count as free. ``bounds_xy`` defaults to the
        points' extent plus ``margin_m``; points outside it are ignored.
        """
        pts = np.asarray(points_xyz, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise NavGridError(f"points_xyz must have shape (N, 3), got {pts.shape}")
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            raise NavGridError(f"points_xyz has {int(bad.sum())} rows with NaN/inf "
                               f"(first at row {int(np.flatnonzero(bad)[0])}); drop invalid depth first")
        lo, hi = (float(band_m[0]), float(band_m[1]))
        if not hi > lo:
            raise NavGridError(f"band_m must be (low, high) with high > low, got {band_m}")
        if min_points_per_cell < 1:
            raise NavGridError(f"min_points_per_cell must be >= 1, got {min_points_per_cell}")
        if min_blob_cells < 1:
            raise NavGridError(f"min_blob_cells must be >= 1, got {min_blob_cells}")
        if bounds_xy is None:
            if len(pts) == 0:
                raise NavGridError("points_xyz is empty and no bounds_xy was given")
            bounds_xy = (pts[:, 0].min() - margin_m, pts[:, 1].min() - margin_m,
                         pts[:, 0].max() + margin_m, pts[:, 1].max() + margin_m)
        origin, shape = _grid_frame(bounds_xy, resolution_m, "bounds_xy")
        h = pts[:, 2] - floor_z_m
        rc = np.floor((pts[:, [1, 0]] - np.array([origin[1], origin[0]])) / resolution_m).astype(np.int64)
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < shape[0]) & (rc[:, 1] >= 0) & (rc[:, 1] < shape[1])
        flat = rc[:, 0] * shape[1] + rc[:, 1]
        obstacle = inside & (h >= lo) & (h <= hi)
        counts = np.bincount(flat[obstacle], minlength=shape[0] * shape[1])
        occ = (counts >= min_points_per_cell).reshape(shape)
        if min_blob_cells > 1:
            lab, _ = ndimage.label(occ, structure=np.ones((3, 3), dtype=bool))
            size = np.bincount(lab.ravel())
            occ &= size[lab] >= min_blob_cells
        if unknown_is_occupied:
            floor_seen = np.zeros(shape[0] * shape[1], dtype=bool)
            floor_seen[flat[inside & (h < lo)]] = True
            occ |= ~floor_seen.reshape(shape)
        return cls(origin, resolution_m, occ, agent_radius_m)


def _grid_frame(bounds_xy, resolution_m: float, what: str):
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise NavGridError(f"resolution_m must be > 0, got {resolution_m}")
    if len(bounds_xy) != 4 or not all(math.isfinite(float(v)) for v in bounds_xy):
        raise NavGridError(f"{what} must be four finite numbers (x0, y0, x1, y1), got {bounds_xy}")
    x0, y0, x1, y1 = (float(v) for v in bounds_xy)
    if not (x1 > x0 and y1 > y0):
        raise NavGridError(f"{what} {bounds_xy} is an empty rectangle")
    w = math.ceil((x1 - x0) / resolution_m - 1e-9)
    h = math.ceil((y1 - y0) / resolution_m - 1e-9)
    if w * h > 50_000_000:
        raise NavGridError(f"{what} {bounds_xy} at {resolution_m} m gives {h}x{w} cells (too many)")
    return (x0, y0), (h, w)
