"""Navigation maps: the 2D occupancy grid ``M2D`` and geodesic distances on it.

``M2D`` is a top-down boolean grid (row = y, column = x) with its origin at the world
position of the lower-left corner of cell ``(0, 0)`` and square cells of ``resolution_m``.
It holds the raw obstacles and, derived from them, the *inflated* grid: the cells where the
robot's centre may not be, i.e. those whose centre lies within ``agent_radius_m`` of an
occupied cell's square. Build it from an :class:`~mopor_maniskill.core.episode.EpisodeSpec`
(walls, doorways, receptacle footprints) or from world points such as back-projected depth
(an obstacle height band keeps furniture and walls, drops the floor and the ceiling).

:class:`Geodesics` answers shortest-path questions on the inflated grid. A path is a polyline
whose inner vertices sit at *convex corners* of the free space (a free cell with a blocked
diagonal neighbour and both cells beside that diagonal free), just inside the free cell next
to the blocked cell's corner. Every segment is checked against every cell it touches (its
closed supercover: passing exactly through a cell corner counts), so a robot following the
waypoints in straight lines never enters a blocked cell. The corner visibility graph is built
once per map; a query adds the query points, links each to the corners it sees, and runs one
Dijkstra per source. Shortest paths in this graph are taut ("string-pulled"), so they have
few waypoints, and a distance is the Euclidean length of a real collision-free polyline, not
a count of grid moves: on simple maps (open room, box, doorway; 5 cm cells) it is 0.2% longer
than the true continuous shortest path on average and at most 2.6% (6 cm), where 8-connected
Dijkstra is 5-6% longer on average and up to 11% (``benchmarks/geodesic_speed.py``). Between
cell centres it is never longer than the 8-connected grid distance.

Clearance: a free cell's centre is at least ``agent_radius_m`` from every occupied cell, so
any point of a free cell, and hence of a path, is at least ``agent_radius_m - resolution_m /
sqrt(2)`` from one.

Points that fall on a blocked cell (an object on a table, a receptacle's centre) are
*approached*: snapped to the nearest free cell within ``max_snap_m``, preferring the largest
free component (the apartment floor) over small pockets; the snapped point is reported.
Unreachable targets give ``inf`` distances or a :class:`PathResult` with a reason (or
:class:`NoPathError` from :meth:`Geodesics.shortest_path`), never a hang.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from .episode import Doorway, Layout, Pose2D, Room
from .walls import wall_segments

if TYPE_CHECKING:
    from .episode import EpisodeSpec

__all__ = [
    "DEFAULT_AGENT_RADIUS_M",
    "DEFAULT_BAND_M",
    "DEFAULT_MAX_SNAP_M",
    "DEFAULT_RESOLUTION_M",
    "M2D",
    "Approach",
    "Footprint",
    "GeodesicDistance",
    "Geodesics",
    "NavGridError",
    "NoPathError",
    "PathResult",
    "VariedLayout",
    "distance_matrix",
    "random_varied_layout",
    "segment_cells",
    "segments_clear",
]

DEFAULT_RESOLUTION_M = 0.05
DEFAULT_AGENT_RADIUS_M = 0.25
DEFAULT_MAX_SNAP_M = 1.5
DEFAULT_BAND_M = (0.05, 1.8)

_EPS = 1e-9          # cell units; makes segment tests closed (touching a corner counts)
_EDGE_EPS = 1e-6     # cells; free query points are nudged this far inside their own cell
_LOS_BATCH = 1 << 21  # columns per vectorised line-of-sight batch (memory bound)
_PAIR_CHUNK = 1 << 21  # candidate point pairs per visibility chunk (memory bound)


class NavGridError(ValueError):
    """Bad input to a map constructor or query; the message names the argument and the problem."""


class NoPathError(RuntimeError):
    """No collision-free path between two points; ``result`` says why."""

    def __init__(self, result: PathResult):
        super().__init__(result.reason)
        self.result = result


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


# ----------------------------------------------------------------------------- the grid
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
        r = _Raster(self.origin_xy, self.resolution_m, occ.shape)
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
        r = _Raster(origin, resolution_m, shape)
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


class _Raster:
    """Rasterises world shapes onto a grid frame (cells as squares)."""

    def __init__(self, origin, res, shape):
        self.ox, self.oy = origin
        self.res = res
        self.h, self.w = shape

    def _span(self, a0, a1, o, n, touch):
        """Cell index range [i0, i1) along one axis: cells overlapping (a0, a1) when ``touch``,
        else cells whose centre lies in [a0, a1]."""
        if touch:
            i0 = math.floor((a0 - o) / self.res + 1e-9)
            i1 = math.ceil((a1 - o) / self.res - 1e-9)
        else:
            i0 = math.ceil((a0 - o) / self.res - 0.5 - 1e-9)
            i1 = math.floor((a1 - o) / self.res - 0.5 + 1e-9) + 1
        return max(i0, 0), min(i1, n)

    def fill_rect(self, grid, x0, y0, x1, y1, *, touch: bool, value: bool = True):
        j0, j1 = self._span(x0, x1, self.ox, self.w, touch)
        i0, i1 = self._span(y0, y1, self.oy, self.h, touch)
        if j1 > j0 and i1 > i0:
            grid[i0:i1, j0:j1] = value

    def fill_polygon(self, grid, corners: np.ndarray):
        """Mark cells whose square overlaps the convex polygon (separating-axis test)."""
        xs, ys = corners[:, 0], corners[:, 1]
        j0, j1 = self._span(xs.min(), xs.max(), self.ox, self.w, touch=True)
        i0, i1 = self._span(ys.min(), ys.max(), self.oy, self.h, touch=True)
        if j1 <= j0 or i1 <= i0:
            return
        cx = self.ox + (np.arange(j0, j1) + 0.5) * self.res
        cy = self.oy + (np.arange(i0, i1) + 0.5) * self.res
        X, Y = np.meshgrid(cx, cy)
        hit = np.ones(X.shape, dtype=bool)
        half = self.res / 2
        n = len(corners)
        for k in range(n):
            e = corners[(k + 1) % n] - corners[k]
            nrm = np.array([e[1], -e[0]]) / max(np.hypot(*e), 1e-12)   # outward for CCW
            proj_poly = corners @ nrm
            proj_cell = X * nrm[0] + Y * nrm[1]
            reach = half * (abs(nrm[0]) + abs(nrm[1]))
            hit &= (proj_cell - reach < proj_poly.max() - 1e-12) & \
                   (proj_cell + reach > proj_poly.min() + 1e-12)
        grid[i0:i1, j0:j1] |= hit


# ----------------------------------------------------------------------------- line of sight
def segment_cells(a_rc, b_rc) -> np.ndarray:
    """Every cell ``(row, col)`` that the closed segment between two grid points touches
    (integers are cell centres). Used to check a path cell by cell."""
    a = np.asarray(a_rc, dtype=float).reshape(1, 2)
    b = np.asarray(b_rc, dtype=float).reshape(1, 2)
    rows, cols, _ = _touched(a, b)
    cells = np.unique(np.stack([rows, cols], axis=1), axis=0)
    return cells


def _walk(a: np.ndarray, b: np.ndarray):
    """Walk segments a[k] -> b[k] (fractional row/col, integers = cell centres) along their
    major axis one column at a time. With |slope| <= 1 the closed segment meets at most three
    rows in a column. Yields, per group (shallow, then steep): the segment indices ``sel``,
    ``steep``, and per sample its segment position ``idx`` into ``sel``, its major-axis column
    ``c`` and the minor-axis row range ``r0 <= r <= r1``. Samples of one segment are
    contiguous."""
    d = b - a
    steep_all = np.abs(d[:, 0]) > np.abs(d[:, 1])
    for steep in (False, True):
        sel = np.flatnonzero(steep_all == steep)
        if len(sel) == 0:
            continue
        ui, vi = (0, 1) if steep else (1, 0)
        ua, va, ub, vb = a[sel, ui], a[sel, vi], b[sel, ui], b[sel, vi]
        swap = ub < ua
        ua, ub = np.where(swap, ub, ua), np.where(swap, ua, ub)
        va, vb = np.where(swap, vb, va), np.where(swap, va, vb)
        du = ub - ua
        slope = np.divide(vb - va, du, out=np.zeros_like(du), where=du > 0)
        u0 = np.ceil(ua - 0.5 - _EPS).astype(np.int64)
        u1 = np.floor(ub + 0.5 + _EPS).astype(np.int64)
        n = u1 - u0 + 1
        idx = np.repeat(np.arange(len(sel)), n)
        start = np.cumsum(n) - n
        c = np.arange(idx.size) - (start - u0)[idx]
        ua_i = ua[idx]
        lo = np.maximum(c - 0.5, ua_i)
        hi = np.minimum(c + 0.5, ub[idx])
        base = va - ua * slope          # v = base + u * slope
        s_i, b_i = slope[idx], base[idx]
        vlo = b_i + lo * s_i
        vhi = b_i + hi * s_i
        vmin = np.minimum(vlo, vhi)
        vmax = np.maximum(vlo, vhi)
        r0 = np.ceil(vmin - 0.5 - _EPS).astype(np.int64)
        r1 = np.floor(vmax + 0.5 + _EPS).astype(np.int64)
        yield sel, steep, idx, start, c, r0, r1


def _touched(a: np.ndarray, b: np.ndarray):
    """Cells touched by closed segments a[k] -> b[k]: (rows, cols, segment index), repeats
    allowed. The reference form of :func:`_walk` (used by :func:`segment_cells`)."""
    rows_out, cols_out, seg_out = [], [], []
    for sel, steep, idx, _, c, r0, r1 in _walk(a, b):
        for k in range(3):
            m = r0 + k <= r1
            rr, cc = (r0 + k)[m], c[m]
            if steep:
                rr, cc = cc, rr
            rows_out.append(rr)
            cols_out.append(cc)
            seg_out.append(sel[idx[m]])
    if not rows_out:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    return np.concatenate(rows_out), np.concatenate(cols_out), np.concatenate(seg_out)


class _PaddedGrid:
    """A small-integer grid and its transpose, padded by ``pad`` cells of ``fill`` so that
    samples just outside the grid read ``fill`` (clipped further out)."""

    PAD = 2

    def __init__(self, values: np.ndarray, fill):
        p = self.PAD
        g = np.pad(values, p, constant_values=fill)
        self.g = (g, np.ascontiguousarray(g.T))
        self.shape = values.shape

    def sample(self, steep: bool, c, r0, r1):
        """Max over the (<= 3) cells of each sample; rows beyond ``r1`` read as 0."""
        p = self.PAD
        g = self.g[1 if steep else 0]
        hv, hu = g.shape
        cc = np.clip(c + p, 0, hu - 1)
        out = g[np.clip(r0 + p, 0, hv - 1), cc]
        for k in (1, 2):
            m = r0 + k <= r1
            if m.any():
                v = g[np.clip(r0 + k + p, 0, hv - 1), cc]
                out = np.maximum(out, np.where(m, v, 0))
        return out


def _batches(a: np.ndarray, b: np.ndarray, scale: float = 1.0):
    """Slices of the segment list whose walks stay under ``_LOS_BATCH`` columns each."""
    cum = np.cumsum(np.abs(b - a).max(axis=1) / scale + 3)
    begin = 0
    while begin < len(a):
        base = cum[begin - 1] if begin else 0.0
        end = max(int(np.searchsorted(cum, base + _LOS_BATCH, side="right")), begin + 1)
        yield slice(begin, end)
        begin = end


def segments_clear(blocked: np.ndarray, a_rc, b_rc) -> np.ndarray:
    """For each segment a[k] -> b[k] (fractional row/col, integers = cell centres), whether
    every cell it touches (closed: passing a cell's corner counts) is inside the grid and not
    ``blocked``. The plain reference test; :class:`Geodesics` uses a faster equivalent."""
    a = np.asarray(a_rc, dtype=float).reshape(-1, 2)
    b = np.asarray(b_rc, dtype=float).reshape(-1, 2)
    if len(a) != len(b):
        raise NavGridError(f"segments_clear got {len(a)} start points and {len(b)} end points")
    out = np.ones(len(a), dtype=bool)
    for sl in _batches(a, b):
        out[sl] = _clear_batch(blocked, a[sl], b[sl])
    return out


def _clear_batch(blocked, a, b):
    h, w = blocked.shape
    rows, cols, seg = _touched(a, b)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    hit = ~inside
    hit[inside] = blocked[rows[inside], cols[inside]]
    bad = np.zeros(len(a), dtype=bool)
    bad[seg[hit]] = True
    return ~bad


class _LineOfSight:
    """Exact segment tests against a blocked grid, sped up by a coarse grid of ``factor`` x
    ``factor`` blocks: a segment touching a fully blocked block is blocked, blocks that are
    fully free need no look, and only the part of a segment inside a mixed block is checked
    cell by cell (the segment clipped to that block). Same answers as :func:`segments_clear`."""

    CLEAN, MIXED, SOLID = 0, 1, 2

    def __init__(self, blocked: np.ndarray, factor: int = 4):
        self.f = int(factor)
        h, w = blocked.shape
        H, W = -(-h // self.f), -(-w // self.f)
        P = np.ones((H * self.f, W * self.f), dtype=bool)   # outside the grid counts as blocked
        P[:h, :w] = blocked
        n = P.reshape(H, self.f, W, self.f).sum(axis=(1, 3))
        cls = np.full((H, W), self.MIXED, dtype=np.int8)
        cls[n == 0] = self.CLEAN
        cls[n == self.f * self.f] = self.SOLID
        self.coarse = _PaddedGrid(cls, self.SOLID)
        self.fine = _PaddedGrid(blocked.astype(np.int8), 1)
        self.rects = self._solid_rects(cls == self.SOLID)

    def _solid_rects(self, solid: np.ndarray, min_cells: int = 3) -> np.ndarray:
        """Cover the solid blocks greedily with rectangles; keep those at least ``min_cells``
        long (walls, big furniture) as closed boxes in fine (row, col) coordinates:
        (M, 4) = row_lo, row_hi, col_lo, col_hi."""
        f = self.f
        todo = solid.copy()
        H, W = todo.shape
        out = []
        for i, j in np.argwhere(todo):
            if not todo[i, j]:
                continue
            j1 = j
            while j1 + 1 < W and todo[i, j1 + 1]:
                j1 += 1
            i1 = i
            while i1 + 1 < H and todo[i1 + 1, j:j1 + 1].all():
                i1 += 1
            todo[i:i1 + 1, j:j1 + 1] = False
            if max(i1 - i, j1 - j) + 1 >= min_cells:
                out.append((i * f - 0.5, (i1 + 1) * f - 0.5, j * f - 0.5, (j1 + 1) * f - 0.5))
        R = np.array(out, dtype=float).reshape(-1, 4)
        area = (R[:, 1] - R[:, 0]) * (R[:, 3] - R[:, 2])
        return R[np.argsort(-area, kind="stable")]

    def _hits_rects(self, a, b) -> np.ndarray:
        """Segments that touch one of the solid rectangles (so are blocked). Separating-axis
        test (x, y and the segment's normal); biggest rectangles first, each one tested only
        against segments not rejected yet."""
        hit = np.zeros(len(a), dtype=bool)
        if len(self.rects) == 0 or len(a) == 0:
            return hit
        ymin, ymax = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
        xmin, xmax = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
        dy, dx = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        ady, adx = np.abs(dy), np.abs(dx)
        live = np.arange(len(a))
        for r0, r1, c0, c1 in self.rects:
            cy, cx, hy, hx = (r0 + r1) / 2, (c0 + c1) / 2, (r1 - r0) / 2, (c1 - c0) / 2
            L = live
            h = (ymin[L] <= r1) & (ymax[L] >= r0) & (xmin[L] <= c1) & (xmax[L] >= c0)
            L = L[h]
            cross = np.abs(dx[L] * (cy - a[L, 0]) - dy[L] * (cx - a[L, 1]))
            L = L[cross <= hy * adx[L] + hx * ady[L] + 1e-9]
            if len(L):
                hit[L] = True
                live = live[~hit[live]]
                if len(live) == 0:
                    break
        return hit

    def _clear_walk(self, a, b) -> np.ndarray:
        out = np.ones(len(a), dtype=bool)
        for sl in _batches(a, b, self.f):
            out[sl] = self._clear(a[sl], b[sl])
        return out

    def clear(self, a_rc, b_rc) -> np.ndarray:
        """For each segment a[k] -> b[k], whether it touches only free cells."""
        a = np.asarray(a_rc, dtype=float).reshape(-1, 2)
        b = np.asarray(b_rc, dtype=float).reshape(-1, 2)
        out = ~self._hits_rects(a, b)
        live = np.flatnonzero(out)
        out[live] = self._clear_walk(a[live], b[live])
        return out

    def _clear(self, a, b):
        f = self.f
        off = (f - 1) / 2
        bad = np.zeros(len(a), dtype=bool)
        pieces = []
        for sel, steep, idx, start, c, r0, r1 in _walk((a - off) / f, (b - off) / f):
            cls = self.coarse.sample(steep, c, r0, r1)
            bad[sel[np.maximum.reduceat(cls, start) == self.SOLID]] = True
            # the mixed blocks of segments not yet known to be blocked
            live = ~bad[sel[idx]]
            for k in range(3):
                rr = r0 + k
                m = live & (rr <= r1)
                mi = np.flatnonzero(m)
                v = self.coarse.sample(steep, c[mi], rr[mi], rr[mi])
                mi = mi[v == self.MIXED]
                row, col = (c[mi], rr[mi]) if steep else (rr[mi], c[mi])
                pieces.append((sel[idx[mi]], row, col))
        seg = np.concatenate([p[0] for p in pieces]) if pieces else np.zeros(0, np.int64)
        if len(seg) == 0:
            return ~bad
        rows = np.concatenate([p[1] for p in pieces])
        cols = np.concatenate([p[2] for p in pieces])
        # clip each segment to its mixed block (Liang-Barsky), then walk the piece cell by cell
        pa = a[seg]
        d = b[seg] - pa
        lo = np.stack([rows * f - 0.5, cols * f - 0.5], axis=1) - 1e-7
        hi = lo + f + 2e-7
        t0 = np.zeros(len(seg))
        t1 = np.ones(len(seg))
        for ax in (0, 1):
            dd = d[:, ax]
            nz = dd != 0
            inv = 1.0 / np.where(nz, dd, 1.0)
            ta = np.where(nz, (lo[:, ax] - pa[:, ax]) * inv, -np.inf)
            tb = np.where(nz, (hi[:, ax] - pa[:, ax]) * inv, np.inf)
            t0 = np.maximum(t0, np.minimum(ta, tb))
            t1 = np.minimum(t1, np.maximum(ta, tb))
            outside = ~nz & ((pa[:, ax] < lo[:, ax]) | (pa[:, ax] > hi[:, ax]))
            t1 = np.where(outside, -1.0, t1)
        keep = t1 >= t0
        seg, pa, d, t0, t1 = seg[keep], pa[keep], d[keep], t0[keep], t1[keep]
        pa, pb = pa + t0[:, None] * d, pa + t1[:, None] * d
        for sel, steep, idx, start, c, r0, r1 in _walk(pa, pb):
            hit = np.maximum.reduceat(self.fine.sample(steep, c, r0, r1), start)
            bad[seg[sel[hit > 0]]] = True
        return ~bad


# ----------------------------------------------------------------------------- geodesics
@dataclass(frozen=True)
class Approach:
    """How a query point enters the free space.

    ``xy`` is where a path starts or ends: the query point itself when its cell is free,
    otherwise the centre of the nearest free cell within ``max_snap_m`` (``snapped``), taken
    from the largest free component when one is in reach. ``reason`` is empty when ``ok``.
    """

    query_xy: tuple[float, float]
    xy: tuple[float, float]
    cell: tuple[int, int]
    snapped: bool
    snap_distance_m: float
    component: int
    reason: str = ""

    @property
    def ok(self) -> bool:
        return not self.reason


@dataclass(frozen=True, eq=False)
class PathResult:
    """A shortest path on the inflated grid, or why there is none.

    ``waypoints`` is a (k, 2) array of world points from ``start.xy`` to ``goal.xy`` (k >= 2
    when reachable, 0 otherwise); consecutive waypoints are joined by collision-free straight
    segments and ``length_m`` is the polyline's length (``inf`` when unreachable).
    """

    reachable: bool
    length_m: float
    waypoints: np.ndarray
    start: Approach
    goal: Approach
    reason: str = ""


_DIAGONALS = ((1, 1), (1, -1), (-1, 1), (-1, -1))


class Geodesics:
    """Shortest paths and geodesic distances on one :class:`M2D` (its inflated grid).

    The corner visibility graph is built on first use and reused by every later query (get
    the shared instance of a map from :attr:`M2D.geodesics`). ``max_snap_m`` bounds how far a
    blocked query point may be moved to reach free space. ``corner_offset`` (cells, in
    [0, 0.5)) places each bend vertex that far from its corner cell's centre towards the
    blocked corner it wraps: 0 bends at cell centres, larger hugs obstacles tighter (shorter,
    closer to the continuous optimum) while every segment stays collision-free.
    """

    def __init__(self, grid: M2D, max_snap_m: float = DEFAULT_MAX_SNAP_M,
                 corner_offset: float = 0.45):
        if not (0.0 <= corner_offset < 0.5):
            raise NavGridError(f"corner_offset must be in [0, 0.5), got {corner_offset}")
        self.corner_offset = float(corner_offset)
        if not isinstance(grid, M2D):
            raise NavGridError(f"Geodesics needs an M2D, got {type(grid).__name__}")
        if not (max_snap_m >= 0):
            raise NavGridError(f"max_snap_m must be >= 0, got {max_snap_m}")
        self.grid = grid
        self.max_snap_m = float(max_snap_m)
        self._blocked = grid.inflated
        self._los = _LineOfSight(self._blocked)

    # -------------------------------------------------------------- components and corners
    @cached_property
    def labels(self) -> np.ndarray:
        """4-connected components of the free cells (0 = blocked). Diagonal moves need both
        side cells free, so 4-connectivity is exactly 'reachable'."""
        lab, _ = ndimage.label(self.grid.free)
        return lab

    @cached_property
    def main_component(self) -> int:
        """Label of the largest free component (0 when nothing is free)."""
        counts = np.bincount(self.labels.ravel())
        counts[0] = 0
        return int(counts.argmax()) if counts.size > 1 else 0

    @cached_property
    def _corners(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bend vertices of taut paths: one per (convex corner cell, blocked diagonal) pair,
        placed inside the corner cell ``corner_offset`` cells from its centre towards that
        diagonal. Returns vertex (row, col) coordinates (K, 2) float, their cells (K, 2) int and
        their diagonal bit (K,)."""
        P = np.pad(self._blocked, 1, constant_values=True)
        h, w = self._blocked.shape
        core = ~P[1:h + 1, 1:w + 1]
        xy, cells, bits = [], [], []
        for bit, (sy, sx) in enumerate(_DIAGONALS):
            diag = P[1 + sy:h + 1 + sy, 1 + sx:w + 1 + sx]
            side_y = P[1 + sy:h + 1 + sy, 1:w + 1]
            side_x = P[1:h + 1, 1 + sx:w + 1 + sx]
            rc = np.argwhere(core & diag & ~side_y & ~side_x)
            cells.append(rc)
            xy.append(rc + self.corner_offset * np.array([sy, sx], dtype=float))
            bits.append(np.full(len(rc), bit, dtype=np.int64))
        return np.concatenate(xy), np.concatenate(cells), np.concatenate(bits)

    @property
    def n_corners(self) -> int:
        """Number of bend vertices in the corner visibility graph."""
        return len(self._corners[0])

    def _tangent(self, bit: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Whether a segment along direction(s) ``v`` (rows, cols) can be an edge of a taut path
        bending at a corner vertex: the line through the vertex must not run into the square
        of the blocked diagonal cell it wraps, on either side. Seen from the vertex that square
        spans, in its quadrant, the directions with both components positive and their ratio
        strictly between ``lo`` and ``1/lo``."""
        o = self.corner_offset
        lo = (0.5 - o) / (1.5 - o)
        s = np.array(_DIAGONALS, dtype=float)[bit]
        p, q = v[:, 0] * s[:, 0], v[:, 1] * s[:, 1]
        into = (p * q > 0) & (np.abs(p) > lo * np.abs(q)) & (np.abs(q) > lo * np.abs(p))
        return ~into

    @cached_property
    def _corner_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Corner-corner visibility edges (i, j, length in cells), i < j."""
        xy, cells, bit = self._corners
        lab = self.labels[cells[:, 0], cells[:, 1]]
        return self._visible_pairs(xy, lab, bit, xy, lab, bit, upper=True)

    def _visible_pairs(self, a_xy, a_lab, a_bit, b_xy, b_lab, b_bit, upper: bool = False):
        """Pairs (i, j) of a-points and b-points in the same free component, tangent at every
        end that is a corner vertex (``*_bit`` not None) and in line of sight, with their
        lengths in cells. ``upper`` keeps only i < j (a and b the same set). Processed in
        chunks of at most ``_PAIR_CHUNK`` candidate pairs, so memory stays bounded."""
        na, nb = len(a_xy), len(b_xy)
        out_i, out_j, out_w = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
        rows = max(1, _PAIR_CHUNK // max(nb, 1))
        for s0 in range(0, na, rows):
            ii = np.repeat(np.arange(s0, min(s0 + rows, na)), nb)
            jj = np.tile(np.arange(nb), min(rows, na - s0))
            keep = a_lab[ii] == b_lab[jj]
            if upper:
                keep &= jj > ii
            ii, jj = ii[keep], jj[keep]
            v = b_xy[jj] - a_xy[ii]
            keep = np.ones(len(ii), dtype=bool)
            if a_bit is not None:
                keep &= self._tangent(a_bit[ii], v)
            if b_bit is not None:
                keep &= self._tangent(b_bit[jj], v)
            ii, jj, v = ii[keep], jj[keep], v[keep]
            vis = self._los.clear(a_xy[ii], b_xy[jj])
            out_i.append(ii[vis])
            out_j.append(jj[vis])
            out_w.append(np.hypot(v[vis, 0], v[vis, 1]))
        return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_w)

    # -------------------------------------------------------------- approach
    def approach(self, xy, max_snap_m: float | None = None) -> Approach:
        """Where a path to or from ``xy`` (world, metres) starts: see :class:`Approach`."""
        q = np.asarray(xy, dtype=float).reshape(-1)
        if q.shape != (2,) or not np.isfinite(q).all():
            raise NavGridError(f"a query point must be two finite numbers (x, y), got {xy!r}")
        qxy = (float(q[0]), float(q[1]))
        snap = self.max_snap_m if max_snap_m is None else float(max_snap_m)
        g = self.grid
        row, col = (int(v) for v in g.world_to_cell(q))
        if not g.in_bounds((row, col)):
            x0, y0, x1, y1 = g.bounds
            return Approach(qxy, qxy, (row, col), False, math.inf, 0,
                            f"point {qxy} is outside the map [{x0:.2f}, {x1:.2f}] x [{y0:.2f}, {y1:.2f}]")
        if g.free[row, col]:
            # keep the exact point; one lying on the border of a blocked cell (so touching it)
            # moves _EDGE_EPS cells into its own cell, or no segment from it could be clear
            pxy = qxy
            gq = g.world_to_grid(q)
            if not segments_clear(self._blocked, gq, gq)[0]:
                f = np.clip(gq - np.array([row, col]), -0.5 + _EDGE_EPS, 0.5 - _EDGE_EPS)
                p = g.cell_to_world(np.array([row, col]) + f)
                pxy = (float(p[0]), float(p[1]))
            return Approach(qxy, pxy, (row, col), False, 0.0, int(self.labels[row, col]))
        rad = math.ceil(snap / g.resolution_m) + 1
        h, w = g.shape
        i0, i1 = max(row - rad, 0), min(row + rad + 1, h)
        j0, j1 = max(col - rad, 0), min(col + rad + 1, w)
        lab = self.labels[i0:i1, j0:j1]
        ci = g.origin_xy[1] + (np.arange(i0, i1) + 0.5) * g.resolution_m
        cj = g.origin_xy[0] + (np.arange(j0, j1) + 0.5) * g.resolution_m
        d2 = (cj[None, :] - qxy[0]) ** 2 + (ci[:, None] - qxy[1]) ** 2
        reach = (lab > 0) & (d2 <= snap * snap + 1e-12)
        if not reach.any():
            return Approach(qxy, qxy, (row, col), False, math.inf, 0,
                            f"point {qxy} is blocked and no free cell lies within {snap:.2f} m")
        main = reach & (lab == self.main_component)
        pool = main if main.any() else reach
        flat = np.where(pool, d2, np.inf).argmin()
        a, b = divmod(int(flat), pool.shape[1])
        cell = (i0 + a, j0 + b)
        p = g.cell_to_world(np.array(cell))
        return Approach(qxy, (float(p[0]), float(p[1])), cell, True, float(math.sqrt(d2[a, b])),
                        int(lab[a, b]))

    # -------------------------------------------------------------- the query graph
    def _query_graph(self, apps: Sequence[Approach]):
        """Directed graph over corners ``0..K-1``, a source node ``K+i`` and a sink node
        ``K+n+i`` per query point. Sources only leave and sinks only enter, so a distance between
        two query points never routes through a third one (it equals the two-point query).
        Queries without an approach get no edges. Returns (csr, K, query grid coordinates)."""
        rc, cells, bit = self._corners
        k, n = len(rc), len(apps)
        ok = np.array([a.ok for a in apps], dtype=bool)
        q = np.array([self.grid.world_to_grid(np.array(a.xy)) if a.ok else (0.0, 0.0)
                      for a in apps], dtype=float).reshape(n, 2)
        comp = np.array([a.component for a in apps], dtype=np.int64)
        lab_c = self.labels[cells[:, 0], cells[:, 1]]
        ci, cj, cw = self._corner_edges
        src, dst, wt = [ci, cj], [cj, ci], [cw, cw]
        qi = np.flatnonzero(ok)
        if k and len(qi):
            pi, kk, w_ = self._visible_pairs(q[qi], comp[qi], None, rc, lab_c, bit)
            pi = qi[pi]
            src += [k + pi, kk]
            dst += [kk, k + n + pi]
            wt += [w_, w_]
        if len(qi) > 1:
            a, b, w_ = self._visible_pairs(q[qi], comp[qi], None, q[qi], comp[qi], None,
                                           upper=True)
            a, b = qi[a], qi[b]
            src += [k + a, k + b]
            dst += [k + n + b, k + n + a]
            wt += [w_, w_]
        s = np.concatenate(src)
        d = np.concatenate(dst)
        # a zero-length link (query on a vertex) stays a stored edge even if a sparse
        # operation drops explicit zeros
        w_all = np.maximum(np.concatenate(wt), 1e-9) * self.grid.resolution_m
        m = sp.csr_matrix((w_all, (s, d)), shape=(k + 2 * n, k + 2 * n))
        return m, k, q

    # -------------------------------------------------------------- queries
    def distance_matrix(self, points) -> np.ndarray:
        """Geodesic distances (metres) between every pair of world points (N, 2): one Dijkstra
        per source. Symmetric; ``inf`` where unreachable; zero diagonal."""
        pts = _as_points(points, "points")
        n = len(pts)
        out = np.full((n, n), math.inf)
        apps = [self.approach(p) for p in pts]
        srcs = np.array([i for i, a in enumerate(apps) if a.ok], dtype=np.int64)
        if len(srcs):
            m, k, _ = self._query_graph(apps)
            out[srcs] = dijkstra(m, directed=True, indices=k + srcs)[:, k + n:]
            out = np.minimum(out, out.T)   # exact symmetry despite float summation order
            out[_same_points(apps, apps)] = 0.0
            self._fill_gaps(out, apps, apps, symmetric=True)
        np.fill_diagonal(out, 0.0)
        return out

    def distances_from(self, source, targets) -> np.ndarray:
        """Geodesic distances (metres) from one world point to each of ``targets`` (M, 2), by
        one search."""
        pts = _as_points(targets, "targets")
        src = _as_points(np.asarray(source, dtype=float).reshape(1, -1), "source")
        apps = [self.approach(p) for p in np.concatenate([src, pts])]
        if not apps[0].ok or len(pts) == 0:
            return np.full(len(pts), math.inf)
        m, k, _ = self._query_graph(apps)
        n = len(apps)
        d = dijkstra(m, directed=True, indices=k)[k + n + 1:]
        d[[a.ok and a.xy == apps[0].xy for a in apps[1:]]] = 0.0
        self._fill_gaps(d[None], apps[:1], apps[1:])
        return d

    def pairwise(self, a, b) -> np.ndarray:
        """Geodesic distances (metres) from each of ``a`` (N, 2) to each of ``b`` (M, 2): one
        Dijkstra per row point; ``inf`` where unreachable."""
        pa, pb = _as_points(a, "a"), _as_points(b, "b")
        n = len(pa)
        apps = [self.approach(p) for p in np.concatenate([pa, pb])]
        out = np.full((n, len(pb)), math.inf)
        srcs = np.array([i for i in range(n) if apps[i].ok], dtype=np.int64)
        if len(srcs) and len(pb):
            m, k, _ = self._query_graph(apps)
            total = len(apps)
            out[srcs] = dijkstra(m, directed=True, indices=k + srcs)[:, k + total + n:]
            out[_same_points(apps[:n], apps[n:])] = 0.0
            self._fill_gaps(out, apps[:n], apps[n:])
        return out

    def distance(self, a, b) -> float:
        """Geodesic distance in metres between two world points (``inf`` if unreachable)."""
        return float(self.distance_matrix(np.array([a, b], dtype=float))[0, 1])

    def _fill_gaps(self, out: np.ndarray, rows: Sequence[Approach], cols: Sequence[Approach],
                   symmetric: bool = False) -> None:
        """Fill, in place, an infinite distance between two points of one free component by
        the cell-centre retry of :meth:`_path_via_cell_centres` (e.g. a base beside a one-cell
        strip), so every query method agrees with :meth:`path`."""
        for i, j in zip(*np.nonzero(np.isinf(out))):
            s, t = rows[i], cols[j]
            if (symmetric and j < i) or not (s.ok and t.ok) or s.component != t.component:
                continue
            via = self._path_via_cell_centres(s, t)
            if via is not None:
                out[i, j] = via.length_m
                if symmetric:
                    out[j, i] = via.length_m

    def path(self, a, b, _via_centres: bool = True) -> PathResult:
        """The shortest collision-free polyline from ``a`` to ``b`` (see :class:`PathResult`)."""
        s, t = self.approach(a), self.approach(b)
        empty = np.zeros((0, 2))
        for which, ap in (("start", s), ("goal", t)):
            if not ap.ok:
                return PathResult(False, math.inf, empty, s, t, f"{which}: {ap.reason}")
        if s.component != t.component:
            return PathResult(False, math.inf, empty, s, t,
                              f"goal {t.xy} is not reachable from start {s.xy}: they lie in "
                              f"different free components ({s.component} vs {t.component})")
        if s.xy == t.xy:
            return PathResult(True, 0.0, np.array([s.xy, t.xy]), s, t)
        m, k, _ = self._query_graph([s, t])
        dist, pred = dijkstra(m, directed=True, indices=k, return_predecessors=True)
        sink = k + 3
        if not math.isfinite(dist[sink]):
            via = self._path_via_cell_centres(s, t) if _via_centres else None
            if via is not None:
                return via
            return PathResult(False, math.inf, empty, s, t,
                              f"goal {t.xy} is not reachable from start {s.xy}")
        nodes = [sink]
        while nodes[-1] != k:
            nodes.append(int(pred[nodes[-1]]))
        rc = self._corners[0]
        inner = [tuple(self.grid.cell_to_world(rc[i])) for i in reversed(nodes[1:-1])]
        wp = np.array([s.xy, *inner, t.xy], dtype=float)
        length = float(np.hypot(*np.diff(wp, axis=0).T).sum())
        return PathResult(True, length, wp, s, t)

    def _path_via_cell_centres(self, s: Approach, t: Approach) -> PathResult | None:
        """A point near the side of a one-cell-wide free strip can see no corner that the centre
        of its own (free) cell sees: a base parked there had no path anywhere although its cell
        is connected. Try once more between the two cells' centres; the short legs inside the
        end cells are clear since those cells are free."""
        sc = tuple(float(v) for v in self.grid.cell_to_world(np.array(s.cell)))
        tc = tuple(float(v) for v in self.grid.cell_to_world(np.array(t.cell)))
        if (sc, tc) == (s.xy, t.xy):
            return None
        inner = self.path(sc, tc, _via_centres=False)
        if not inner.reachable:
            return None
        pts = [s.xy, *map(tuple, inner.waypoints), t.xy]
        wp = np.array([p for i, p in enumerate(pts) if i == 0 or p != pts[i - 1]], dtype=float)
        length = float(np.hypot(*np.diff(wp, axis=0).T).sum())
        return PathResult(True, length, wp, s, t)

    def shortest_path(self, a, b) -> PathResult:
        """Like :meth:`path` but raises :class:`NoPathError` when there is no path."""
        res = self.path(a, b)
        if not res.reachable:
            raise NoPathError(res)
        return res

    def path_is_clear(self, waypoints) -> bool:
        """Whether every segment of a world polyline touches only free cells."""
        wp = _as_points(waypoints, "waypoints")
        if len(wp) < 2:
            return bool(len(wp) == 1 and self.grid.is_free(wp[0]))
        g = self.grid.world_to_grid(wp)
        return bool(segments_clear(self._blocked, g[:-1], g[1:]).all())

    # -------------------------------------------------------------- grid searches
    def _grid_graph(self, connectivity: int):
        cache = self.__dict__.setdefault("_grid_graphs", {})
        if connectivity in cache:
            return cache[connectivity]
        if connectivity == 8:
            offs = [(0, 1), (1, 0), (1, 1), (1, -1)]
        elif connectivity == 16:
            offs = [(0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1)]
        else:
            raise NavGridError(f"connectivity must be 8 or 16, got {connectivity}")
        free = self.grid.free
        h, w = free.shape
        P = np.pad(free, 2, constant_values=False)
        idx = np.arange(h * w).reshape(h, w)
        src, dst, wt = [], [], []
        for dy, dx in offs:
            ok = free.copy()
            for ty, tx in segment_cells((0, 0), (dy, dx)):
                ok &= P[2 + ty:2 + ty + h, 2 + tx:2 + tx + w]
            i = idx[ok]
            src.append(i)
            dst.append(i + dy * w + dx)
            wt.append(np.full(i.size, math.hypot(dy, dx) * self.grid.resolution_m))
        s, d, wv = (np.concatenate(x) for x in (src, dst, wt))
        m = sp.csr_matrix((np.concatenate([wv, wv]), (np.concatenate([s, d]), np.concatenate([d, s]))),
                          shape=(h * w, h * w))
        cache[connectivity] = m
        return m

    def distance_field(self, source, connectivity: int = 16) -> np.ndarray:
        """Geodesic distance (metres) from the cell of ``source`` to every cell, by Dijkstra on
        the 8- or 16-connected grid (16 overestimates straight runs by at most 2.7%, 8 by
        8.2%); ``inf`` on blocked and unreachable cells."""
        ap = self.approach(source)
        h, w = self.grid.shape
        if not ap.ok:
            return np.full((h, w), math.inf)
        m = self._grid_graph(connectivity)
        d = dijkstra(m, directed=True, indices=ap.cell[0] * w + ap.cell[1])
        return d.reshape(h, w)

    def grid_distance_matrix(self, points, connectivity: int = 8) -> np.ndarray:
        """All-pairs distances by one grid Dijkstra per source (reference/comparison method;
        distances between the approach cells' centres)."""
        pts = _as_points(points, "points")
        n = len(pts)
        out = np.full((n, n), math.inf)
        np.fill_diagonal(out, 0.0)
        apps = [self.approach(p) for p in pts]
        good = [i for i, a in enumerate(apps) if a.ok]
        if not good:
            return out
        w = self.grid.shape[1]
        flat = np.array([apps[i].cell[0] * w + apps[i].cell[1] for i in good])
        d = dijkstra(self._grid_graph(connectivity), directed=True, indices=flat)
        out[np.ix_(good, good)] = d[:, flat]
        return out


def _same_points(a: Sequence[Approach], b: Sequence[Approach]) -> np.ndarray:
    """(len(a), len(b)) mask of pairs that start and end at the same point."""
    pa = np.array([x.xy if x.ok else (np.nan, np.nan) for x in a], dtype=float).reshape(-1, 2)
    pb = np.array([x.xy if x.ok else (np.nan, np.nan) for x in b], dtype=float).reshape(-1, 2)
    return (pa[:, None, :] == pb[None, :, :]).all(axis=2)


def _as_points(points, what: str) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim == 1 and p.size == 0:
        p = p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise NavGridError(f"{what} must have shape (N, 2) of world (x, y), got {p.shape}")
    if not np.isfinite(p).all():
        raise NavGridError(f"{what} contains NaN/inf")
    return p


# ----------------------------------------------------------------------------- distance adapters
class GeodesicDistance:
    """A distance function ``fn(a_xy, b_xy) -> metres`` along the inflated grid (``inf`` when
    unreachable), with ``pairwise(a, b) -> (N, M)``: it satisfies the planner's ``Metric``
    protocol (``mopor_maniskill.core.planning``). Results are cached per point pair;
    :meth:`precompute` fills the cache for a set of points with one search per source."""

    def __init__(self, geodesics: Geodesics | M2D):
        if isinstance(geodesics, M2D):
            geodesics = geodesics.geodesics
        if not isinstance(geodesics, Geodesics):
            raise NavGridError(f"GeodesicDistance needs an M2D or Geodesics, got {type(geodesics).__name__}")
        self.geodesics = geodesics
        self._cache: dict[tuple[tuple[float, float], tuple[float, float]], float] = {}

    @staticmethod
    def _key(a, b):
        ka = (float(a[0]), float(a[1]))
        kb = (float(b[0]), float(b[1]))
        return (ka, kb) if ka <= kb else (kb, ka)

    def __call__(self, a, b) -> float:
        key = self._key(a, b)
        hit = self._cache.get(key)
        if hit is None:
            hit = self.geodesics.distance(a, b)
            self._cache[key] = hit
        return hit

    def pairwise(self, a, b) -> np.ndarray:
        """(N, M) distances from each of ``a`` to each of ``b`` (one search per row point)."""
        return self.geodesics.pairwise(a, b)

    def precompute(self, points) -> np.ndarray:
        """All-pairs matrix for ``points`` (N, 2); later calls on these points are lookups."""
        pts = _as_points(points, "points")
        d = self.geodesics.distance_matrix(pts)
        for i in range(len(pts)):
            for j in range(i, len(pts)):
                self._cache[self._key(pts[i], pts[j])] = float(d[i, j])
        return d


def distance_matrix(grid: M2D | Geodesics, points) -> np.ndarray:
    """All-pairs geodesic distances (metres) between world points (N, 2) on ``grid``."""
    g = grid.geodesics if isinstance(grid, M2D) else grid
    return g.distance_matrix(points)


# ----------------------------------------------------------------------------- varied layouts
@dataclass(frozen=True, eq=False)
class VariedLayout:
    """A random apartment-like obstacle map for planner training: rooms from a binary space
    partition, one doorway per partition wall (so every room is reachable), furniture."""

    layout: Layout
    footprints: tuple[Footprint, ...]
    grid: M2D


def random_varied_layout(rng: np.random.Generator | int, *,
                         size_m: tuple[float, float] = (20.0, 15.0),
                         n_rooms: tuple[int, int] = (3, 7),
                         min_room_m: float = 3.0,
                         door_width_m: float = 0.9,
                         furniture_per_room: tuple[int, int] = (1, 4),
                         resolution_m: float = DEFAULT_RESOLUTION_M,
                         agent_radius_m: float = DEFAULT_AGENT_RADIUS_M,
                         max_attempts: int = 50) -> VariedLayout:
    """Draw a :class:`VariedLayout` in ``[0, size_m[0]] x [0, size_m[1]]``.

    ``n_rooms`` is an inclusive range for the number of rooms, ``furniture_per_room`` for the
    number of rectangular footprints per room (against a wall or free-standing, kept clear of
    doorways). Every room keeps free floor in the largest free component.
    """
    from typing import get_args

    from .episode import RoomType

    rng = np.random.default_rng(rng)
    W, H = (float(v) for v in size_m)
    if not (W >= min_room_m and H >= min_room_m > 2 * door_width_m):
        raise NavGridError(f"size_m {size_m} cannot hold rooms of min_room_m={min_room_m} with "
                           f"doors of {door_width_m} m")
    types = get_args(RoomType)
    for _ in range(max_attempts):
        target = int(rng.integers(n_rooms[0], n_rooms[1] + 1))
        leaves = [(0.0, 0.0, W, H)]
        splits = []                       # (axis, coordinate, lo, hi)
        while len(leaves) < target:
            cand = [r for r in leaves if max(r[2] - r[0], r[3] - r[1]) >= 2 * min_room_m]
            if not cand:
                break
            r = max(cand, key=lambda q: (q[2] - q[0]) * (q[3] - q[1]))
            leaves.remove(r)
            x0, y0, x1, y1 = r
            if (x1 - x0) >= (y1 - y0):
                s = float(np.round(rng.uniform(x0 + min_room_m, x1 - min_room_m), 2))
                leaves += [(x0, y0, s, y1), (s, y0, x1, y1)]
                splits.append(("v", s, y0, y1))
            else:
                s = float(np.round(rng.uniform(y0 + min_room_m, y1 - min_room_m), 2))
                leaves += [(x0, y0, x1, s), (x0, s, x1, y1)]
                splits.append(("h", s, x0, x1))
        rooms = tuple(Room(f"room_{i}", types[i % len(types)], *r) for i, r in enumerate(leaves))
        doors = []
        clear = door_width_m / 2 + 0.3
        for axis, s, lo, hi in splits:
            best = None
            for ra in rooms:
                for rb in rooms:
                    if axis == "v" and abs(ra.x1 - s) < 1e-9 and abs(rb.x0 - s) < 1e-9:
                        a, b = max(ra.y0, rb.y0, lo), min(ra.y1, rb.y1, hi)
                    elif axis == "h" and abs(ra.y1 - s) < 1e-9 and abs(rb.y0 - s) < 1e-9:
                        a, b = max(ra.x0, rb.x0, lo), min(ra.x1, rb.x1, hi)
                    else:
                        continue
                    if b - a > 2 * clear and (best is None or b - a > best[3] - best[2]):
                        best = (ra, rb, a, b)
            if best is None:
                break
            ra, rb, a, b = best
            c = float(rng.uniform(a + clear, b - clear))
            x, y, ax = (s, c, "y") if axis == "v" else (c, s, "x")
            doors.append(Doorway(f"door_{len(doors)}", ra.id, rb.id, x, y, door_width_m, ax))
        else:
            layout = Layout(int(rng.integers(2**31)), rooms, tuple(doors))
            fps = _random_furniture(rng, layout, furniture_per_room)
            if fps is None:
                continue
            grid = M2D.from_layout(layout, fps, resolution_m=resolution_m,
                                   agent_radius_m=agent_radius_m)
            if _rooms_connected(grid, rooms):
                return VariedLayout(layout, tuple(fps), grid)
    raise NavGridError(f"no connected varied layout found in {max_attempts} attempts "
                       f"(size_m={size_m}, min_room_m={min_room_m})")


def _random_furniture(rng, layout: Layout, per_room) -> list[Footprint] | None:
    t = layout.wall_thickness
    out: list[Footprint] = []
    boxes: list[tuple[float, float, float, float]] = []
    for room in layout.rooms:
        want = int(rng.integers(per_room[0], per_room[1] + 1))
        for _ in range(want * 10):
            if sum(1 for b in boxes if room.contains((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)) >= want:
                break
            w, d = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.4, 1.0))
            gap = t / 2 + 0.02
            if rng.random() < 0.7:      # against a wall, front facing the room
                side = int(rng.integers(4))
                yaw = (0.0, math.pi / 2, math.pi, -math.pi / 2)[side]
                ex, ey = (w, d) if side % 2 == 0 else (d, w)
                if side == 0:
                    x, y = rng.uniform(room.x0 + gap + ex / 2, room.x1 - gap - ex / 2), room.y1 - gap - ey / 2
                elif side == 2:
                    x, y = rng.uniform(room.x0 + gap + ex / 2, room.x1 - gap - ex / 2), room.y0 + gap + ey / 2
                elif side == 1:
                    x, y = room.x0 + gap + ex / 2, rng.uniform(room.y0 + gap + ey / 2, room.y1 - gap - ey / 2)
                else:
                    x, y = room.x1 - gap - ex / 2, rng.uniform(room.y0 + gap + ey / 2, room.y1 - gap - ey / 2)
            else:                        # free-standing, any heading
                yaw = float(rng.uniform(-math.pi, math.pi))
                e = math.hypot(w, d) / 2
                if room.x1 - room.x0 < 2 * (e + 1.0) or room.y1 - room.y0 < 2 * (e + 1.0):
                    continue
                x = rng.uniform(room.x0 + e + 1.0, room.x1 - e - 1.0)
                y = rng.uniform(room.y0 + e + 1.0, room.y1 - e - 1.0)
            fp = Footprint(Pose2D(float(x), float(y), yaw), w, d)
            c = fp.corners()
            box = (c[:, 0].min(), c[:, 1].min(), c[:, 0].max(), c[:, 1].max())
            if box[0] < room.x0 or box[2] > room.x1 or box[1] < room.y0 or box[3] > room.y1:
                continue
            if any(box[0] < b[2] + 0.7 and b[0] < box[2] + 0.7 and box[1] < b[3] + 0.7
                   and b[1] < box[3] + 0.7 for b in boxes):
                continue
            if any(box[0] < dr.x + 1.3 and dr.x - 1.3 < box[2] and box[1] < dr.y + 1.3
                   and dr.y - 1.3 < box[3] for dr in layout.doorways):
                continue
            out.append(fp)
            boxes.append(box)
    return out


def _rooms_connected(grid: M2D, rooms: Sequence[Room]) -> bool:
    geo = Geodesics(grid)
    lab = geo.labels
    main = geo.main_component
    if main == 0:
        return False
    r = _Raster(grid.origin_xy, grid.resolution_m, grid.shape)
    for room in rooms:
        m = np.zeros(grid.shape, dtype=bool)
        r.fill_rect(m, room.x0, room.y0, room.x1, room.y1, touch=False)
        if not (m & (lab == main)).any():
            return False
    return True
