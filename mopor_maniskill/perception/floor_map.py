"""The agent's 2D occupancy map ``M^2D`` from the depth of the views it processed.

Every processed frame is back-projected (:func:`~.frames.backproject`); its points vote, once per
frame, for the 5 cm cells they fall in: *obstacle* where a point lies in the height band
(0.05-1.8 m above the floor: walls, furniture; not the floor, not the ceiling), *floor* where the
frame shows the floor (below the band) and no obstacle in that cell. A cell is occupied when more
frames showed an obstacle in it than showed its floor only: a door or a drawer the exploration
opened stands in a few frames in front of its receptacle, the floor there in many more (before it
opened, after it closed, from other stands), so the map holds the closed furniture the way the
agent saw it most. Cells no frame showed are **unknown, counted as occupied**: the agent plans
only through floor it has seen (so no path leaves the apartment through a wall face it never
saw); the price is a little less free floor under and behind furniture, where the skills do not
drive anyway (docs/design.md, "Agent side and skills"). The floor the base itself drove over
(its odometry, :meth:`FloorEvidence.add_path`) is free whatever the frames said.

Points are kept per frame at 1 cm, so the map can be rasterised on any lattice later
(:meth:`FloorEvidence.to_m2d`, e.g. on the episode map's own frame to compare the two cell by
cell). Nothing here imports the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from mopor_maniskill.core.navgrid import DEFAULT_BAND_M, DEFAULT_RESOLUTION_M, M2D

from .frames import CameraFrame, backproject

__all__ = ["FloorEvidence", "FloorMapConfig"]

_Q = 0.01  # metres per stored point quantum


@dataclass(frozen=True)
class FloorMapConfig:
    """How depth points become ``M^2D``."""

    band_m: tuple[float, float] = DEFAULT_BAND_M
    """Heights above the floor (m) whose points are obstacles; below the band is floor."""
    max_depth_m: float = 8.0
    """Depth returns beyond this are not used (sparse and noisy at 128 px)."""
    resolution_m: float = DEFAULT_RESOLUTION_M
    """Cell size of the map."""
    margin_m: float = 0.5
    """The map's bounds: the observed points' extent plus this margin (unknown, so occupied)."""
    unknown_is_occupied: bool = True
    """Cells no frame showed count as occupied (True) or free (False)."""
    wall_min_m: float = 2.1
    """Points higher than this above the floor are walls (the tallest furniture, a wardrobe, is
    2.0 m; walls 2.5 m): :meth:`FloorEvidence.walls`."""
    path_radius_m: float = 0.15
    """Cells within this distance of a base position the agent drove through are free (its own
    body stood there; the camera never sees the floor under it)."""

    def __post_init__(self):
        if not self.band_m[1] > self.band_m[0]:
            raise ValueError(f"FloorMapConfig.band_m must be (low, high) with high > low, got {self.band_m}")
        if not self.resolution_m > 0:
            raise ValueError(f"FloorMapConfig.resolution_m must be > 0, got {self.resolution_m}")


class FloorEvidence:
    """Obstacle and floor points of every frame added, rasterised on demand into an :class:`M2D`."""

    def __init__(self, config: FloorMapConfig | None = None):
        self.config = config or FloorMapConfig()
        self._obstacle: list[np.ndarray] = []  # per frame: unique 1 cm (x, y) points, packed (see _pack)
        self._floor: list[np.ndarray] = []
        self._lo = np.array([np.inf, np.inf])
        self._hi = np.array([-np.inf, -np.inf])
        self._path: list[np.ndarray] = []
        self._tall: list[np.ndarray] = []  # per frame: 1 cm points above wall_min_m, packed

    @property
    def n_frames(self) -> int:
        return len(self._obstacle)

    def add(self, frame: CameraFrame) -> None:
        """Take one frame's depth points."""
        cfg = self.config
        pts = backproject(frame, frame.depth_m <= cfg.max_depth_m)
        if len(pts) == 0:
            self._obstacle.append(np.zeros(0, np.int64))
            self._floor.append(np.zeros(0, np.int64))
            return
        h = pts[:, 2]
        q = np.floor(pts[:, :2] / _Q).astype(np.int32)
        obstacle = (h >= cfg.band_m[0]) & (h <= cfg.band_m[1])
        floor = h < cfg.band_m[0]
        self._obstacle.append(np.unique(_pack(q[obstacle])))
        self._floor.append(np.unique(_pack(q[floor])))
        tall = h > cfg.wall_min_m
        if tall.any():
            self._tall.append(np.unique(_pack(q[tall])))
        seen = q[obstacle | floor]
        if len(seen):
            self._lo = np.minimum(self._lo, seen.min(0) * _Q)
            self._hi = np.maximum(self._hi, (seen.max(0) + 1) * _Q)

    def add_path(self, xy) -> None:
        """Base positions (N, 2) the agent drove through (its odometry): free floor."""
        p = np.asarray(xy, dtype=float)
        p = p.reshape(-1, p.shape[-1])[:, :2] if p.size else np.zeros((0, 2))
        if len(p):
            self._path.append(p)

    def bounds(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1): the observed points' extent plus the margin."""
        if not np.all(np.isfinite(self._lo)):
            raise ValueError("FloorEvidence.bounds: no frame with floor or obstacle points was added")
        m = self.config.margin_m
        return (float(self._lo[0] - m), float(self._lo[1] - m), float(self._hi[0] + m), float(self._hi[1] + m))

    def counts(self, grid: M2D) -> tuple[np.ndarray, np.ndarray]:
        """Per cell of ``grid``'s lattice: frames that showed an obstacle in it, and frames that
        showed its floor and no obstacle in it."""
        h, w = grid.shape
        obst = np.zeros(h * w, np.int32)
        flo = np.zeros(h * w, np.int32)
        for o, f in zip(self._obstacle, self._floor):
            oc = _cells(o, grid)
            fc = np.setdiff1d(_cells(f, grid), oc, assume_unique=True)
            obst[oc] += 1
            flo[fc] += 1
        return obst.reshape(h, w), flo.reshape(h, w)

    def walls(self, grid: M2D) -> np.ndarray:
        """Cells of ``grid``'s lattice that some frame showed a point above ``wall_min_m`` in: the
        walls (nothing else stands that high), closed by one cell where a wall's top was seen in
        pieces. What is reached or walked across is never a wall."""
        h, w = grid.shape
        out = np.zeros(h * w, bool)
        if self._tall:
            out[_cells(np.unique(np.concatenate(self._tall)), grid)] = True
        return ndimage.binary_closing(out.reshape(h, w), structure=np.ones((3, 3), bool))

    def to_m2d(self, bounds_xy: tuple[float, float, float, float] | None = None, *,
               agent_radius_m: float | None = None, unknown_is_occupied: bool | None = None) -> M2D:
        """The occupancy map (see the module docstring) over ``bounds_xy`` (default :meth:`bounds`);
        ``unknown_is_occupied`` overrides the config's."""
        cfg = self.config
        unknown = cfg.unknown_is_occupied if unknown_is_occupied is None else unknown_is_occupied
        kw = {} if agent_radius_m is None else {"agent_radius_m": agent_radius_m}
        frame = M2D.empty(bounds_xy or self.bounds(), resolution_m=cfg.resolution_m, **kw)
        obst, flo = self.counts(frame)
        occ = obst > flo
        if unknown:
            occ |= (obst == 0) & (flo == 0)
        if self._path:
            occ &= ~_near(frame, np.concatenate(self._path), cfg.path_radius_m)
        return M2D(frame.origin_xy, frame.resolution_m, occ, frame.agent_radius_m)


