"""Geodesic distances on the navigation grid: speed and accuracy (single thread).

Speed: all-pairs distances among 100 points on random 20 m x 15 m apartment maps at 5 cm cells
(``random_partition_map``; 80 points on free floor, 20 on furniture, which are snapped to
the nearest free cell). *cold* = a fresh ``Geodesics`` (components, corners, corner
visibility graph) plus the query; *warm* = the query on a map whose corner graph is built.
For scale, the same all-pairs by one 8-connected grid Dijkstra per source (scipy).

Accuracy: against the true Euclidean shortest path of a disk robot (radius 0.25 m) on simple
maps, computed in continuous geometry: obstacles grown by the radius are rounded rectangles
(sampled as fine convex polygons), and the shortest path is found on their exact visibility
graph. Reported for the corner-visibility method and for 8- and 16-connected grid Dijkstra.

Run: ``.venv/bin/python benchmarks/geodesic_speed.py`` (last line: ``geodesic_speed ...``).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import math
import statistics
import time
from dataclasses import dataclass

import numpy as np
import tyro
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from mopor_maniskill.core.episode import Doorway, Layout, Pose2D, Room
from mopor_maniskill.core.navgrid import M2D, Footprint, Geodesics
from mopor_maniskill.core.navgrid.random_maps import random_partition_map


@dataclass(frozen=True)
class Args:
    """Options of the geodesic benchmark."""

    seeds: int = 5
    """number of random maps (seeds 0..seeds-1) for the speed figures"""
    points: int = 100
    """query points per map"""
    repeats: int = 5
    """timing repeats per map (the median is reported)"""
    pairs: int = 200
    """random point pairs per accuracy map"""
    grid_reference: bool = True
    """also time the 8-connected grid Dijkstra all-pairs on the first map"""


# ----------------------------------------------------------------------------- speed
def _points(vl, n: int, rng) -> np.ndarray:
    geo = Geodesics(vl.grid)
    free = np.argwhere(geo.labels == geo.main_component)
    n_on = min(n // 5, len(vl.footprints))
    cells = free[rng.choice(len(free), n - n_on, replace=False)]
    pts = vl.grid.cell_to_world(cells) + rng.uniform(-0.02, 0.02, (len(cells), 2))
    on = np.array([[fp.pose.x, fp.pose.y] for fp in vl.footprints])[
        rng.choice(len(vl.footprints), n_on, replace=False)].reshape(-1, 2)
    return np.concatenate([pts, on])


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def speed(args: Args) -> tuple[float, float, float, float]:
    cold_all, warm_all, cold_cpu, warm_cpu = [], [], [], []
    for seed in range(args.seeds):
        vl = random_partition_map(seed)
        pts = _points(vl, args.points, np.random.default_rng(seed))
        cold, warm = [], []
        for _ in range(args.repeats):
            geo = Geodesics(vl.grid)
            cold.append(_timed(lambda g=geo, p=pts: g.distance_matrix(p))[:2])
            warm.append(_timed(lambda g=geo, p=pts: g.distance_matrix(p))[:2])
        d = geo.distance_matrix(pts)
        n_inf = int(np.isinf(d).sum())
        cw, cc = (statistics.median(x) for x in zip(*cold))
        ww, wc = (statistics.median(x) for x in zip(*warm))
        cold_all.append(cw)
        warm_all.append(ww)
        cold_cpu.append(cc)
        warm_cpu.append(wc)
        h, w = vl.grid.shape
        print(f"map seed={seed}: {len(vl.layout.rooms)} rooms, {len(vl.layout.doorways)} doorways, "
              f"{len(vl.footprints)} footprints, {h}x{w} cells, {geo.n_corners} corners, "
              f"{len(geo._corner_edges[0])} corner edges")
        print(f"  all-pairs {len(pts)} points: cold wall={cw:.3f} s cpu={cc:.3f} s | "
              f"warm wall={ww:.3f} s cpu={wc:.3f} s | unreachable pairs={n_inf}")
        if seed == 0 and args.grid_reference:
            tw, tc, g8 = _timed(lambda g=geo, p=pts: g.grid_distance_matrix(p, 8))
            # the grid methods measure between approach-cell centres: compare on those
            centres = vl.grid.cell_to_world(np.array([geo.approach(p).cell for p in pts]))
            d = geo.distance_matrix(centres)
            g8 = geo.grid_distance_matrix(centres, 8)
            g16 = geo.grid_distance_matrix(centres, 16)
            f = np.isfinite(d) & (d > 0.5)
            r8 = (g8[f] - d[f]) / d[f]
            r16 = (g16[f] - d[f]) / d[f]
            print(f"  reference: 8-connected grid Dijkstra, {len(pts)} sources: wall={tw:.2f} s "
                  f"cpu={tc:.2f} s; on the same cell centres grid8 is {100 * r8.mean():+.2f}% "
                  f"(range {100 * r8.min():+.2f}% .. {100 * r8.max():+.2f}%) and grid16 "
                  f"{100 * r16.mean():+.2f}% ({100 * r16.min():+.2f}% .. {100 * r16.max():+.2f}%) "
                  f"longer than ours")
    return tuple(statistics.median(x) for x in (cold_all, warm_all, cold_cpu, warm_cpu))


# ----------------------------------------------------------------------------- continuous truth
def _rounded_rect(x0, y0, x1, y1, r, per_arc=16) -> np.ndarray:
    """CCW convex polygon: the rectangle grown by a disk of radius r (arc points on the
    circle, so the polygon lies inside the true shape; chord error r*(1-cos(pi/(4*per_arc))))."""
    out = []
    for cx, cy, a0 in ((x1, y0, -90), (x1, y1, 0), (x0, y1, 90), (x0, y0, 180)):
        for t in np.linspace(math.radians(a0), math.radians(a0 + 90), per_arc + 1):
            out.append((cx + r * math.cos(t), cy + r * math.sin(t)))
    return np.array(out)


def _visible(a: np.ndarray, b: np.ndarray, polys: list[np.ndarray]) -> np.ndarray:
    """Segments a[k]-b[k] that do not enter the interior of any convex polygon (touching the
    boundary is allowed): separating-axis test on edge normals and the segment normal."""
    ok = np.ones(len(a), dtype=bool)
    tol = 1e-9
    for P in polys:
        e = np.roll(P, -1, axis=0) - P
        nrm = np.stack([e[:, 1], -e[:, 0]], axis=1)            # outward for CCW
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        pmax = np.einsum("ij,ij->i", nrm, P)                    # polygon extent along own normals
        pmin = (P @ nrm.T).min(axis=0)
        sa, sb = a @ nrm.T, b @ nrm.T                            # (K, E)
        sep = (np.minimum(sa, sb) >= pmax - tol) | (np.maximum(sa, sb) <= pmin + tol)
        sep = sep.any(axis=1)
        d = b - a
        sn = np.stack([-d[:, 1], d[:, 0]], axis=1)
        sn /= np.maximum(np.linalg.norm(sn, axis=1, keepdims=True), 1e-300)
        proj = sn @ P.T                                          # (K, V)
        s0 = np.einsum("ij,ij->i", sn, a)
        sep |= (proj.min(axis=1) >= s0 - tol) | (proj.max(axis=1) <= s0 + tol)
        ok &= sep
    return ok


def true_distances(polys: list[np.ndarray], pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Euclidean shortest path lengths pa[k] -> pb[k] around the polygons (exact visibility
    graph over polygon vertices; the query points are sources and sinks only)."""
    V = np.concatenate(polys)
    m, n = len(V), len(pa)
    ii, jj = np.triu_indices(m, 1)
    vis = _visible(V[ii], V[jj], polys)
    src, dst, w = [ii[vis], jj[vis]], [jj[vis], ii[vis]], []
    w = [np.hypot(*(V[jj[vis]] - V[ii[vis]]).T)] * 2
    for k, (P, tgt_off) in enumerate(((pa, m), (pb, m + n))):
        qi = np.repeat(np.arange(n), m)
        vi = np.tile(np.arange(m), n)
        ok = _visible(P[qi], V[vi], polys)
        if k == 0:
            src.append(m + qi[ok]); dst.append(vi[ok])
        else:
            src.append(vi[ok]); dst.append(m + n + qi[ok])
        w.append(np.hypot(*(V[vi[ok]] - P[qi[ok]]).T))
    direct = _visible(pa, pb, polys)
    src.append(m + np.flatnonzero(direct)); dst.append(m + n + np.flatnonzero(direct))
    w.append(np.hypot(*(pb[direct] - pa[direct]).T))
    g = csr_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))),
                   shape=(m + 2 * n, m + 2 * n))
    d = dijkstra(g, directed=True, indices=m + np.arange(n))
    return d[np.arange(n), m + n + np.arange(n)]


