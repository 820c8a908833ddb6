"""Buffer search on ``M^R``: the paper's objective, its CEM optimiser and an exhaustive reference.

A candidate buffer is a cell ``k`` of the grid: the object is put down with its box centred over
the cell, resting on the cell's surface, keeping its current heading. The cell is **valid** when

1. the footprint lies inside the surface rectangle (plus ``clearance_m``),
2. every cell under the footprint is in ``static_free`` (no untracked clutter there),
3. the box overlaps no obstacle box (every object's current box except its own, every goal
   box, and buffers already handed out), and
4. ``reachable`` (if given) accepts the buffer position, and
5. ``same_side`` (if given) accepts it for the target: e.g. no wall lies between the two, so
   that a buffer near the target in metres is near in metres walked.

The objective (paper, Eq. 3) is ``F(k) = exp(-||q_k - q_target||)`` for a valid cell and 0
otherwise, where ``q`` are resting points on ``M^R``: (x, y, surface height). Because F only
falls with distance, the exhaustive optimum is the nearest valid cell, which
:func:`exhaustive_buffer` finds exactly by scoring cells in order of distance.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid

from .config import DEFAULT_CEM, CEMConfig

__all__ = [
    "BufferQuery",
    "BufferResult",
    "BufferSpace",
    "Reachability",
    "SameSide",
    "buffer_objective",
    "exhaustive_buffer",
    "find_buffer",
]

SameSide = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``same_side(target, points)``: the (3,) resting point a buffer should stay near and (K, 3)
buffer box centres -> (K,) bool, true where a buffer counts as near it (rule 5)."""

Reachability = Callable[[np.ndarray], np.ndarray]
"""``reachable(points)``: (K, 3) buffer box centres -> (K,) bool, true where the agent can put
the object down."""


@dataclass(frozen=True, eq=False)
class BufferQuery:
    """One buffer request: the object's ``box`` (size and heading are used), the resting point
    ``target`` (x, y, z) it should stay near, and the ``obstacles`` it must not overlap."""

    box: Box3D
    target: tuple[float, float, float]
    obstacles: BoxArray


@dataclass(frozen=True)
class BufferResult:
    """Outcome of one buffer search. When ``found`` is false, ``reason`` says which rule failed."""

    found: bool
    position: tuple[float, float, float] | None
    yaw: float
    receptacle_id: str | None
    surface_id: str | None
    objective: float
    source: Literal["cem", "exhaustive", "floor"] | None
    n_evaluations: int
    iterations: int
    elapsed_s: float
    reason: str = ""

    @classmethod
    def not_found(cls, yaw: float, n_evaluations: int, iterations: int, elapsed_s: float,
                  reason: str) -> BufferResult:
        """A failed search: no position, objective 0, ``reason`` says which rule failed."""
        return cls(False, None, yaw, None, None, 0.0, None, n_evaluations, iterations, elapsed_s, reason)


