"""Geodesics on M2D: collision-free paths, distances, approach, unreachable targets."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.spatial import ConvexHull

from mopor_maniskill.core.episode import Layout, Pose2D, Room
from mopor_maniskill.core.navgrid import (
    M2D,
    Footprint,
    GeodesicDistance,
    Geodesics,
    NoPathError,
    distance_matrix,
    segment_cells,
    segments_clear,
)
from mopor_maniskill.core.navgrid.random_maps import random_partition_map
from mopor_maniskill.core.navgrid.raycast import LineOfSight


def assert_path_clear(grid: M2D, waypoints: np.ndarray):
    """Every cell each segment touches is free, and so is every point sampled every 5 mm."""
    assert len(waypoints) >= 2
    g = grid.world_to_grid(waypoints)
    for a, b in itertools.pairwise(g):
        cells = segment_cells(a, b)
        assert grid.free[cells[:, 0], cells[:, 1]].all(), (a, b)
    for a, b in itertools.pairwise(waypoints):
        n = max(2, int(np.hypot(*(b - a)) / 0.005) + 1)
        pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
        assert grid.is_free(pts).all(), (a, b)


def free_points(grid: M2D, n: int, rng, component=None) -> np.ndarray:
    geo = grid.geodesics
    lab = geo.labels
    ok = lab == (geo.main_component if component is None else component)
    cells = np.argwhere(ok)
    pick = cells[rng.choice(len(cells), n, replace=False)]
    return grid.cell_to_world(pick) + rng.uniform(-0.02, 0.02, (n, 2))


@pytest.fixture(scope="module")
def partition_map():
    return random_partition_map(7)


# ----------------------------------------------------------------------------- open room
@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.6, 5.4), min_size=4, max_size=4))
def test_open_room_distance_is_the_straight_line(c):
    grid = _open_room()
    a, b = np.array(c[:2]), np.array(c[2:])
    d = grid.geodesics.distance(a, b)
    straight = float(np.hypot(*(b - a)))
    assert d >= straight - 1e-12
    assert d == pytest.approx(straight, abs=1e-9)
    res = grid.geodesics.path(a, b)
    assert res.reachable and len(res.waypoints) == 2
    np.testing.assert_allclose(res.waypoints, [a, b], atol=1e-6)


_OPEN = {}


def _open_room() -> M2D:
    if "grid" not in _OPEN:
        _OPEN["grid"] = M2D.from_layout(Layout(0, (Room("r", "office", 0, 0, 6, 6),), ()))
    return _OPEN["grid"]


# ----------------------------------------------------------------------------- walls, doorways
def test_paths_avoid_walls_and_furniture(partition_map):
    grid = partition_map.grid
    rng = np.random.default_rng(0)
    pts = free_points(grid, 40, rng)
    geo = grid.geodesics
    for a, b in zip(pts[:20], pts[20:]):
        res = geo.path(a, b)
        assert res.reachable, res.reason
        assert_path_clear(grid, res.waypoints)
        assert geo.path_is_clear(res.waypoints)
        assert res.length_m >= np.hypot(*(b - a)) - 1e-9
        assert res.length_m == pytest.approx(np.hypot(*np.diff(res.waypoints, axis=0).T).sum())


@pytest.mark.parametrize("door_y", [1.0, 3.0, 5.0])
def test_path_between_rooms_goes_through_the_doorway(make_two_rooms, door_y):
    grid = M2D.from_layout(make_two_rooms(door_y=door_y))
    res = grid.geodesics.shortest_path((2.0, 3.0), (8.0, 3.2))
    assert_path_clear(grid, res.waypoints)
    wp = res.waypoints
    k = int(np.flatnonzero((wp[:-1, 0] < 5.0) & (wp[1:, 0] >= 5.0))[0])
    t = (5.0 - wp[k, 0]) / (wp[k + 1, 0] - wp[k, 0])
    y_cross = wp[k, 1] + t * (wp[k + 1, 1] - wp[k, 1])
    assert door_y - 0.45 + 0.2 <= y_cross <= door_y + 0.45 - 0.2   # inside the inflated gap
    assert len(wp) <= 8                                              # string-pulled
    straight = math.hypot(6.0, 0.2)
    via_door = math.hypot(3.0, door_y - 3.0) + math.hypot(3.0, door_y - 3.2)
    assert straight - 1e-9 <= res.length_m <= via_door + 0.1


def test_unreachable_room_gives_a_clear_result(make_two_rooms):
    grid = M2D.from_layout(make_two_rooms(door=False))
    geo = grid.geodesics
    a, b, c = (2.0, 3.0), (8.0, 3.0), (3.0, 1.0)
    assert geo.distance(a, b) == math.inf
    res = geo.path(a, b)
    assert not res.reachable and res.length_m == math.inf and len(res.waypoints) == 0
    assert "not reachable" in res.reason
    with pytest.raises(NoPathError) as err:
        geo.shortest_path(a, b)
    assert err.value.result.reason == res.reason
    d = geo.distance_matrix([a, b, c])
    assert d[0, 1] == d[1, 0] == d[1, 2] == math.inf
    assert d[0, 2] == pytest.approx(math.hypot(1.0, 2.0))
    np.testing.assert_array_equal(geo.distances_from(b, [a, c]), [math.inf, math.inf])


def test_points_outside_or_far_inside_obstacles(make_two_rooms):
    grid = M2D.from_layout(make_two_rooms())
    geo = Geodesics(grid, max_snap_m=0.1)
    res = geo.path((2.0, 3.0), (25.0, 3.0))
    assert not res.reachable and "outside the map" in res.reason and res.reason.startswith("goal")
    big = M2D.from_layout(Layout(0, (Room("r", "office", 0, 0, 6, 6),), ()),
                          [Footprint(Pose2D(3.0, 3.0), 2.0, 2.0)])
    g2 = Geodesics(big, max_snap_m=0.5)
    res = g2.path((1.0, 1.0), (3.0, 3.0))     # 1 m + 0.25 m from free space
    assert not res.reachable and "no free cell lies within 0.50 m" in res.reason
    assert g2.distance((1.0, 1.0), (3.0, 3.0)) == math.inf
    assert Geodesics(big, max_snap_m=1.5).distance((1.0, 1.0), (3.0, 3.0)) < math.inf


# ----------------------------------------------------------------------------- approach
def test_object_on_a_table_is_approached_from_the_nearest_free_cell(episode):
    grid = M2D.from_episode(episode)
    geo = grid.geodesics
    mug = episode.objects[0].current.position[:2]
    ap = geo.approach(mug)
    assert ap.ok and ap.snapped
    assert grid.is_free(ap.xy) and ap.component == geo.main_component
    # the table is 0.8 m deep: half of that plus the 0.25 m radius, plus at most ~one cell
    assert 0.4 + 0.25 - 1e-9 <= ap.snap_distance_m <= 0.4 + 0.25 + 0.08
    assert ap.snap_distance_m == pytest.approx(np.hypot(*(np.array(ap.xy) - mug)))
    start = (episode.agent_start.x, episode.agent_start.y)
    res = geo.shortest_path(start, mug)
    np.testing.assert_allclose(res.waypoints[-1], ap.xy)
    assert res.goal == ap
    free_ap = geo.approach(start)
    assert not free_ap.snapped and free_ap.snap_distance_m == 0.0
    assert np.hypot(*(np.array(free_ap.xy) - start)) < 1e-6


def test_approach_prefers_the_main_floor_over_a_pocket():
    occ = np.zeros((60, 60), dtype=bool)
    occ[20:40, 20:40] = True          # a closet: walls 5 cells thick around a free pocket
    occ[25:35, 25:35] = False
    grid = M2D((0.0, 0.0), 0.1, occ, agent_radius_m=0.0)
    outside = (0.5, 0.5)
    q = grid.cell_to_world((30, 24))  # in the closet wall, 1 cell from the pocket, 5 from outside
    ap = Geodesics(grid, max_snap_m=1.0).approach(q)
    assert ap.component == Geodesics(grid).main_component
    assert ap.snapped and ap.snap_distance_m == pytest.approx(0.5)
    assert Geodesics(grid, max_snap_m=1.0).distance(outside, q) < math.inf
    near = Geodesics(grid, max_snap_m=0.3)
    ap2 = near.approach(q)
    assert ap2.ok and ap2.component != near.main_component
    assert near.distance(outside, q) == math.inf
    assert "different free components" in near.path(outside, q).reason


# ----------------------------------------------------------------------------- all pairs
def test_all_pairs_is_symmetric_and_matches_single_queries(partition_map):
    grid = partition_map.grid
    geo = grid.geodesics
    rng = np.random.default_rng(3)
    on_furniture = np.array([[fp.pose.x, fp.pose.y] for fp in partition_map.footprints[:5]])
    pts = np.concatenate([free_points(grid, 15, rng), on_furniture])
    d = geo.distance_matrix(pts)
    assert d.shape == (20, 20)
    np.testing.assert_array_equal(d, d.T)
    np.testing.assert_array_equal(np.diag(d), 0.0)
    assert np.isfinite(d).all()
    ends = np.array([geo.approach(p).xy for p in pts])      # furniture points are snapped
    straight = np.hypot(*(ends[:, None] - ends[None]).transpose(2, 0, 1))
    assert (d >= straight - 1e-9).all()
    for i, j in [(0, 1), (2, 17), (16, 19), (5, 11)]:
        assert geo.distance(pts[i], pts[j]) == pytest.approx(d[i, j], abs=1e-9)
        assert geo.path(pts[i], pts[j]).length_m == pytest.approx(d[i, j], abs=1e-9)
    np.testing.assert_allclose(geo.distances_from(pts[4], pts), d[4], atol=1e-9)
    np.testing.assert_allclose(geo.pairwise(pts[:6], pts[6:]), d[:6, 6:], atol=1e-9)
    np.testing.assert_allclose(distance_matrix(grid, pts), d, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_never_longer_than_8_connected_never_shorter_than_straight(seed):
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(15, 50, 2))
    occ = rng.random((h, w)) < rng.uniform(0.01, 0.08)
    occ = ndimage.binary_dilation(occ, iterations=int(rng.integers(0, 3)))
    grid = M2D((0.0, 0.0), 0.1, occ, agent_radius_m=float(rng.choice([0.0, 0.1, 0.2])))
    geo = Geodesics(grid, max_snap_m=0.0)
    cells = np.argwhere(grid.free)
    if len(cells) < 2:
        return
    pts = grid.cell_to_world(cells[rng.choice(len(cells), min(8, len(cells)), replace=False)])
    d = geo.distance_matrix(pts)
    g8 = geo.grid_distance_matrix(pts, 8)
    np.testing.assert_array_equal(np.isinf(d), np.isinf(g8))     # same reachability
    f = np.isfinite(d)
    straight = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    assert (d[f] <= g8[f] + 1e-9).all()
    assert (d[f] >= straight[f] - 1e-9).all()
    i, j = np.argwhere(f & (d > 0))[0] if (f & (d > 0)).any() else (0, 0)
    if i != j:
        res = geo.path(pts[i], pts[j])
        assert_path_clear(grid, res.waypoints)


# ----------------------------------------------------------------------------- accuracy
def _around_convex(obstacle: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
    """Shortest path length from p to q around one convex obstacle (p, q outside it, segment
    crossing it): the shorter boundary chain of the hull of obstacle + {p, q}."""
    pts = np.concatenate([obstacle, [p, q]])
    hull = ConvexHull(pts).vertices
    n = len(pts)
    ip, iq = list(hull).index(n - 2), list(hull).index(n - 1)
    ring = pts[hull]
    seg = np.hypot(*(np.roll(ring, -1, axis=0) - ring).T)
    lo, hi = sorted((ip, iq))
    one = seg[lo:hi].sum()
    return float(min(one, seg.sum() - one))


def _rounded_square(c, half, r, per_arc=64):
    out = []
    for sx, sy, a0 in ((1, -1, -90), (1, 1, 0), (-1, 1, 90), (-1, -1, 180)):
        for t in np.linspace(math.radians(a0), math.radians(a0 + 90), per_arc):
            out.append((c[0] + sx * half + r * math.cos(t), c[1] + sy * half + r * math.sin(t)))
    return np.array(out)


def test_distance_around_a_box_is_close_to_the_continuous_optimum():
    r = 0.25
    grid = M2D.from_layout(Layout(0, (Room("r", "office", 0, 0, 10, 8),), ()),
                           [Footprint(Pose2D(5.0, 4.0), 2.0, 2.0)], agent_radius_m=r)
    geo = grid.geodesics
    for p, q in [((2.0, 4.0), (8.0, 4.0)), ((3.0, 2.5), (7.5, 5.0)), ((5.0, 1.5), (5.2, 6.5)),
                 ((3.5, 3.0), (6.5, 5.5))]:
        p, q = np.array(p), np.array(q)
        ours = geo.distance(p, q)
        true = _around_convex(_rounded_square((5.0, 4.0), 1.0, r), p, q)
        # paths keep >= r - res/sqrt(2) from the box, so they cannot beat that radius' optimum
        lower = _around_convex(_rounded_square((5.0, 4.0), 1.0, r - 0.05 / math.sqrt(2)), p, q)
        assert lower - 1e-6 <= ours <= true * 1.02, (p, q, ours, true)


# ----------------------------------------------------------------------------- fields
def test_distance_field(make_two_rooms):
    grid = M2D.from_layout(make_two_rooms())
    geo = grid.geodesics
    src, tgt = (2.0, 3.0), (8.0, 1.0)
    field = geo.distance_field(src)
    s = geo.approach(src).cell
    assert field[s] == 0.0
    assert np.isinf(field[grid.inflated]).all()
    centres = grid.cell_to_world(np.argwhere(np.isfinite(field)))
    straight = np.hypot(*(centres - grid.cell_to_world(np.array(s))).T)
    assert (field[np.isfinite(field)] >= straight - 1e-9).all()
    t = tuple(grid.world_to_cell(tgt))
    ours = geo.distance(src, tgt)
    assert ours - 0.08 <= field[t] <= ours * 1.03 + 0.08
    f8 = geo.distance_field(src, connectivity=8)
    assert f8[t] >= field[t] - 1e-9
    with pytest.raises(ValueError, match="connectivity"):
        geo.distance_field(src, connectivity=4)


def test_geodesic_distance_adapter_is_a_metric(partition_map):
    from mopor_maniskill.core.planning import Metric, as_metric

    grid = partition_map.grid
    fn = GeodesicDistance(grid)
    rng = np.random.default_rng(5)
    pts = free_points(grid, 6, rng)
    m = fn.precompute(pts)
    assert len(fn._cache) == 21
    a, b = tuple(pts[0]), tuple(pts[4])
    assert fn(a, b) == fn(b, a) == pytest.approx(m[0, 4])
    assert fn(a, b) == pytest.approx(grid.geodesics.distance(a, b))
    np.testing.assert_allclose(fn.pairwise(pts[:2], pts[2:]), m[:2, 2:], atol=1e-9)
    assert isinstance(fn, Metric) and as_metric(fn) is fn


# ----------------------------------------------------------------------------- line of sight
def test_segment_cells_are_closed():
    np.testing.assert_array_equal(segment_cells((0, 0), (0, 3)), [[0, 0], [0, 1], [0, 2], [0, 3]])
    diag = {tuple(c) for c in segment_cells((0, 0), (2, 2))}
    assert diag == {(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)}
    knight = {tuple(c) for c in segment_cells((0, 0), (1, 2))}
    assert knight == {(0, 0), (0, 1), (1, 1), (1, 2)}
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 1] = True
    assert not segments_clear(blocked, [(0, 0)], [(2, 2)])[0]    # grazes a blocked corner
    assert segments_clear(blocked, [(1, 0)], [(2, 2)])[0]
    assert not segments_clear(blocked, [(0, 0)], [(5, 0)])[0]    # leaves the grid


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_fast_line_of_sight_matches_the_reference(seed):
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(8, 80, 2))
    blocked = rng.random((h, w)) < rng.uniform(0.0, 0.2)
    blocked = ndimage.binary_dilation(blocked, iterations=int(rng.integers(0, 4)))
    n = 300
    a = rng.uniform(-0.5, [h - 0.5, w - 0.5], (n, 2))
    b = a + rng.normal(0, rng.uniform(1, 40), (n, 2))
    b = np.clip(b, -0.5, [h - 0.5, w - 0.5])
    a[::3] = np.round(a[::3])                 # cell centres: exact diagonals and ties
    b[::3] = np.round(b[::3])
    b[::7] = a[::7]                           # zero-length segments
    los = LineOfSight(blocked, factor=int(rng.choice([2, 4])))
    np.testing.assert_array_equal(los.clear(a, b), segments_clear(blocked, a, b))
    # the block walk itself (clear() hands a batch of few segments to the plain walk)
    np.testing.assert_array_equal(los._clear_walk(a, b), segments_clear(blocked, a, b))


# ----------------------------------------------------------------------------- random partition maps
def test_random_partition_map_is_seeded_and_connected():
    a, b = random_partition_map(11), random_partition_map(11)
    np.testing.assert_array_equal(a.grid.occupied, b.grid.occupied)
    assert a.layout == b.layout and a.footprints == b.footprints
    assert not np.array_equal(a.grid.occupied, random_partition_map(12).grid.occupied)
    x0, y0, x1, y1 = a.layout.bounds
    assert (x0, y0, x1, y1) == (0.0, 0.0, 20.0, 15.0)
    assert 3 <= len(a.layout.rooms) <= 7 and len(a.layout.doorways) == len(a.layout.rooms) - 1
    centres = np.array([r.center for r in a.layout.rooms])
    d = Geodesics(a.grid, max_snap_m=3.0).distance_matrix(centres)
    assert np.isfinite(d).all()


def test_a_base_at_the_side_of_a_one_cell_strip_still_has_a_path():
    # seed 23 multi-10-po episode 15's apartment: the oracle's base picked an object here, beside
    # a wall in a one-cell-wide free strip; from the exact point no corner was visible, so no
    # stand and no path was found for four steps in a row although its cell is connected
    from mopor_maniskill.benchmark.generator import generate_episode

    spec = generate_episode("multi-10-po", 23, 15)
    grid = M2D.from_episode(spec)
    here, there = (0.3495679497718811, 6.587806224822), (2.525, 8.425)
    res = grid.geodesics.path(here, there)
    assert res.reachable, res.reason
    assert tuple(res.waypoints[0]) == here and tuple(res.waypoints[-1]) == there
    assert_path_clear(grid, res.waypoints)
    assert grid.geodesics.distance(here, there) == pytest.approx(res.length_m)


def test_every_distance_query_agrees_with_the_path_beside_a_one_cell_strip():
    # the planners rank and order by pairwise/distance_matrix; before the cell-centre retry
    # reached them they saw an infinite leg where path() found one
    from mopor_maniskill.benchmark.generator import generate_episode

    spec = generate_episode("multi-10-po", 23, 15)
    geo = M2D.from_episode(spec).geodesics
    here, there = (0.3495679497718811, 6.587806224822), (2.525, 8.425)
    length = geo.path(here, there).length_m
    pts = np.array([here, there])
    assert geo.distance_matrix(pts)[0, 1] == pytest.approx(length)
    assert geo.distance_matrix(pts)[1, 0] == pytest.approx(length)
    assert geo.pairwise(pts[:1], pts[1:])[0, 0] == pytest.approx(length)
    assert geo.pairwise(pts[1:], pts[:1])[0, 0] == pytest.approx(length)
    assert geo.distances_from(here, pts[1:])[0] == pytest.approx(length)


def test_kept_corner_edges_answer_exactly_as_a_fresh_map(partition_map):
    """A Geodesics keeps each query point's corner edges between queries; the answers of a
    map that has seen the points before are bit-identical to those of a fresh one."""
    grid = partition_map.grid
    rng = np.random.default_rng(5)
    pts = free_points(grid, 12, rng)
    warm = Geodesics(grid)
    for _ in range(3):  # the same points again and again, in other groupings
        sub = pts[rng.permutation(len(pts))[:7]]
        fresh = Geodesics(grid)
        np.testing.assert_array_equal(warm.distance_matrix(sub), fresh.distance_matrix(sub))
        np.testing.assert_array_equal(warm.pairwise(sub[:3], pts), Geodesics(grid).pairwise(sub[:3], pts))
        a, b = warm.path(sub[0], sub[1]), Geodesics(grid).path(sub[0], sub[1])
        np.testing.assert_array_equal(a.waypoints, b.waypoints)
        assert a.length_m == b.length_m
    assert len(warm._corner_rows) == len(pts)