# ----------------------------------------------------------------------------- accuracy maps
R_AGENT = 0.25


def _box_case():
    room = Room("room", "living_room", 0.0, 0.0, 10.0, 8.0)
    layout = Layout(0, (room,), ())
    box = (4.0, 3.0, 6.0, 5.0)
    fp = Footprint(Pose2D(5.0, 4.0, 0.0), 2.0, 2.0)
    grid = M2D.from_layout(layout, [fp], agent_radius_m=R_AGENT)
    return "box 2x2 m in a 10x8 m room", grid, [_rounded_rect(*box, R_AGENT)], (1.2, 1.2, 8.8, 6.8)


def _door_case():
    t = 0.1
    a = Room("a", "living_room", 0.0, 0.0, 5.0, 6.0)
    b = Room("b", "kitchen", 5.0, 0.0, 10.0, 6.0)
    door = Doorway("d", "a", "b", 5.0, 3.0, 0.9, "y")
    grid = M2D.from_layout(Layout(0, (a, b), (door,), wall_thickness=t), agent_radius_m=R_AGENT)
    h = t / 2
    walls = [(5 - h, -h, 5 + h, 3 - 0.45), (5 - h, 3 + 0.45, 5 + h, 6 + h),   # the two jambs
             (-h, -h, 10 + h, h), (-h, 6 - h, 10 + h, 6 + h),                 # outer walls
             (-h, -h, h, 6 + h), (10 - h, -h, 10 + h, 6 + h)]
    jambs = [_rounded_rect(*w, R_AGENT) for w in walls]
    return "two 5x6 m rooms, 0.9 m doorway", grid, jambs, (1.0, 1.0, 9.0, 5.0)


