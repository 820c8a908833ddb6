"""DBSCAN labels, the same as open3d's ``PointCloud.cluster_dbscan``, in a fraction of its time.

Fusion (:mod:`.fusion`) keeps the largest DBSCAN cluster of every instance's pooled points. The
clouds are dense (thousands of points within ``eps`` of each other), where a radius search per
point, as open3d does it, is the whole cost of a multi-40 episode's perception (docs/timing.md).
Here a grid with cells of side ``eps / sqrt(12)`` does most of the work: any two points of one
cell or of two touching cells (26-neighbourhood) are closer than ``eps``, so a point whose
neighbourhood of 27 cells holds at least ``min_points`` points is a core point, and core points
of touching cells share a cluster, with no distance computed. Only the points of sparse
neighbourhoods are counted exactly, and only clusters not yet joined are tested for a pair of
core points closer than ``eps`` (k-d trees). A sparse cloud (few points per occupied cell, many
points in sparse neighbourhoods, or many clusters of touching cells: a piece of furniture seen
from afar) is labelled from every pair of points within ``eps``, found by one k-d tree query
(:func:`_pair_labels`; a few times faster than open3d's radius search and set per point). Both
ways the labels follow open3d's definition:
clusters are numbered in the order of their lowest-index core point, a point that is not a core
point joins the earliest cluster with a core point within ``eps``, and the rest is noise (-1).
Distances exactly equal to ``eps`` (open3d: strictly closer; here: at most) are the one
difference, and they have probability zero for measured points.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["MAX_GRID_CLUSTERS", "MAX_UNSURE_FRACTION", "MIN_POINTS_PER_CELL", "dbscan_labels"]

MAX_UNSURE_FRACTION = 0.2
"""Above this fraction of points whose neighbourhood of cells is too sparse to call them core
points, the cloud is sparse: its labels come from the pairs of points within ``eps``."""
MIN_POINTS_PER_CELL = 2.0
"""Below this mean of points per occupied cell the cloud is sparse: its labels come from every
pair of points within ``eps`` at once, without the grid's work (which would hand it on)."""
MAX_GRID_CLUSTERS = 24
"""Above this many clusters of touching cells the cloud is sparse: its labels come from the pairs
of points within ``eps`` (few there; the pairwise joining of clusters here is not cheap)."""

_TOUCHING = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], dtype=np.int64)


class _UnionFind:
    def __init__(self, n: int):
        self.parent = np.arange(n)

    def find(self, a: int) -> int:
        p = self.parent
        root = a
        while p[root] != root:
            root = p[root]
        while p[a] != root:
            p[a], a = root, p[a]
        return root

    def union(self, a: int, b: int) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[max(ra, rb)] = min(ra, rb)
        return True


