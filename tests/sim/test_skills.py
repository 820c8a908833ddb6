"""Scripted skills in MoPOR-Rearrange-v1: navigation, open/close, pick, place, discovery."""

from __future__ import annotations

import math

import gymnasium as gym
import mopor_maniskill.tasks  # noqa: F401  (registers the env)
import numpy as np
import pytest
import torch

from mopor_maniskill.core.agent_model import AGENT_RADIUS_M
from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.walls import wall_segments
from mopor_maniskill.skills import motion
from mopor_maniskill.skills.carry import find_buffer
from mopor_maniskill.skills.primitives import (
    SkillContext,
    look,
    navigate,
    open_receptacle,
    pick,
    place,
)
from mopor_maniskill.skills.scene import open_stand_distance, support_of

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def env():
    torch.set_num_threads(1)
    spec = default_episode(0)
    e = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                 control_mode="pd_base_pos", camera_width=128, camera_height=128)
    e.reset()
    yield e
    e.close()


def _wall_distance(layout, xy) -> float:
    best = math.inf
    for s in wall_segments(layout):
        along, across = (xy[0], xy[1]) if s.axis == "x" else (xy[1], xy[0])
        d_along = max(0.0, s.lo - along, along - s.hi)
        best = min(best, math.hypot(d_along, max(0.0, abs(across - s.coord) - layout.wall_thickness / 2)))
    return best


def test_navigation_follows_the_path_through_doorways_and_measures_metres(env):
    env.reset()
    ctx = SkillContext(env, record_trajectory=True)
    spec = ctx.spec
    start = motion.base_pose(env)
    far = max(spec.layout.rooms, key=lambda r: math.hypot(r.center[0] - start[0], r.center[1] - start[1]))
    goal = ctx.geodesics.approach(far.center).xy
    res = navigate(ctx, goal)
    assert res.success, res.reason
    end = motion.base_pose(env)
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 0.1
    assert spec.layout.room_at(*end[:2]).id == far.id != spec.layout.room_at(*start[:2]).id
    # the base really moved and never came closer to a wall than its radius allows
    traj = np.array(ctx.trajectory)
    assert len(traj) == res.sim_steps
    assert min(_wall_distance(spec.layout, p[:2]) for p in traj) >= AGENT_RADIUS_M - 0.03
    steps = np.linalg.norm(np.diff(np.vstack([start[:2], traj[:, :2]]), axis=0), axis=1)
    assert res.traversal_m == pytest.approx(steps.sum(), rel=1e-6)
    assert res.traversal_m == pytest.approx(res.detail["path_length_m"], rel=0.05)


def test_unreachable_and_unknown_targets_fail_with_a_reason(env):
    ctx = SkillContext(env)
    _x0, _y0, x1, y1 = ctx.spec.layout.bounds
    res = navigate(ctx, (x1 + 5.0, y1 + 5.0))
    assert not res.success and "no path" in res.reason and res.sim_steps == 0
    assert "unknown navigation target" in navigate(ctx, "no_such_thing").reason


def test_pick_in_closed_fridge_fails_until_opened_then_place_settles(env):
    env.reset()
    ctx = SkillContext(env)
    spec = ctx.spec
    fridge = next(r for r in spec.receptacles if r.category == "fridge")
    inside = next(o for o in spec.objects if o.current.receptacle_id == fridge.id)
    assert navigate(ctx, fridge.id, distance_m=open_stand_distance(fridge)).success
    res = pick(ctx, inside.id)
    assert not res.success and "inside closed" in res.reason
    assert env.unwrapped.held_object is None
    opened = open_receptacle(ctx, fridge.id)
    assert opened.success, opened.reason
    # seen-empty: the open fridge holds the sought orange, not a book elsewhere
    other = next(o for o in spec.objects if o.current.receptacle_id != fridge.id)
    assert fridge.id not in look(ctx, sought=[inside.id]).seen_empty_receptacles
    assert fridge.id in look(ctx, sought=[other.id]).seen_empty_receptacles
    assert navigate(ctx, inside.id).success
    got = pick(ctx, inside.id)
    assert got.success, got.reason
    assert env.unwrapped.held_object == inside.id
    rid, sid, xyz = find_buffer(ctx, inside.id, (fridge.pose.x, fridge.pose.y))
    assert not spec.receptacle(rid).surface(sid).enclosed
    target = np.array(xyz)
    from mopor_maniskill.skills.carry import navigate_to_place
    assert navigate_to_place(ctx, (rid, sid), target).success
    put = place(ctx, inside.id, target)
    assert put.success, put.reason
    assert env.unwrapped.held_object is None
    motion.hold(env, 20)
    assert np.linalg.norm(env.unwrapped.object_positions()[inside.id] - target) <= 0.05
    assert support_of(env, inside.id) == (rid, sid)


