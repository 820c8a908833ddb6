"""Frontier exploration (Ours-GE): what a view shows of the floor, where the frontiers are, and
when the strategy explores rather than rearranges."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mopor_maniskill.core.navgrid.grid import M2D
from mopor_maniskill.eval.frontier import ExploredArea, FrontierConfig, FrontierSearch
from mopor_maniskill.perception.frames import CameraFrame

RES = 0.05


def _room(w_m: float = 8.0, h_m: float = 4.0) -> M2D:
    """An empty room with walls one cell thick, its corner at the origin."""
    occ = np.zeros((round(h_m / RES), round(w_m / RES)), dtype=bool)
    occ[0], occ[-1], occ[:, 0], occ[:, -1] = True, True, True, True
    return M2D((0.0, 0.0), RES, occ)


def _frame_facing_x(cam_xy, wall_x: float, n: int = 32, f: float = 16.0, box=None) -> CameraFrame:
    """A camera 1.3 m up at ``cam_xy`` looking along +x at a wall at ``wall_x`` over a floor
    (90 degree field of view); ``box`` (x_near, y_lo, y_hi, height) stands in front of it."""
    R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # camera x, y, z in world
    c = np.array([cam_xy[0], cam_xy[1], 1.3])
    E = np.concatenate([R, (-R @ c)[:, None]], axis=1)
    K = np.array([[f, 0.0, n / 2], [0.0, f, n / 2], [0.0, 0.0, 1.0]])
    v, u = np.mgrid[0:n, 0:n].astype(float)
    x, y = (u + 0.5 - n / 2) / f, (v + 0.5 - n / 2) / f
    world_dir = np.stack([np.ones_like(x), -x, -y], axis=-1)  # R^T (x, y, 1)
    s = np.full(x.shape, wall_x - c[0])
    down = world_dir[..., 2] < 0
    s = np.where(down, np.minimum(s, c[2] / np.maximum(-world_dir[..., 2], 1e-9)), s)
    if box is not None:
        bx, ylo, yhi, bh = box
        sb = (bx - c[0]) / world_dir[..., 0]
        hit = world_dir * sb[..., None] + c
        inside = (hit[..., 1] >= ylo) & (hit[..., 1] <= yhi) & (hit[..., 2] <= bh) & (sb < s)
        s = np.where(inside, sb, s)
    return CameraFrame(s, np.zeros((n, n), dtype=np.int64), K, E)  # depth along the axis: s * 1


def test_a_view_shows_the_floor_in_its_field_of_view_out_to_the_wall_and_not_behind_the_camera():
    grid = _room()
    area = ExploredArea(grid, FrontierConfig(range_m=10.0))
    area.add_view(_frame_facing_x((2.0, 2.0), wall_x=7.9))
    seen_at = lambda x, y: bool(area.seen[tuple(grid.world_to_cell((x, y)))])
    assert seen_at(3.0, 2.0) and seen_at(7.5, 2.0) and seen_at(5.0, 3.5)  # ahead, inside the 90 degree cone
    assert not seen_at(1.0, 2.0) and not seen_at(2.5, 3.5)  # behind the camera; outside the cone
    fronts = area.frontiers()
    assert fronts and all(len(f) >= FrontierConfig().min_frontier_cells for f in fronts)
    assert sum(len(f) for f in fronts) < area.seen.sum()  # the border, not the whole seen area


def test_depth_beyond_the_range_or_over_a_tall_box_does_not_count_as_seen():
    grid = _room()
    near = ExploredArea(grid, FrontierConfig(range_m=2.0))
    near.add_view(_frame_facing_x((2.0, 2.0), wall_x=7.9))
    assert near.seen[tuple(grid.world_to_cell((3.8, 2.0)))] and not near.seen[tuple(grid.world_to_cell((4.5, 2.0)))]
    boxed = ExploredArea(grid, FrontierConfig(range_m=10.0))
    boxed.add_view(_frame_facing_x((2.0, 2.0), wall_x=7.9, box=(3.0, 1.5, 2.5, 2.0)))  # a wardrobe, 2 m tall
    assert boxed.seen[tuple(grid.world_to_cell((2.8, 2.0)))]
    assert not boxed.seen[tuple(grid.world_to_cell((5.0, 2.0)))]  # behind it: the wall above it is not floor


def _episode(grid, pose, objects=()):
    rec = SimpleNamespace(receptacle_id="living_room_0/sofa_0", centroid=(6.0, 2.0, 0.4))
    return SimpleNamespace(geodesics=grid.geodesics, ctx=SimpleNamespace(view_listeners=[], last_obs=None),
                           pose=lambda: pose, receptacles=[rec], abandoned=set(),
                           wm=SimpleNamespace(objects=tuple(objects)))


def test_the_strategy_goes_to_the_nearest_frontier():
    grid = _room()
    ep = _episode(grid, (2.0, 2.0, 0.0))
    search = FrontierSearch()
    search.start(ep)
    assert ep.ctx.view_listeners == [search.area]
    assert search.exhausted(ep)  # nothing seen yet: no frontier
    search.area.add_view(_frame_facing_x((2.0, 2.0), wall_x=7.9))
    xy = search.target(ep)
    assert xy is not None and math.dist(xy, (2.0, 2.0)) < 1.5  # the cone's near edge, not its far end
    assert search.candidates(ep, "apple_0") == (("living_room_0/sofa_0", 0.0),)
    assert search.receptacle_positions(ep, {})["living_room_0/sofa_0"] == xy
    step = search.exploration_step(ep, ["apple_0"])
    assert step is not None and step.object_id == "apple_0"
    assert search.exploration_step(ep, []) is None


def test_the_papers_ge_explores_before_rearranging_and_the_interleaved_one_moves_what_it_sees_first():
    grid = _room()
    seen_mug = SimpleNamespace(object_id="mug_0", status="visible")

    def started(config):
        search, ep = FrontierSearch(config), _episode(grid, (2.0, 2.0, 0.0), objects=(seen_mug,))
        search.start(ep)
        search.area.add_view(_frame_facing_x((2.0, 2.0), wall_x=7.9))
        return search, ep

    paper, ep = started(FrontierConfig())
    assert paper.exploration_step(ep, ["apple_0"]) is not None  # the mug waits until the exploration is over
    interleaved, ep = started(FrontierConfig(interleave=True))
    assert interleaved.exploration_step(ep, ["apple_0"]) is None  # the mug in view is moved first
    ep.abandoned.add("mug_0")
    assert interleaved.exploration_step(ep, ["apple_0"]) is not None


def test_every_floor_cell_seen_leaves_no_frontier_and_the_strategy_gives_up():
    grid = _room()
    ep = _episode(grid, (2.0, 2.0, 0.0))
    search = FrontierSearch()
    search.start(ep)
    search.area.seen[:] = True
    assert search.area.frontiers() == [] and search.exhausted(ep)
    assert search.candidates(ep, "apple_0") == ()
    with pytest.raises(ValueError, match="range_m"):
        FrontierConfig(range_m=0.0)


def test_a_frontier_look_counts_one_search_attempt_per_goal_the_exploration_policy_would_issue():
    search = FrontierSearch()  # a goal every 25 steps of 0.25 m or 10 degrees
    assert [search.attempts(d, 0.0) for d in (0.0, 3.0, 6.25, 6.3, 14.0)] == [1, 1, 1, 2, 3]
    assert search.attempts(0.0, 315.0) == 2 and search.attempts(6.25, 315.0) == 3  # the look round's turns
    with pytest.raises(ValueError, match="forward_step_m"):
        FrontierConfig(forward_step_m=0.0)
    with pytest.raises(ValueError, match="goal_every_steps"):
        FrontierConfig(goal_every_steps=0)


def test_eod_counts_a_steps_attempts_and_n_steps_counts_the_step_once():
    from mopor_maniskill.eval.records import EpisodeOutcome, StepRecord

    out = EpisodeOutcome(unseen_start=frozenset({"apple_0", "mug_0"}))
    out.steps = [StepRecord(0, "search", "apple_0", "frontier 1.00,2.00", True, "", 14.0, ("apple_0",), attempts=3),
                 StepRecord(1, "pick-place", "apple_0", "goal", True, "", 5.0),
                 StepRecord(2, "search", "mug_0", "kitchen_0/fridge_0", True, "", 4.0, ("mug_0",))]
    assert out.n_search_attempts == 4 and out.n_steps == 3
