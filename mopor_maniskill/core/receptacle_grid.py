"""The free-receptacle-space grid ``M^R``: where on the furniture an object could be put down.

Each receptacle surface (a table top, a shelf board, a drawer bottom) is covered by a regular
lattice of square cells laid out in the surface's own frame, so a rotated table gets a rotated
lattice and stacked shelves keep separate cells at their own heights. All cells of all surfaces
live in flat arrays (cell ``k``: world centre with the surface height as z, surface index,
lattice indices, free flag), which is what the vectorised buffer search samples from.

Two free flags: ``static_free`` is receptacle space not taken by anything *outside* the tracked
objects (clutter seen by perception; all true for a grid built from an episode), and ``free`` is
``static_free`` minus the cells under the tracked objects' current boxes. :meth:`with_occupancy`
recomputes ``free`` for new object positions, so a planning MDP can update ``M^R`` after every
move without rebuilding the lattice.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .boxes import Box3D, BoxArray

if TYPE_CHECKING:  # episode imports nothing of ours besides serde; kept lazy to stay cheap
    from .episode import EpisodeSpec

__all__ = ["DEFAULT_CELL_M", "ReceptacleGrid", "SurfaceRect"]

DEFAULT_CELL_M = 0.03


@dataclass(frozen=True)
class SurfaceRect:
    """One flat resting rectangle in world coordinates.

    ``center_xy`` is its world centre, ``yaw`` the heading of its local x axis, ``half_extents``
    (hx, hy) along its local axes, ``z`` the height of the resting plane. ``enclosed`` marks a
    surface hidden inside a closed receptacle; ``is_floor`` a floor area a caller allows as a
    last-resort buffer.
    """

    receptacle_id: str
    surface_id: str
    center_xy: tuple[float, float]
    yaw: float
    half_extents: tuple[float, float]
    z: float
    enclosed: bool = False
    is_floor: bool = False

    def __post_init__(self):
        if not (self.half_extents[0] > 0 and self.half_extents[1] > 0):
            raise ValueError(
                f"surface {self.receptacle_id}/{self.surface_id}: half extents must be positive, "
                f"got {self.half_extents}"
            )

    def to_local(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) into this surface's frame (origin at its centre)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = np.asarray(xy, float) - np.asarray(self.center_xy, float)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    def to_world(self, local_xy: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        p = np.asarray(local_xy, float)
        return np.stack(
            [c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1
        ) + np.asarray(self.center_xy, float)


@dataclass(frozen=True, eq=False)
class ReceptacleGrid:
    """``M^R`` as flat cell arrays over all surfaces (see the module docstring).

    Per surface ``s``: ``surface_shape[s] = (ny, nx)`` cells of side ``cell_m`` and
    ``surface_offset[s]`` the flat index of its first cell; cells are stored row-major, so cell
    ``(iy, ix)`` of surface ``s`` is ``surface_offset[s] + iy * nx + ix``. Per cell ``k``:
    ``cell_xyz[k]`` (world x, y and the surface height), ``cell_surface[k]``, ``cell_local[k]``
    (centre in the surface frame), ``static_free[k]`` and ``free[k]``.
    """

    cell_m: float
    surfaces: tuple[SurfaceRect, ...]
    surface_shape: np.ndarray
    surface_offset: np.ndarray
    cell_xyz: np.ndarray
    cell_surface: np.ndarray
    cell_local: np.ndarray
    static_free: np.ndarray
    free: np.ndarray

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_surfaces(
        cls,
        surfaces: Sequence[SurfaceRect],
        cell_m: float = DEFAULT_CELL_M,
        static_free: np.ndarray | None = None,
    ) -> ReceptacleGrid:
        """Lay a lattice over each surface; every cell free unless ``static_free`` says otherwise.

        A surface narrower than one cell still gets one cell row/column at its centre.
        """
        if not (cell_m > 0 and math.isfinite(cell_m)):
            raise ValueError(f"cell_m must be a positive number, got {cell_m!r}")
        seen = set()
        for s in surfaces:
            key = (s.receptacle_id, s.surface_id)
            if key in seen:
                raise ValueError(
                    f"duplicate surface {s.receptacle_id}/{s.surface_id} in ReceptacleGrid"
                )
            seen.add(key)
        shapes, offsets, xyz, surf, local = [], [], [], [], []
        k = 0
        for si, s in enumerate(surfaces):
            nx = max(1, math.floor(2 * s.half_extents[0] / cell_m + 1e-9))
            ny = max(1, math.floor(2 * s.half_extents[1] / cell_m + 1e-9))
            lx = (np.arange(nx) - (nx - 1) / 2) * cell_m
            ly = (np.arange(ny) - (ny - 1) / 2) * cell_m
            gx, gy = np.meshgrid(lx, ly)  # (ny, nx), row-major by iy
            loc = np.stack([gx.ravel(), gy.ravel()], axis=1)
            w = s.to_world(loc)
            shapes.append((ny, nx))
            offsets.append(k)
            xyz.append(np.column_stack([w, np.full(len(w), s.z)]))
            surf.append(np.full(len(w), si, np.int32))
            local.append(loc)
            k += len(w)
        if surfaces:
            cell_xyz, cell_surface, cell_local = (
                np.concatenate(xyz),
                np.concatenate(surf),
                np.concatenate(local),
            )
        else:
            cell_xyz, cell_surface, cell_local = (
                np.zeros((0, 3)),
                np.zeros(0, np.int32),
                np.zeros((0, 2)),
            )
        if static_free is None:
            static_free = np.ones(len(cell_xyz), bool)
        else:
            static_free = np.asarray(static_free, bool)
            if static_free.shape != (len(cell_xyz),):
                raise ValueError(
                    f"static_free has shape {static_free.shape}, "
                    f"the lattice has {len(cell_xyz)} cells"
                )
        return cls(
            float(cell_m),
            tuple(surfaces),
            np.array(shapes, np.int64).reshape(-1, 2),
            np.array(offsets, np.int64),
            cell_xyz,
            cell_surface,
            cell_local,
            static_free.copy(),
            static_free.copy(),
        )

    @classmethod
    def from_episode(
        cls,
        spec: EpisodeSpec,
        cell_m: float = DEFAULT_CELL_M,
        *,
        include_enclosed: bool = False,
        state: str = "current",
    ) -> ReceptacleGrid:
        """``M^R`` of an episode: every receptacle surface, occupied under each object's box.

        ``state="current"`` marks cells under the objects' current placements (the paper's M^R),
        ``"goal"`` under their goal placements. Enclosed surfaces (inside closed fridges,
        cabinets, drawers) are left out unless ``include_enclosed``: a buffer there would need
        an extra open action.
        """
        if state not in ("current", "goal"):
            raise ValueError(f"state must be 'current' or 'goal', got {state!r}")
        rects = []
        for r in spec.receptacles:
            for s in r.surfaces:
                if s.enclosed and not include_enclosed:
                    continue
                rects.append(
                    SurfaceRect(
                        r.id,
                        s.id,
                        r.pose.transform(s.cx, s.cy),
                        r.pose.yaw,
                        (s.hx, s.hy),
                        s.z,
                        enclosed=s.enclosed,
                    )
                )
        grid = cls.from_surfaces(rects, cell_m)
        boxes = []
        for o in spec.objects:
            p = o.current if state == "current" else o.goal
            boxes.append(Box3D(tuple(p.position), tuple(o.size), p.yaw))
        return grid.with_occupancy(boxes)

    @classmethod
    def floor_areas(
        cls,
        rects: Sequence[tuple[float, float, float, float]],
        cell_m: float = DEFAULT_CELL_M,
        receptacle_id: str = "floor",
    ) -> ReceptacleGrid:
        """A grid over axis-aligned floor rectangles ``(x0, y0, x1, y1)`` at z = 0, for fallback
        buffers."""
        out = []
        for i, (x0, y0, x1, y1) in enumerate(rects):
            if not (x1 > x0 and y1 > y0):
                raise ValueError(
                    f"floor area {i} {(x0, y0, x1, y1)} is empty (need x1 > x0 and y1 > y0)"
                )
            out.append(
                SurfaceRect(
                    receptacle_id,
                    f"area_{i}",
                    ((x0 + x1) / 2, (y0 + y1) / 2),
                    0.0,
                    ((x1 - x0) / 2, (y1 - y0) / 2),
                    0.0,
                    is_floor=True,
                )
            )
        return cls.from_surfaces(out, cell_m)

    # ------------------------------------------------------------------ queries
    def __len__(self) -> int:
        return int(self.cell_xyz.shape[0])

    def surface_index(self, receptacle_id: str, surface_id: str) -> int:
        for i, s in enumerate(self.surfaces):
            if s.receptacle_id == receptacle_id and s.surface_id == surface_id:
                return i
        raise KeyError(f"grid has no surface {receptacle_id}/{surface_id}")

    def cells_of(self, surface: int) -> slice:
        ny, nx = self.surface_shape[surface]
        o = int(self.surface_offset[surface])
        return slice(o, o + int(ny * nx))

    @property
    def free_fraction(self) -> float:
        return float(self.free.mean()) if len(self) else 0.0

    def occupied_mask(self, boxes: Sequence[Box3D] | BoxArray, z_tol_m: float = 0.05) -> np.ndarray:
        """Cells whose centre lies under the footprint of a box resting on that cell's surface.

        A box rests on a surface when its bottom is within ``z_tol_m`` of the surface height.
        """
        arr = boxes if isinstance(boxes, BoxArray) else BoxArray.from_boxes(list(boxes))
        occ = np.zeros(len(self), bool)
        if len(arr) == 0 or not self.surfaces:
            return occ
        surf_z = np.array([s.z for s in self.surfaces])
        surf_c = np.array([s.center_xy for s in self.surfaces])
        surf_r = np.array([math.hypot(*s.half_extents) for s in self.surfaces])
        bottoms = arr.center[:, 2] - arr.half[:, 2]
        box_r = np.hypot(arr.half[:, 0], arr.half[:, 1])
        near = (np.abs(bottoms[:, None] - surf_z[None]) <= z_tol_m) & (
            np.linalg.norm(arr.center[:, None, :2] - surf_c[None], axis=-1)
            <= box_r[:, None] + surf_r[None]
        )
        for b, si in zip(*np.nonzero(near)):
            s = self.surfaces[si]
            ny, nx = self.surface_shape[si]
            rel = float(arr.yaw[b]) - s.yaw
            c, sn = abs(math.cos(rel)), abs(math.sin(rel))
            ex = c * arr.half[b, 0] + sn * arr.half[b, 1]
            ey = sn * arr.half[b, 0] + c * arr.half[b, 1]
            lc = s.to_local(arr.center[b, :2])
            ix0, ix1 = _index_range(lc[0] - ex, lc[0] + ex, nx, self.cell_m)
            iy0, iy1 = _index_range(lc[1] - ey, lc[1] + ey, ny, self.cell_m)
            if ix0 > ix1 or iy0 > iy1:
                continue
            iy, ix = np.meshgrid(np.arange(iy0, iy1 + 1), np.arange(ix0, ix1 + 1), indexing="ij")
            flat = int(self.surface_offset[si]) + (iy * nx + ix).ravel()
            d = self.cell_xyz[flat, :2] - arr.center[b, :2]
            cy, sy = math.cos(arr.yaw[b]), math.sin(arr.yaw[b])
            inside = (np.abs(cy * d[:, 0] + sy * d[:, 1]) <= arr.half[b, 0]) & (
                np.abs(-sy * d[:, 0] + cy * d[:, 1]) <= arr.half[b, 1]
            )
            occ[flat[inside]] = True
        return occ

    def with_occupancy(
        self, boxes: Sequence[Box3D] | BoxArray, z_tol_m: float = 0.05
    ) -> ReceptacleGrid:
        """A copy whose ``free`` is ``static_free`` minus the cells under ``boxes``."""
        free = self.static_free & ~self.occupied_mask(boxes, z_tol_m)
        return ReceptacleGrid(
            self.cell_m,
            self.surfaces,
            self.surface_shape,
            self.surface_offset,
            self.cell_xyz,
            self.cell_surface,
            self.cell_local,
            self.static_free,
            free,
        )

    def occupied_integral(self, free: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Summed-area tables of occupied cells, concatenated over surfaces.

        Returns ``(table, table_offset)``: surface ``s`` owns ``(ny+1) * (nx+1)`` entries from
        ``table_offset[s]``; entry ``(iy, ix)`` counts occupied cells with row < iy and col < ix.
        Lets a footprint test "every cell under it is free" in O(1) per candidate.
        """
        free = self.free if free is None else free
        tables, offs, o = [], [], 0
        for si in range(len(self.surfaces)):
            ny, nx = (int(v) for v in self.surface_shape[si])
            occ = (~free[self.cells_of(si)]).reshape(ny, nx).astype(np.int32)
            t = np.zeros((ny + 1, nx + 1), np.int32)
            t[1:, 1:] = occ.cumsum(0).cumsum(1)
            tables.append(t.ravel())
            offs.append(o)
            o += t.size
        table = np.concatenate(tables) if tables else np.zeros(0, np.int32)
        return table, np.array(offs, np.int64)


def _index_range(lo: float, hi: float, n: int, cell_m: float) -> tuple[int, int]:
    """Indices of lattice cells (centres at ``(i - (n-1)/2) * cell_m``) with centre in [lo, hi]."""
    shift = (n - 1) / 2
    i0 = math.ceil(lo / cell_m + shift - 1e-9)
    i1 = math.floor(hi / cell_m + shift + 1e-9)
    return max(i0, 0), min(i1, n - 1)
