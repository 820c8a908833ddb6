"""The agent's own maps: M^2D from depth frames, receptacles fitted to perceived boxes with the
catalog, supports from perceived boxes (docs/design.md, "Agent side and skills")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mopor_maniskill.core.agent_episode import AgentEpisode, ReceptacleModel, support_of_box
from mopor_maniskill.core.agent_model import camera_pose, intrinsics
from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.core.furniture import build_furniture
from mopor_maniskill.core.navgrid import M2D
from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES
from mopor_maniskill.core.receptacle_grid import SurfaceRect
from mopor_maniskill.core.world_model import ObjectEntry, ReceptacleEntry
from mopor_maniskill.perception import CameraFrame
from mopor_maniskill.perception.floor_map import FloorEvidence, FloorMapConfig
from mopor_maniskill.perception.receptacle_model import (
    agent_episode_from_perception,
    fit_receptacle,
)

W = H = 64


def _extrinsic(base: Pose2D) -> np.ndarray:
    pos, R = camera_pose(base)  # columns: forward, left, up
    R_cw = np.stack([-R[:, 1], -R[:, 2], R[:, 0]], axis=1)
    return np.concatenate([R_cw.T, (-R_cw.T @ pos)[:, None]], axis=1)


def render(base: Pose2D, boxes) -> CameraFrame:
    """Ray-cast the floor (z = 0) and axis-aligned boxes from the agent's camera at ``base``."""
    K, E = intrinsics(W, H), _extrinsic(base)
    R, t = E[:, :3], E[:, 3]
    origin = -R.T @ t
    v, u = np.mgrid[0:H, 0:W]
    d_world = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0], (v + 0.5 - K[1, 2]) / K[1, 1], np.ones_like(u, float)], -1) @ R
    best = np.where(d_world[..., 2] < 0, -origin[2] / np.minimum(d_world[..., 2], -1e-9), np.inf)
    for b in boxes:
        lo, hi = np.array(b.center) - np.array(b.size) / 2, np.array(b.center) + np.array(b.size) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - origin) / d_world, (hi - origin) / d_world
        tmin, tmax = np.nanmax(np.minimum(t1, t2), axis=-1), np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (tmax >= tmin) & (tmin > 0) & (tmin < best)
        best[hit] = tmin[hit]
    depth = np.where(np.isfinite(best), best, 0.0)
    return CameraFrame(depth, np.zeros((H, W), int), K, E)


BOUNDS = (-0.5, -2.0, 4.0, 2.0)
BOX = Box3D((2.5, 0.0, 0.4), (0.5, 0.6, 0.8))
DOOR = Box3D((1.3, 0.0, 0.5), (0.02, 0.5, 0.8))  # a door panel standing on the floor, seen end-on


def _occupied(grid: M2D, xy) -> bool:
    r, c = grid.world_to_cell(xy)
    return bool(grid.occupied[r, c])


def test_an_obstacle_seen_is_occupied_its_floor_free_and_unseen_cells_follow_the_policy():
    ev = FloorEvidence()
    ev.add(render(Pose2D(0.0, 0.0, 0.0), [BOX]))
    grid = ev.to_m2d(BOUNDS)
    assert _occupied(grid, (2.27, 0.0))  # the box's front face
    assert not _occupied(grid, (1.2, 0.0))  # floor in front of it
    assert _occupied(grid, (2.9, 0.0))  # behind it: never seen
    assert not ev.to_m2d(BOUNDS, unknown_is_occupied=False).occupied[tuple(grid.world_to_cell((2.9, 0.0)))]
    assert _occupied(grid, (-0.4, 0.0))  # behind the camera: never seen
    # the grid is one geodesics work on: around the box, never through it
    geo = grid.geodesics
    assert math.isfinite(geo.distance((0.6, 0.0), (1.6, 0.4)))