def _reset_with_farthest_room(env):
    """A reset env's skill context, the base's start pose and the room farthest from it."""
    env.reset()
    ctx = SkillContext(env)
    start = motion.base_pose(env)
    far = max(ctx.spec.layout.rooms, key=lambda r: math.hypot(r.center[0] - start[0], r.center[1] - start[1]))
    return ctx, start, far


def test_an_object_left_on_the_route_is_discovered(env):
    ctx, start, far = _reset_with_farthest_room(env)
    u = env.unwrapped
    spec = ctx.spec
    path = ctx.geodesics.path((float(start[0]), float(start[1])), ctx.geodesics.approach(far.center).xy)
    # drop an object on the floor beside the middle of the route, out of the start view
    wps = path.waypoints
    seg = np.linalg.norm(np.diff(wps, axis=0), axis=1)
    k = int(np.searchsorted(np.cumsum(seg), seg.sum() / 2))
    mid = (wps[k] + wps[k + 1]) / 2
    obj = min(spec.objects, key=lambda o: o.size[2])
    d = (wps[k + 1] - wps[k]) / max(np.linalg.norm(wps[k + 1] - wps[k]), 1e-9)
    spot = None
    for side in (0.45, -0.45, 0.35, -0.35):
        p = mid + side * np.array([-d[1], d[0]])
        if ctx.grid.is_free(p):
            spot = p
            break
    assert spot is not None
    u.attach(obj.id)
    u.detach((float(spot[0]), float(spot[1]), obj.size[2] / 2 + 0.01), 0.0)
    motion.hold(env, 10)
    assert obj.id not in look(ctx).seen_objects
    res = navigate(ctx, path.waypoints[-1], sought=[obj.id])
    assert res.success, res.reason
    assert obj.id in res.seen_objects
    assert set(res.seen_empty_receptacles) <= set(res.seen_receptacles)


def test_a_place_onto_a_spot_another_object_occupies_fails_and_releases_nothing(env):
    # releasing into an object would let the physics shove it aside: a swap without a buffer
    env.reset()
    ctx = SkillContext(env)
    u = env.unwrapped
    spec = ctx.spec
    free = [o for o in spec.objects
            if support_of(env, o.id) is not None and not spec.receptacle(o.current.receptacle_id)
            .surface(o.current.surface_id).enclosed]
    carried, occupant = free[0], free[1]
    assert navigate(ctx, carried.id).success
    assert pick(ctx, carried.id).success
    spot = u.object_positions()[occupant.id].copy()
    from mopor_maniskill.skills.carry import navigate_to_place
    assert navigate_to_place(ctx, (occupant.current.receptacle_id, occupant.current.surface_id), spot).success
    res = place(ctx, carried.id, spot)
    assert not res.success and res.reason == f"target is occupied by {occupant.id}"
    assert u.held_object == carried.id
    motion.hold(env, 10)
    assert np.linalg.norm(u.object_positions()[occupant.id] - spot) < 0.01


def test_an_object_on_the_floor_is_driven_up_to_not_onto_and_picked(env):
    # the base used to drive to the object's own centre, shove it along and stop short, every try
    ctx, _start, room = _reset_with_farthest_room(env)
    u = env.unwrapped
    spec = ctx.spec
    spot = ctx.geodesics.approach(room.center).xy
    obj = min(spec.objects, key=lambda o: o.size[2])
    u.attach(obj.id)
    u.detach((float(spot[0]), float(spot[1]), obj.size[2] / 2 + 0.01), 0.0)
    motion.hold(env, 10)
    assert support_of(env, obj.id) is None
    before = u.object_positions()[obj.id].copy()
    res = navigate(ctx, obj.id)
    assert res.success, res.reason
    base = motion.base_pose(env)
    assert np.linalg.norm(u.object_positions()[obj.id] - before) < 0.01  # not pushed
    assert 0.3 <= math.hypot(base[0] - before[0], base[1] - before[1])
    got = pick(ctx, obj.id)
    assert got.success, got.reason


