"""Shortest paths and geodesic distances on an :class:`~.grid.M2D` (the corner visibility
graph of its inflated grid), and the planner's distance adapters."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from .errors import NavGridError
from .raycast import LineOfSight, point_clear, segment_cells, segments_clear


@runtime_checkable
class OccupancyGrid(Protocol):
    """What geodesics read of a map (an :class:`~.grid.M2D`): its cells, free and inflated, and
    the conversions between cells and world coordinates."""

    resolution_m: float
    free: np.ndarray
    inflated: np.ndarray

    def world_to_grid(self, xy): ...

    def cell_to_world(self, rc): ...

    def is_free(self, xy): ...

__all__ = ["DEFAULT_MAX_SNAP_M", "Approach", "GeodesicDistance", "Geodesics", "NoPathError", "PathResult",
           "distance_matrix"]

DEFAULT_MAX_SNAP_M = 1.5

_EDGE_EPS = 1e-6     # cells; free query points are nudged this far inside their own cell
_PAIR_CHUNK = 1 << 21  # candidate point pairs per visibility chunk (memory bound)
_CORNER_ROWS_KEPT = 20000  # query points whose corner edges a Geodesics keeps (then starts over)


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


class NoPathError(RuntimeError):
    """No collision-free path between two points; ``result`` says why."""

    def __init__(self, result: PathResult):
        super().__init__(result.reason)
        self.result = result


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

    def __init__(self, grid: OccupancyGrid, max_snap_m: float = DEFAULT_MAX_SNAP_M,
                 corner_offset: float = 0.45):
        if not (0.0 <= corner_offset < 0.5):
            raise NavGridError(f"corner_offset must be in [0, 0.5), got {corner_offset}")
        self.corner_offset = float(corner_offset)
        if not isinstance(grid, OccupancyGrid):
            raise NavGridError(f"Geodesics needs an M2D, got {type(grid).__name__}")
        if not (max_snap_m >= 0):
            raise NavGridError(f"max_snap_m must be >= 0, got {max_snap_m}")
        self.grid = grid
        self.max_snap_m = float(max_snap_m)
        self._blocked = grid.inflated
        self._los = LineOfSight(self._blocked)
        self._corner_rows: dict[tuple[float, float, int], tuple[np.ndarray, np.ndarray]] = {}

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
            if not point_clear(self._blocked, gq):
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
            pi, kk, w_ = self._corners_seen(q, comp, qi, rc, lab_c, bit)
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

    def _corners_seen(self, q, comp, qi, rc, lab_c, bit):
        """The query-to-corner edges of the points ``q[qi]``: (point index, corner, length in
        cells), ordered by point then corner as one :meth:`_visible_pairs` call orders them.
        Each point's edges are computed once and kept (the same stands, objects and goals are
        queried again and again in an episode); every segment's test is independent of the
        others, so a kept row is exactly the row a fresh call would give."""
        cache = self._corner_rows
        missing = [i for i in qi if (q[i, 0], q[i, 1], comp[i]) not in cache]
        if missing:
            m = np.asarray(missing, dtype=np.int64)
            pi, kk, w_ = self._visible_pairs(q[m], comp[m], None, rc, lab_c, bit)
            if len(cache) + len(m) > _CORNER_ROWS_KEPT:
                cache.clear()
            cuts = np.searchsorted(pi, np.arange(len(m) + 1))
            for r, i in enumerate(missing):
                cache[(q[i, 0], q[i, 1], comp[i])] = (kk[cuts[r]:cuts[r + 1]], w_[cuts[r]:cuts[r + 1]])
        rows = [cache[(q[i, 0], q[i, 1], comp[i])] for i in qi]
        pi = np.concatenate([np.full(len(r[0]), i, dtype=np.int64) for i, r in zip(qi, rows, strict=True)])
        kk = np.concatenate([r[0] for r in rows])
        w_ = np.concatenate([r[1] for r in rows])
        return pi, kk, w_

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

    def __init__(self, geodesics: Geodesics | OccupancyGrid):
        if isinstance(geodesics, OccupancyGrid) and not isinstance(geodesics, Geodesics):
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


def distance_matrix(grid: OccupancyGrid | Geodesics, points) -> np.ndarray:
    """All-pairs geodesic distances (metres) between world points (N, 2) on ``grid``."""
    g = grid if isinstance(grid, Geodesics) else grid.geodesics
    return g.distance_matrix(points)