class BufferSpace:
    """A grid prepared for many buffer searches (summed-area table of ``static_free``, surface
    arrays, free cells sorted by x)."""

    def __init__(
        self,
        grid: ReceptacleGrid,
        config: CEMConfig = DEFAULT_CEM,
        reachable: Reachability | None = None,
        same_side: SameSide | None = None,
    ):
        self.grid = grid
        self.config = config
        self.reachable = reachable
        self.same_side = same_side
        self.table, self.table_offset = grid.occupied_integral(grid.static_free)
        s = grid.surfaces
        self.surf_yaw = np.array([r.yaw for r in s], float)
        self.surf_half = np.array([r.half_extents for r in s], float).reshape(-1, 2)
        self.surf_shape = grid.surface_shape
        self.cell_point = grid.cell_xyz
        free = np.flatnonzero(grid.free)
        free = free[np.argsort(grid.cell_xyz[free, 0], kind="stable")]
        self.free_by_x = free  # free cells sorted by world x, for slicing
        self.free_x = np.ascontiguousarray(grid.cell_xyz[free, 0])

    # ------------------------------------------------------------------ the objective
    def _fits(self, box: Box3D, cells: np.ndarray) -> np.ndarray:
        """Rules 1 and 2 for each cell: footprint inside the surface, all cells under it free."""
        g, cfg = self.grid, self.config
        si = g.cell_surface[cells]
        rel = box.yaw - self.surf_yaw[si]
        c, s = np.abs(np.cos(rel)), np.abs(np.sin(rel))
        hx, hy = box.size[0] / 2 + cfg.clearance_m, box.size[1] / 2 + cfg.clearance_m
        ex, ey = c * hx + s * hy, s * hx + c * hy
        loc = g.cell_local[cells]
        inside = (np.abs(loc[:, 0]) + ex <= self.surf_half[si, 0] + 1e-9) & (
            np.abs(loc[:, 1]) + ey <= self.surf_half[si, 1] + 1e-9
        )
        ny, nx = self.surf_shape[si, 0], self.surf_shape[si, 1]
        cm = g.cell_m
        ix0 = np.clip(np.ceil((loc[:, 0] - ex) / cm + (nx - 1) / 2 - 1e-9), 0, nx - 1).astype(
            np.int64
        )
        ix1 = np.clip(np.floor((loc[:, 0] + ex) / cm + (nx - 1) / 2 + 1e-9), 0, nx - 1).astype(
            np.int64
        )
        iy0 = np.clip(np.ceil((loc[:, 1] - ey) / cm + (ny - 1) / 2 - 1e-9), 0, ny - 1).astype(
            np.int64
        )
        iy1 = np.clip(np.floor((loc[:, 1] + ey) / cm + (ny - 1) / 2 + 1e-9), 0, ny - 1).astype(
            np.int64
        )
        w = nx + 1
        o = self.table_offset[si]
        t = self.table
        occupied = (
            t[o + (iy1 + 1) * w + ix1 + 1]
            - t[o + iy0 * w + ix1 + 1]
            - t[o + (iy1 + 1) * w + ix0]
            + t[o + iy0 * w + ix0]
        )
        return inside & (occupied == 0)

    def centres(self, box: Box3D, cells: np.ndarray) -> np.ndarray:
        """Box centres (K, 3) of the object put down on each cell."""
        p = self.cell_point[cells].copy()
        p[:, 2] += box.size[2] / 2
        return p

    def _clear(self, box: Box3D, cells: np.ndarray, obstacles: BoxArray) -> np.ndarray:
        """Rule 3: the box at each cell overlaps no obstacle. Only near pairs are tested exactly."""
        if len(obstacles) == 0 or len(cells) == 0:
            return np.ones(len(cells), bool)
        cfg = self.config
        cen = self.centres(box, cells)
        half = np.array(box.size) / 2 + np.array([cfg.clearance_m, cfg.clearance_m, 0.0])
        r = math.hypot(half[0], half[1])
        obs_r = np.hypot(obstacles.half[:, 0], obstacles.half[:, 1])
        # obstacles that can touch the candidates' bounding box at all, then near pairs
        lo, hi = cen[:, :2].min(0) - r, cen[:, :2].max(0) + r
        oc = obstacles.center[:, :2]
        sel = np.flatnonzero(((oc + obs_r[:, None]) > lo).all(1) & ((oc - obs_r[:, None]) < hi).all(1))
        clear = np.ones(len(cells), bool)
        if len(sel) == 0:
            return clear
        d2 = (cen[:, None, 0] - oc[None, sel, 0]) ** 2 + (cen[:, None, 1] - oc[None, sel, 1]) ** 2
        k, m = np.nonzero(d2 < (r + obs_r[None, sel]) ** 2)
        m = sel[m]
        if len(k):
            cand = BoxArray(cen[k], np.broadcast_to(half, (len(k), 3)), np.full(len(k), box.yaw))
            hit = _pairwise(cand, obstacles[m], cfg)
            clear[np.unique(k[hit])] = False
        return clear

    def evaluate(self, query: BufferQuery, cells: np.ndarray) -> np.ndarray:
        """F for each cell index in ``cells`` (paper Eq. 3)."""
        cells = np.asarray(cells, np.int64)
        valid = self._fits(query.box, cells)
        idx = np.flatnonzero(valid)
        if len(idx):
            ok = self._clear(query.box, cells[idx], query.obstacles)
            valid[idx[~ok]] = False
            idx = idx[ok]
        if len(idx) and self.reachable is not None:
            reach = np.asarray(self.reachable(self.centres(query.box, cells[idx])), bool)
            if reach.shape != (len(idx),):
                raise ValueError(
                    f"reachable() returned shape {reach.shape} for {len(idx)} points; "
                    f"want ({len(idx)},)"
                )
            valid[idx[~reach]] = False
            idx = idx[reach]
        if len(idx) and self.same_side is not None:
            near = np.asarray(self.same_side(np.asarray(query.target, float), self.centres(query.box, cells[idx])), bool)
            valid[idx[~near]] = False
        dist = np.linalg.norm(self.cell_point[cells] - np.asarray(query.target, float), axis=1)
        return np.where(valid, np.exp(-dist), 0.0)

    def _result(
        self, query: BufferQuery, cell: int, f: float, source, n_eval: int, iters: int, t0: float
    ):
        s = self.grid.surfaces[int(self.grid.cell_surface[cell])]
        pos = tuple(float(v) for v in self.centres(query.box, np.array([cell]))[0])
        return BufferResult(
            True,
            pos,
            query.box.yaw,
            s.receptacle_id,
            s.surface_id,
            float(f),
            source,
            n_eval,
            iters,
            time.perf_counter() - t0,
        )

    # ------------------------------------------------------------------ CEM
    def cem(self, query: BufferQuery, rng: np.random.Generator) -> BufferResult:
        """The paper's CEM: draw N_f free cells from a Gaussian, refit it to the best M_f, repeat."""
        cfg, g = self.config, self.grid
        t0 = time.perf_counter()
        target = np.asarray(query.target, float)
        r = cfg.search_radius_m
        lo, hi = (
            (0, len(self.free_by_x))
            if r is None
            else (
                int(np.searchsorted(self.free_x, target[0] - r, "left")),
                int(np.searchsorted(self.free_x, target[0] + r, "right")),
            )
        )
        cand = self.free_by_x[lo:hi]
        if r is not None and len(cand):
            d2 = ((g.cell_xyz[cand] - target) ** 2).sum(1)
            cand = cand[d2 <= r * r]
        if len(cand) == 0:
            return BufferResult.not_found(
                query.box.yaw,
                0,
                0,
                time.perf_counter() - t0,
                "no free cell of M^R within the search radius of the target",
            )
        pts = g.cell_xyz[cand]
        px, py, pz = (np.ascontiguousarray(pts[:, a]) for a in range(3))  # px is sorted
        mu, std = target.copy(), np.full(3, cfg.init_std_m)
        best_f, best_cell, n_eval, it = 0.0, -1, 0, 0
        for it in range(1, cfg.max_iterations + 1):
            # the Gaussian restricted to free cells, truncated at 4 sigma along x (a sorted slice)
            a = int(np.searchsorted(px, mu[0] - 4 * std[0], "left"))
            b = int(np.searchsorted(px, mu[0] + 4 * std[0], "right"))
            if b <= a:
                a, b = 0, len(px)
            logw = -0.5 * (
                ((px[a:b] - mu[0]) / std[0]) ** 2
                + ((py[a:b] - mu[1]) / std[1]) ** 2
                + ((pz[a:b] - mu[2]) / std[2]) ** 2
            )
            cdf = np.cumsum(np.exp(logw - logw.max()))
            draw = a + np.minimum(
                np.searchsorted(cdf, rng.random(cfg.n_samples) * cdf[-1], side="right"), b - a - 1
            )
            f = self.evaluate(query, cand[draw])
            n_eval += len(draw)
            top = int(np.argmax(f))
            if f[top] > best_f:
                best_f, best_cell = float(f[top]), int(cand[draw[top]])
            order = np.argsort(-f, kind="stable")[: cfg.n_elite]
            elite = order[f[order] > 0]
            if len(elite) >= 2:
                e = pts[draw[elite]]
                mu, std = e.mean(0), np.maximum(e.std(0), cfg.min_std_m)
            elif len(elite) == 1:
                mu = pts[draw[elite[0]]]
            else:  # everything drawn was invalid: the neighbourhood of mu is taken, look wider
                std = std * 2.0
            if cfg.time_budget_s is not None and time.perf_counter() - t0 > cfg.time_budget_s:
                break
        if best_cell < 0:
            return BufferResult.not_found(
                query.box.yaw,
                n_eval,
                it,
                time.perf_counter() - t0,
                f"CEM drew {n_eval} cells and none was valid",
            )
        return self._result(query, best_cell, best_f, "cem", n_eval, it, t0)

    # ------------------------------------------------------------------ exhaustive
    def exhaustive(self, query: BufferQuery, chunk: int = 512) -> BufferResult:
        """The exact optimum over every free cell: score cells nearest-first, stop at the first
        valid one.

        When none is valid, ``reason`` counts how many cells failed each rule.
        """
        g = self.grid
        t0 = time.perf_counter()
        cand = np.flatnonzero(g.free)
        n_free = len(cand)
        dist = np.linalg.norm(g.cell_xyz[cand] - np.asarray(query.target, float), axis=1)
        cand = cand[np.argsort(dist, kind="stable")]
        n_fit, n_clear, n_eval = 0, 0, 0
        for start in range(0, len(cand), chunk):
            cells = cand[start : start + chunk]
            fits = self._fits(query.box, cells)
            n_fit += int(fits.sum())
            clear = np.zeros(len(cells), bool)
            clear[fits] = self._clear(query.box, cells[fits], query.obstacles)
            n_clear += int(clear.sum())
            f = np.zeros(len(cells))
            if clear.any():
                f[clear] = self.evaluate(query, cells[clear])
            n_eval += len(cells)
            if (f > 0).any():
                top = int(np.argmax(f))
                return self._result(
                    query, int(cells[top]), float(f[top]), "exhaustive", n_eval, 1, t0
                )
        if n_fit == 0:
            why = (
                f"none of the {n_free} free cells of M^R has room for a {query.box.size[0]:.2f} x "
                f"{query.box.size[1]:.2f} m footprint"
            )
        elif n_clear == 0:
            why = (
                f"{n_fit} free cells have room for the footprint but every one overlaps "
                f"another object's "
                f"current or goal box"
            )
        else:
            why = (
                f"{n_clear} free cells have room and overlap nothing, "
                "but reachable() rejected them all"
            )
        return BufferResult.not_found(query.box.yaw, n_eval, 1, time.perf_counter() - t0, why)