def test_a_cube_in_a_low_drawer_is_seen_from_past_the_open_drawer_front():
    # seed 37 multi-20-po ep 1: from the near stand a TV stand's bottom drawer holds its contents
    # at the bottom edge of the view, and the goal-state exploration missed a 5.7 cm cube there
    import dataclasses

    from mopor_maniskill.benchmark.generator import generate_episode
    from mopor_maniskill.core.episode import Placement
    from mopor_maniskill.perception import PerceptionConfig
    from mopor_maniskill.skills.explore import look_into
    from mopor_maniskill.skills.primitives import Perceiver

    # mopor-gen/6 draws that episode in the same apartment without the cube: it is put back
    # where mopor-gen/5 had it (the drawer was empty), in place of the episode's first object
    spec = generate_episode("multi-20-po", 37, 1)
    first = spec.objects[0]
    side = 0.057
    x, y, z = first.current.position
    cube = dataclasses.replace(
        first, id="rubiks_cube_0", category="rubiks_cube", size=(side, side, side),
        goal=Placement("living_room_0/tv_stand_0", "drawer_0_inside", (5.6771, 8.8984, 0.1225), 0.0),
        current=dataclasses.replace(first.current, position=(x, y, z - first.size[2] / 2 + side / 2)))
    spec = dataclasses.replace(spec, objects=(cube,) + spec.objects[1:])
    e = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                 control_mode="pd_base_pos", camera_width=128, camera_height=128)
    try:
        e.reset(options={"phase": "goal"})
        ctx = SkillContext(e, perceivers=[Perceiver(PerceptionConfig(mode="gt"), spec)])
        rid = "living_room_0/tv_stand_0"
        rec = spec.receptacle(rid)
        assert navigate(ctx, rid, distance_m=open_stand_distance(rec)).success
        assert open_receptacle(ctx, rid, joint=("drawer_0_joint",)).success
        looks = look_into(ctx, rec, ("drawer_0_joint",))
        assert len(looks) == 2 and all(r.success for r in looks)
        assert "rubiks_cube_0" in looks[-1].seen_objects
    finally:
        e.close()


def test_a_place_into_a_fridge_does_not_drive_into_its_open_door():
    # seed 37 multi-10-fo ep 5: the fridge is opened from its hinge side; the place stand level
    # with the goal lay past the open door, the drive there pushed the door shut, and six carries
    # of a banana and a plum ended "target is inside closed ..."
    from mopor_maniskill.benchmark.generator import generate_episode
    from mopor_maniskill.skills.carry import navigate_to_place
    from mopor_maniskill.skills.scene import is_enclosure_open

    spec = generate_episode("multi-10-fo", 37, 5)
    e = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                 control_mode="pd_base_pos", camera_width=128, camera_height=128)
    try:
        e.reset()
        ctx = SkillContext(e)
        u = e.unwrapped
        banana = spec.object("banana_0")
        rid, sid = banana.goal.receptacle_id, banana.goal.surface_id
        rec = spec.receptacle(rid)
        assert rec.category == "fridge"
        assert navigate(ctx, "banana_0").success and pick(ctx, "banana_0").success
        assert navigate(ctx, rid, distance_m=open_stand_distance(rec, holding=True)).success
        assert open_receptacle(ctx, rid).success
        goal = np.asarray(u.goal_positions_now()["banana_0"], dtype=float)
        assert navigate_to_place(ctx, (rid, sid), goal).success
        assert is_enclosure_open(e, rid, sid), u.receptacle_qpos(rid)
        put = place(ctx, "banana_0", goal, banana.goal.yaw)
        assert put.success, put.reason
    finally:
        e.close()