def test_a_door_open_in_fewer_frames_than_its_floor_showed_leaves_the_floor_free():
    base = Pose2D(0.0, 0.0, 0.0)
    ev = FloorEvidence()
    ev.add(render(base, [DOOR]))
    face = (1.27, 0.0)  # the cell of the panel's face (x 1.29)
    assert _occupied(ev.to_m2d(BOUNDS), face)  # one frame, the door in it: an obstacle
    ev.add(render(base, [DOOR]))
    ev.add(render(base, []))
    assert _occupied(ev.to_m2d(BOUNDS), face)  # the door in two frames of three
    ev.add(render(base, []))
    ev.add(render(base, []))
    assert not _occupied(ev.to_m2d(BOUNDS), face)  # the floor alone in three of five


def test_points_outside_the_band_are_not_obstacles():
    shelf = [Box3D((2.0, 0.0, 1.2), (0.4, 0.4, 0.4))]  # hanging at 1.0-1.4 m
    face = (1.82, 0.0)
    for band, occupied in (((0.05, 1.8), True), ((0.05, 0.3), False)):
        ev = FloorEvidence(FloorMapConfig(band_m=band, unknown_is_occupied=False))
        ev.add(render(Pose2D(0.0, 0.0, 0.0), shelf))
        assert _occupied(ev.to_m2d(BOUNDS), face) is occupied


def test_bounds_need_a_frame():
    with pytest.raises(ValueError, match="no frame"):
        FloorEvidence().bounds()


# ------------------------------------------------------------------ receptacles
def _wall_map(wall_x: float, carcass: tuple[float, float, float, float]) -> M2D:
    """Free floor x 0..5, y 0..4, a wall at x >= ``wall_x``, ``carcass`` (x0, y0, x1, y1) occupied."""
    grid = M2D.empty((0.0, 0.0, 5.0, 4.0))
    occ = np.zeros(grid.shape, bool)
    xy = grid.cell_to_world(np.stack(np.meshgrid(np.arange(grid.shape[0]), np.arange(grid.shape[1]),
                                                 indexing="ij"), -1))
    occ |= xy[..., 0] >= wall_x
    x0, y0, x1, y1 = carcass
    occ |= (xy[..., 0] >= x0) & (xy[..., 0] <= x1) & (xy[..., 1] >= y0) & (xy[..., 1] <= y1)
    return M2D(grid.origin_xy, grid.resolution_m, occ)


def test_a_cabinet_with_open_doors_fits_its_closed_carcass_against_the_wall():
    # kitchen_cabinet 1.0 wide, 0.58 deep, 0.88 high, back against a wall at x = 4: yaw -90
    # (its front faces -x); the perceived box also holds its doors, open 0.5 m out of the front
    grid = _wall_map(4.0, (4.0 - 0.58, 1.5, 4.0, 2.5))
    box = Box3D(((4.0 - 0.58 - 0.5 + 4.0) / 2, 2.0, 0.44), (0.58 + 0.5, 1.1, 0.88))
    m = fit_receptacle(ReceptacleEntry("k/kitchen_cabinet_0", "kitchen", "kitchen_cabinet", box.center, box, True), grid)
    assert math.isclose(m.pose.yaw, -math.pi / 2, abs_tol=1e-9)
    assert m.pose.x == pytest.approx(4.0 - 0.30, abs=0.03) and m.pose.y == pytest.approx(2.0, abs=0.03)
    assert m.size[0] == pytest.approx(1.0, abs=0.06) and m.size[1] == pytest.approx(0.58, abs=0.03)
    cat = RECEPTACLE_CATEGORIES["kitchen_cabinet"]
    want = {s.id for s in build_furniture(cat.kind, m.size, **cat.params).surfaces}
    assert {s.surface_id for s in m.surfaces} == want and any(s.enclosed for s in m.surfaces)


def test_a_shelf_against_the_wall_gets_the_heading_whose_back_faces_the_wall():
    # bookshelf 0.9 wide, 0.35 deep: back against the wall at x = 4 (yaw -90), box exact
    grid = _wall_map(4.0, (3.65, 1.0, 4.0, 1.9))
    box = Box3D((3.825, 1.45, 0.85), (0.35, 0.9, 1.7))
    m = fit_receptacle(ReceptacleEntry("l/bookshelf_0", "living_room", "bookshelf", box.center, box), grid)
    assert math.isclose(m.pose.yaw, -math.pi / 2, abs_tol=1e-9)
    assert (m.pose.x, m.pose.y) == pytest.approx((3.825, 1.45), abs=1e-6)
    assert m.size == pytest.approx((0.9, 0.35, 1.7))
    shelf = m.surface("shelf_1")
    want = next(s for s in build_furniture("open_shelf", (0.9, 0.35, 1.7), n_shelves=4).surfaces if s.id == "shelf_1")
    assert shelf.z == pytest.approx(want.z) and shelf.half_extents == pytest.approx((want.hx, want.hy))