def _near(grid: M2D, xy: np.ndarray, radius_m: float) -> np.ndarray:
    """Cells of ``grid`` whose centre lies within ``radius_m`` of any of the points ``xy``."""
    out = np.zeros(grid.shape, bool)
    rc = grid.world_to_cell(xy)
    keep = grid.in_bounds(rc)
    if not keep.any():
        return out
    out[rc[keep, 0], rc[keep, 1]] = True
    n = int(np.ceil(radius_m / grid.resolution_m))
    k = np.arange(-n, n + 1) * grid.resolution_m
    disk = (k[:, None] ** 2 + k[None, :] ** 2) <= radius_m ** 2
    return ndimage.binary_dilation(out, structure=disk)


def _pack(q: np.ndarray) -> np.ndarray:
    """1 cm integer points (N, 2) as one int64 each (x in the high 32 bits), so that one 1-D
    ``np.unique`` finds a frame's distinct points (several times faster than ``axis=0``)."""
    return (q[:, 0].astype(np.int64) << 32) | (q[:, 1].astype(np.int64) & 0xFFFFFFFF)


def _unpack(code: np.ndarray) -> np.ndarray:
    x = (code >> 32).astype(np.int64)
    y = (code & 0xFFFFFFFF).astype(np.int64)
    y = np.where(y >= 1 << 31, y - (1 << 32), y)
    return np.stack([x, y], axis=1)


def _cells(code: np.ndarray, grid: M2D) -> np.ndarray:
    """Unique flat cell indices of ``grid`` holding the packed 1 cm points (outside: dropped)."""
    if len(code) == 0:
        return np.zeros(0, np.int64)
    q = _unpack(code)
    rc = grid.world_to_cell((q + 0.5) * _Q)
    ok = grid.in_bounds(rc)
    return np.unique(rc[ok, 0].astype(np.int64) * grid.shape[1] + rc[ok, 1])