def _open_case():
    room = Room("room", "living_room", 0.0, 0.0, 20.0, 15.0)
    grid = M2D.from_layout(Layout(0, (room,), ()), agent_radius_m=R_AGENT)
    return "open 20x15 m room", grid, [], (0.5, 0.5, 19.5, 14.5)


def accuracy(args: Args) -> None:
    print(f"accuracy vs the continuous Euclidean shortest path (disk robot r={R_AGENT} m, "
          f"5 cm cells), {args.pairs} random pairs per map; (method - true) / true:")
    rng = np.random.default_rng(123)
    for name, grid, polys, (x0, y0, x1, y1) in (_open_case(), _box_case(), _door_case()):
        geo = Geodesics(grid, max_snap_m=0.0)
        pa, pb = [], []
        while len(pa) < args.pairs:
            p, q = rng.uniform((x0, y0), (x1, y1), (2, 2))
            if geo.grid.is_free(p) and geo.grid.is_free(q) and np.hypot(*(q - p)) > 1.0 and \
                    all(_point_outside(P, p) and _point_outside(P, q) for P in polys):
                pa.append(p)
                pb.append(q)
        pa, pb = np.array(pa), np.array(pb)
        truth = true_distances(polys, pa, pb) if polys else np.hypot(*(pb - pa).T)
        ours = np.array([geo.distance(p, q) for p, q in zip(pa, pb)])
        g8 = np.array([geo.grid_distance_matrix([p, q], 8)[0, 1] for p, q in zip(pa, pb)])
        g16 = np.array([geo.grid_distance_matrix([p, q], 16)[0, 1] for p, q in zip(pa, pb)])
        print(f"  {name}:")
        for label, d in (("corner visibility (ours)", ours), ("grid 8-connected", g8),
                         ("grid 16-connected", g16)):
            rel = (d - truth) / truth
            ab = d - truth
            print(f"    {label:25s} mean {100 * rel.mean():+.3f}%  min {100 * rel.min():+.3f}%  "
                  f"max {100 * rel.max():+.3f}%  | abs max {ab.max():+.3f} m, min {ab.min():+.3f} m")


def _point_outside(P: np.ndarray, p: np.ndarray) -> bool:
    e = np.roll(P, -1, axis=0) - P
    nrm = np.stack([e[:, 1], -e[:, 0]], axis=1)
    return bool(((p - P) * nrm).sum(axis=1).max() > 0)


def main(argv: list[str] | None = None) -> int:
    args = tyro.cli(Args, args=argv)
    cold, warm, cold_cpu, warm_cpu = speed(args)
    accuracy(args)
    print(f"geodesic_speed all_pairs_points={args.points} map=20x15m res=0.05m "
          f"cold_s={cold:.3f} warm_s={warm:.3f} cold_cpu_s={cold_cpu:.3f} warm_cpu_s={warm_cpu:.3f} "
          f"(medians over {args.seeds} maps, 1 thread)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