def dbscan_labels(points: np.ndarray, eps: float, min_points: int) -> np.ndarray:
    """DBSCAN cluster label of every point (-1: noise), as open3d's ``cluster_dbscan(eps,
    min_points)`` numbers them; a point's own position counts among its ``min_points``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(pts)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return labels
    if not (math.isfinite(eps) and eps > 0):
        raise ValueError(f"dbscan_labels: eps must be a positive number, got {eps}")
    side = eps / math.sqrt(12.0) * (1.0 - 1e-9)
    cells = np.floor((pts - pts.min(0)) / side).astype(np.int64)
    span = cells.max(0) + 3
    key = ((cells[:, 0] + 1) * span[1] + cells[:, 1] + 1) * span[2] + cells[:, 2] + 1
    ukey, cell_of, per_cell = np.unique(key, return_inverse=True, return_counts=True)
    if n < MIN_POINTS_PER_CELL * len(ukey):  # sparse: the grid would hand it on anyway
        return _pair_labels(pts, eps, min_points)
    cell_of = cell_of.reshape(-1)
    ucells = cells[_first_index(cell_of, len(ukey))]
    # neighbour cells of each occupied cell (index into ukey, or -1)
    nb_keys = ((ucells[:, None, 0] + 1 + _TOUCHING[None, :, 0]) * span[1] + ucells[:, None, 1] + 1
               + _TOUCHING[None, :, 1]) * span[2] + ucells[:, None, 2] + 1 + _TOUCHING[None, :, 2]
    pos = np.searchsorted(ukey, nb_keys)
    pos = np.minimum(pos, len(ukey) - 1)
    nb_cell = np.where(ukey[pos] == nb_keys, pos, -1)
    near = np.where(nb_cell >= 0, per_cell[np.maximum(nb_cell, 0)], 0).sum(1)  # points surely within eps

    core = near[cell_of] >= min_points
    unsure = np.flatnonzero(~core)
    if len(unsure) > MAX_UNSURE_FRACTION * n:  # a sparse cloud: the grid gains nothing there
        return _pair_labels(pts, eps, min_points)
    if len(unsure):
        tree = cKDTree(pts)
        counts = tree.query_ball_point(pts[unsure], eps, return_length=True)
        core[unsure] = counts >= min_points
    core_idx = np.flatnonzero(core)
    if len(core_idx) == 0:
        return labels

    # clusters of core points: one node per cell (its core points are all within eps), joined
    # first across touching cells, then where two core points are closer than eps
    cell_has_core = np.zeros(len(ukey), dtype=bool)
    cell_has_core[cell_of[core_idx]] = True
    src = np.repeat(np.arange(len(ukey)), nb_cell.shape[1])
    dst = nb_cell.reshape(-1)
    ok = (dst >= 0) & cell_has_core[src] & cell_has_core[np.maximum(dst, 0)]
    graph = coo_matrix((np.ones(int(ok.sum()), dtype=bool), (src[ok], dst[ok])), shape=(len(ukey), len(ukey)))
    _, comp_of_cell = connected_components(graph, directed=False)
    comp = np.unique(comp_of_cell[cell_of[core_idx]], return_inverse=True)[1].reshape(-1)  # per core point
    if comp.max() >= MAX_GRID_CLUSTERS:  # a sparse cloud: the grid gains nothing there
        return _pair_labels(pts, eps, min_points)
    uf = _UnionFind(int(comp.max()) + 1)
    if not _join_near_clusters(pts[core_idx], comp, uf, eps, budget=n):
        return _pair_labels(pts, eps, min_points)

    root = np.array([uf.find(int(c)) for c in range(len(uf.parent))])[comp]
    _, first, which = np.unique(root, return_index=True, return_inverse=True)  # core_idx ascending: first = lowest
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    labels[core_idx] = rank[which.reshape(-1)]

    border = np.flatnonzero(~core)
    if len(border):
        core_tree = cKDTree(pts[core_idx])
        for i, nbs in zip(border, core_tree.query_ball_point(pts[border], eps)):
            if nbs:
                labels[i] = int(labels[core_idx[nbs]].min())
    return labels


def _pair_labels(pts: np.ndarray, eps: float, min_points: int) -> np.ndarray:
    """open3d's labels of a sparse cloud from every pair of points within ``eps`` (one k-d tree
    query, ``query_pairs``) rather than a radius search and a set per point: a point is core when
    it and its neighbours number ``min_points``; core points closer than ``eps`` share a cluster
    (connected components), numbered by their lowest-index core point; any other point joins
    the earliest cluster with a core point within ``eps``, or is noise. A few times faster than
    open3d where each point has tens of neighbours, as in the furniture clouds."""
    n = len(pts)
    labels = np.full(n, -1, dtype=np.int64)
    pairs = cKDTree(pts).query_pairs(eps, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    count = 1 + np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    core = count >= min_points
    core_idx = np.flatnonzero(core)
    if len(core_idx) == 0:
        return labels
    both = core[i] & core[j]
    graph = coo_matrix((np.ones(int(both.sum()), dtype=bool), (i[both], j[both])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    _, first, which = np.unique(comp[core_idx], return_index=True, return_inverse=True)  # first = lowest index
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    labels[core_idx] = rank[which.reshape(-1)]
    # border points: the lowest label among their core neighbours
    big = np.iinfo(np.int64).max
    border = np.full(n, big, dtype=np.int64)
    for a, b in ((i, j), (j, i)):
        m = ~core[a] & core[b]
        np.minimum.at(border, a[m], labels[b[m]])
    has = ~core & (border < big)
    labels[has] = border[has]
    return labels


def _first_index(groups: np.ndarray, n_groups: int) -> np.ndarray:
    """For each group id 0..n_groups-1, the index of one member."""
    out = np.empty(n_groups, dtype=np.int64)
    out[groups] = np.arange(len(groups))
    return out


def _join_near_clusters(core_pts, comp, uf: _UnionFind, eps: float, budget: int) -> bool:
    """Join the clusters (``comp``: a cluster per core point, so far) that hold two core points
    closer than ``eps``, until no two clusters left do; False (given up) once more than
    ``budget`` point queries would be needed."""
    trees: dict[int, cKDTree] = {}
    while True:
        roots = np.array([uf.find(int(c)) for c in range(len(uf.parent))])[comp]
        ids = np.unique(roots)
        if len(ids) < 2:
            return True
        groups = [np.flatnonzero(roots == r) for r in ids]
        lo = np.array([core_pts[g].min(0) for g in groups])
        hi = np.array([core_pts[g].max(0) for g in groups])
        merged = False
        for a in range(len(groups)):
            for b in range(a + 1, len(groups)):
                if uf.find(int(ids[a])) == uf.find(int(ids[b])):
                    continue
                gap = np.maximum(0.0, np.maximum(lo[a] - hi[b], lo[b] - hi[a]))
                if float(np.linalg.norm(gap)) > eps:
                    continue
                small, big = (a, b) if len(groups[a]) <= len(groups[b]) else (b, a)
                budget -= len(groups[small])
                if budget < 0:
                    return False
                key = (int(ids[big]), len(groups[big]))
                if key not in trees:
                    trees[key] = cKDTree(core_pts[groups[big]])
                d, _ = trees[key].query(core_pts[groups[small]], distance_upper_bound=eps)
                if float(d.min()) <= eps:
                    uf.union(int(ids[a]), int(ids[b]))
                    merged = True
        if not merged:
            return True
