"""M2D: frames, constructors (layout, episode, points) and inflation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mopor_maniskill.core.episode import Layout, Pose2D, Room
from mopor_maniskill.core.navgrid import M2D, Footprint, NavGridError

finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)


# ----------------------------------------------------------------------------- frames
@settings(max_examples=200, deadline=None)
@given(ox=finite, oy=finite, res=st.sampled_from([0.02, 0.05, 0.1, 0.25]),
       u=st.floats(0, 0.999), v=st.floats(0, 0.999))
def test_world_cell_round_trip(ox, oy, res, u, v):
    grid = M2D((ox, oy), res, np.zeros((40, 60), dtype=bool))
    x0, y0, x1, y1 = grid.bounds
    p = np.array([x0 + u * (x1 - x0), y0 + v * (y1 - y0)])
    rc = grid.world_to_cell(p)
    assert grid.in_bounds(rc)
    centre = grid.cell_to_world(rc)
    assert np.all(np.abs(centre - p) <= res / 2 + 1e-9)
    np.testing.assert_array_equal(grid.world_to_cell(centre), rc)
    np.testing.assert_allclose(grid.cell_to_world(grid.world_to_grid(p)), p, atol=1e-9)


def test_world_to_cell_is_vectorised_and_flags_outside():
    grid = M2D((1.0, 2.0), 0.5, np.zeros((4, 6), dtype=bool))
    rc = grid.world_to_cell([[1.1, 2.1], [3.9, 3.9], [0.9, 2.1], [4.1, 2.1]])
    np.testing.assert_array_equal(rc, [[0, 0], [3, 5], [0, -1], [0, 6]])
    np.testing.assert_array_equal(grid.in_bounds(rc), [True, True, False, False])
    np.testing.assert_array_equal(grid.is_free([[1.1, 2.1], [0.9, 2.1]]), [True, False])


# ----------------------------------------------------------------------------- inflation
def test_inflation_is_a_disk_around_occupied_squares():
    occ = np.zeros((41, 41), dtype=bool)
    occ[20, 20] = True
    grid = M2D((0.0, 0.0), 0.05, occ, agent_radius_m=0.25)
    inf = grid.inflated
    rows, cols = np.nonzero(inf)
    # distance from each blocked centre to the occupied square [19.5, 20.5]^2 (cells)
    d = np.hypot(np.maximum(np.abs(rows - 20) - 0.5, 0), np.maximum(np.abs(cols - 20) - 0.5, 0))
    assert d.max() <= 5.0 + 1e-9
    assert inf[20, 25] and inf[25, 20] and not inf[20, 26]    # 4.5 cells to the square
    assert inf[24, 24] and not inf[24, 25]                     # hypot(3.5, 3.5) < 5 < hypot(3.5, 4.5)
    assert grid.free.sum() == inf.size - inf.sum()
    assert not grid.with_agent_radius(0.0).inflated[20, 21]
    with pytest.raises(ValueError):
        grid.occupied[0, 0] = True                             # read-only


# ----------------------------------------------------------------------------- layout / episode
def test_from_layout_walls_doorway_and_outside(make_two_rooms):
    grid = M2D.from_layout(make_two_rooms(), agent_radius_m=0.25)
    occ = grid.occupied

    def occupied(x, y):
        r, c = grid.world_to_cell((x, y))
        return bool(occ[r, c])

    assert occupied(5.0, 1.0) and occupied(5.04, 5.0)          # shared wall
    assert not occupied(5.0, 3.0) and not occupied(5.0, 2.6)   # doorway [2.55, 3.45]
    assert occupied(5.0, 2.5) and occupied(5.0, 3.5)           # jambs
    assert occupied(0.0, 3.0) and occupied(10.0, 3.0) and occupied(4.0, 0.0)
    assert not occupied(2.5, 3.0) and not occupied(7.5, 3.0)
    x0, y0, x1, _ = grid.bounds
    assert x0 < -0.05 and x1 > 10.05 and occupied(x0 + 0.01, y0 + 0.01)   # margin is outside
    # the doorway's free gap after inflation: 0.9 m - 2 * 0.25 m, up to a cell either way
    r, _ = grid.world_to_cell((5.0, 3.0))
    col = grid.world_to_cell((5.0, 0.0))[1]
    free_rows = np.flatnonzero(grid.free[:, col])
    gap_m = len(free_rows) * grid.resolution_m
    assert r in free_rows and 0.3 <= gap_m <= 0.45


def test_from_layout_without_doorway_blocks_the_wall(make_two_rooms):
    grid = M2D.from_layout(make_two_rooms(door=False))
    col = grid.world_to_cell((5.0, 0.0))[1]
    assert grid.occupied[:, col].all()


def test_rotated_footprint_is_rasterised():
    room = Room("r", "office", 0.0, 0.0, 6.0, 6.0)
    fp = Footprint(Pose2D(3.0, 3.0, math.pi / 4), 2.0, 0.4)
    grid = M2D.from_layout(Layout(0, (room,), ()), [fp], agent_radius_m=0.0)

    def occupied(x, y):
        r, c = grid.world_to_cell((x, y))
        return bool(grid.occupied[r, c])

    along = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)])
    across = np.array([-along[1], along[0]])
    c = np.array([3.0, 3.0])
    assert occupied(*(c + 0.95 * along)) and occupied(*(c - 0.95 * along))
    assert occupied(*(c + 0.15 * across))
    assert not occupied(*(c + 1.1 * along)) and not occupied(*(c + 0.3 * across))
    # the area matches the footprint's, up to one cell around its perimeter
    area = grid.occupied[grid.world_to_cell((0.5, 0.5))[0]:grid.world_to_cell((5.5, 5.5))[0],
                         grid.world_to_cell((0.5, 0.5))[1]:grid.world_to_cell((5.5, 5.5))[1]].sum()
    area_m2 = area * grid.resolution_m ** 2
    assert 0.8 <= area_m2 <= 0.8 + 4.8 * grid.resolution_m * math.sqrt(2)


def test_from_episode_marks_receptacle_footprints(episode):
    grid = M2D.from_episode(episode)
    for rec in episode.receptacles:
        r, c = grid.world_to_cell((rec.pose.x, rec.pose.y))
        assert grid.occupied[r, c], rec.id
    mug = episode.objects[0].current.position
    assert not grid.is_free(mug[:2])            # the object stands on the table
    assert grid.is_free((episode.agent_start.x, episode.agent_start.y))


def test_bad_inputs_are_named():
    with pytest.raises(NavGridError, match="bool"):
        M2D((0, 0), 0.05, np.zeros((3, 3), dtype=int))
    with pytest.raises(NavGridError, match="resolution_m"):
        M2D((0, 0), 0.0, np.zeros((3, 3), dtype=bool))
    with pytest.raises(NavGridError, match="agent_radius_m"):
        M2D((0, 0), 0.05, np.zeros((3, 3), dtype=bool), agent_radius_m=-1.0)
    with pytest.raises(NavGridError, match="empty rectangle"):
        M2D.empty((0, 0, 0, 1))
    with pytest.raises(NavGridError, match="no rooms"):
        M2D.from_layout(Layout(0, (), ()))
    with pytest.raises(NavGridError, match="non-positive size"):
        Footprint(Pose2D(0, 0), 0.0, 1.0)


# ----------------------------------------------------------------------------- points
def test_from_points_keeps_the_height_band():
    pts = np.array([
        [1.02, 1.02, 0.00],   # floor
        [2.02, 1.02, 0.50],   # furniture
        [3.02, 1.02, 1.79],   # tall cupboard top: inside the band
        [4.02, 1.02, 2.40],   # ceiling
        [5.02, 1.02, 0.03],   # floor noise below the band
        [0.02, 0.02, 0.00], [6.02, 2.02, 0.00],   # extent
    ])
    grid = M2D.from_points(pts, resolution_m=0.1, agent_radius_m=0.0, margin_m=0.0)
    occ = {tuple(map(float, np.round(p[:2], 2))): bool(grid.occupied[tuple(grid.world_to_cell(p[:2]))])
           for p in pts[:5]}
    assert occ == {(1.02, 1.02): False, (2.02, 1.02): True, (3.02, 1.02): True,
                   (4.02, 1.02): False, (5.02, 1.02): False}
    assert grid.occupied.sum() == 2
    raised = M2D.from_points(pts + [0, 0, 1.0], resolution_m=0.1, agent_radius_m=0.0,
                             margin_m=0.0, floor_z_m=1.0)
    np.testing.assert_array_equal(raised.occupied, grid.occupied)


def test_from_points_min_points_and_unknown():
    wall = np.array([[2.05, 2.05, 1.0]] * 3 + [[3.05, 2.05, 1.0]])
    floor = np.array([[x + 0.05, 1.05, 0.0] for x in range(5)])
    pts = np.concatenate([wall, floor])
    g = M2D.from_points(pts, resolution_m=0.1, agent_radius_m=0.0, bounds_xy=(0, 0, 5, 3),
                        min_points_per_cell=2)
    assert g.occupied[tuple(g.world_to_cell((2.05, 2.05)))]
    assert not g.occupied[tuple(g.world_to_cell((3.05, 2.05)))]
    assert g.occupied.sum() == 1
    u = M2D.from_points(pts, resolution_m=0.1, agent_radius_m=0.0, bounds_xy=(0, 0, 5, 3),
                        unknown_is_occupied=True)
    assert (~u.occupied).sum() == 5                       # only the cells with floor points
    assert not u.occupied[tuple(u.world_to_cell((0.05, 1.05)))]


def test_from_points_drops_speckle_blobs():
    wall = np.array([[x * 0.1 + 1.05, 2.05, 1.0] for x in range(10)])   # a 10-cell wall
    stray = np.array([[4.05, 0.55, 0.7]])                                 # one flying pixel
    pts = np.concatenate([wall, stray])
    kw = {"resolution_m": 0.1, "agent_radius_m": 0.0, "bounds_xy": (0, 0, 5, 3)}
    assert M2D.from_points(pts, **kw).occupied.sum() == 11
    clean = M2D.from_points(pts, min_blob_cells=3, **kw)
    assert clean.occupied.sum() == 10
    assert not clean.occupied[tuple(clean.world_to_cell((4.05, 0.55)))]
    with pytest.raises(NavGridError, match="min_blob_cells"):
        M2D.from_points(pts, min_blob_cells=0, **kw)


def test_from_points_rejects_bad_arrays():
    with pytest.raises(NavGridError, match=r"\(N, 3\)"):
        M2D.from_points(np.zeros((4, 2)))
    with pytest.raises(NavGridError, match="NaN/inf.*row 1"):
        M2D.from_points(np.array([[0, 0, 1.0], [np.nan, 0, 1.0]]))
    with pytest.raises(NavGridError, match="band_m"):
        M2D.from_points(np.zeros((2, 3)), band_m=(1.0, 0.5))
    with pytest.raises(NavGridError, match="empty"):
        M2D.from_points(np.zeros((0, 3)))
    g = M2D.from_points(np.zeros((0, 3)), bounds_xy=(0, 0, 1, 1))
    assert g.shape == (20, 20) and not g.occupied.any()