def _nightstand() -> ReceptacleModel:
    fm = build_furniture("drawers", (0.5, 0.42, 0.58), n_drawers=2)
    pose = Pose2D(1.0, 1.0, 0.0)
    joints = {j.name: j for j in fm.joints}
    surfs = tuple(SurfaceRect("b/nightstand_0", s.id, pose.transform(s.cx, s.cy), 0.0, (s.hx, s.hy), s.z,
                              enclosed=s.enclosed) for s in fm.surfaces)
    travel = {s.id: joints[s.joint].upper for s in fm.surfaces if s.link != "body"}
    return ReceptacleModel("b/nightstand_0", "nightstand", pose, (0.5, 0.42, 0.58), surfs, travel)


def test_support_is_the_surface_under_the_box_bottom_an_open_drawer_included():
    ns = _nightstand()
    assert support_of_box(Box3D((1.05, 1.0, 0.58 + 0.05), (0.1, 0.1, 0.1)), [ns]) == ("b/nightstand_0", "top")
    drawer = ns.surface("drawer_0_inside")
    x, y = drawer.center_xy
    inside = Box3D((x, y - 0.25, drawer.z + 0.04), (0.08, 0.08, 0.08))  # seen with the drawer out 0.25 m
    assert support_of_box(inside, [ns]) == ("b/nightstand_0", "drawer_0_inside")
    assert support_of_box(Box3D((3.0, 3.0, 0.05), (0.1, 0.1, 0.1)), [ns]) is None  # on the floor
    assert ns.contains((1.0, 1.0, 0.3)) and not ns.contains((2.0, 1.0, 0.3))


def test_the_agent_episode_from_perception_holds_the_supports_it_saw():
    ev = FloorEvidence()
    ev.add(render(Pose2D(0.0, 0.0, 0.0), [Box3D((2.5, 0.0, 0.23), (0.6, 1.0, 0.46))]))
    table = Box3D((2.5, 0.0, 0.23), (0.6, 1.0, 0.46))  # a coffee table, free-standing
    rec = ReceptacleEntry("l/coffee_table_0", "living_room", "coffee_table", table.center, table)
    mug = ObjectEntry("mug_0", "mug", (2.5, 0.1, 0.51), Box3D((2.5, 0.1, 0.51), (0.1, 0.1, 0.1)))
    lost = ObjectEntry("ball_0", "ball", (1.0, 0.5, 0.05), Box3D((1.0, 0.5, 0.05), (0.1, 0.1, 0.1)))
    agent = agent_episode_from_perception("e", "s", Pose2D(0.0, 0.0, 0.0), [mug, lost], [rec], ev)
    assert isinstance(agent, AgentEpisode) and agent.maps == "perceived"
    assert agent.goal_support["mug_0"] == ("l/coffee_table_0", "top") and agent.goal_receptacle("ball_0") is None
    assert [s.surface_id for s in agent.surfaces()] == ["top"] and agent.room_centres["living_room"] == pytest.approx(
        (agent.model("l/coffee_table_0").pose.x, agent.model("l/coffee_table_0").pose.y))
    with pytest.raises(KeyError, match="no receptacle"):
        agent.model("elsewhere")


def test_the_floor_the_base_drove_over_is_free():
    ev = FloorEvidence()
    ev.add(render(Pose2D(0.0, 0.0, 0.0), [BOX]))
    assert _occupied(ev.to_m2d(BOUNDS), (0.0, 0.0))  # under the camera: never seen
    ev.add_path([(0.0, 0.0, 0.0), (0.0, 0.3, 1.0)])
    grid = ev.to_m2d(BOUNDS)
    assert not _occupied(grid, (0.0, 0.0)) and not _occupied(grid, (0.1, 0.3))
    assert _occupied(grid, (0.0, -0.3))  # beyond its body