def _pairwise(a: BoxArray, b: BoxArray, cfg: CEMConfig) -> np.ndarray:
    """Element-wise overlap of a[k] with b[k] (same rule as the all-pairs test)."""
    return boxes_overlap(a, b, cfg.overlap_tol_m, cfg.footprint_mode)


def buffer_objective(
    query: BufferQuery,
    grid: ReceptacleGrid,
    cells: np.ndarray,
    *,
    reachable: Reachability | None = None,
    config: CEMConfig = DEFAULT_CEM,
) -> np.ndarray:
    """The paper's F (Eq. 3) at grid cells ``cells`` for ``query``."""
    return BufferSpace(grid, config, reachable).evaluate(query, cells)


def find_buffer(
    query: BufferQuery,
    grid: ReceptacleGrid,
    *,
    reachable: Reachability | None = None,
    config: CEMConfig = DEFAULT_CEM,
    seed: int = 0,
    space: BufferSpace | None = None,
) -> BufferResult:
    """CEM buffer for one object; falls back to :func:`exhaustive_buffer` when CEM finds none
    (``config.exhaustive_fallback``)."""
    space = space or BufferSpace(grid, config, reachable)
    res = space.cem(query, np.random.default_rng(seed))
    if res.found or not config.exhaustive_fallback:
        return res
    ex = space.exhaustive(query)
    if ex.found:
        return ex
    return BufferResult.not_found(
        query.box.yaw,
        res.n_evaluations + ex.n_evaluations,
        res.iterations,
        res.elapsed_s + ex.elapsed_s,
        ex.reason,
    )


def exhaustive_buffer(
    query: BufferQuery,
    grid: ReceptacleGrid,
    *,
    reachable: Reachability | None = None,
    config: CEMConfig = DEFAULT_CEM,
    space: BufferSpace | None = None,
) -> BufferResult:
    """The exact maximiser of F over every free cell of ``grid`` (CEM's reference)."""
    return (space or BufferSpace(grid, config, reachable)).exhaustive(query)
