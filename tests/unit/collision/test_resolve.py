import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mopor_maniskill.policies.collision import CEMConfig, resolve_collisions
from mopor_maniskill.policies.collision.buffer import BufferQuery, BufferSpace
from mopor_maniskill.policies.collision.scenes import random_scene

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix
from mopor_maniskill.core.collision import ObjectFootprint, footprints_from_episode
from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid, SurfaceRect

Z = 0.75
TABLE = SurfaceRect("table", "top", (0.0, 0.0), 0.0, (0.6, 0.4), Z)


def cube(x, y, s=0.1):
    return Box3D((x, y, Z + s / 2), (s, s, s))


def obj(name, cur, goal, s=0.1):
    return ObjectFootprint(name, cube(*cur, s), cube(*goal, s), "table", "table", "top", "top")


def table_grid(*surfaces):
    return ReceptacleGrid.from_surfaces(list(surfaces) or [TABLE])


def execute(objects, grid, *, reachable=None, pick=lambda movable, step: movable[0], ref=None):
    """Follow resolve_collisions one move at a time; return the number of moves."""
    state = list(objects)
    for step in range(6 * len(state) + 1):
        res = resolve_collisions(state, grid, reachable=reachable, seed=step)
        assert res.feasible, res.infeasible
        if ref is not None:
            assert ref.buffer_violations(res, state, grid, reachable) == []
        if not any(r.misplaced for r in res):
            return step
        movable = res.movable_now()
        assert movable, (
            f"deadlock at step {step}: {[(r.object_id, r.case, r.resolved_goal.kind) for r in res]}"
        )
        mover = pick(movable, step)
        k = next(i for i, o in enumerate(state) if o.object_id == mover)
        g = res[mover].resolved_goal
        o = state[k]
        new = o.current.moved_to(g.position, g.yaw) if g.kind == "buffer" else o.goal
        others = BoxArray.from_boxes([x.current for i, x in enumerate(state) if i != k])
        assert not boxes_overlap_matrix(BoxArray.from_boxes([new]), others).any(), (
            f"{mover} put into another object"
        )
        state[k] = ObjectFootprint(
            o.object_id,
            new,
            o.goal,
            g.receptacle_id,
            o.goal_receptacle_id,
            g.surface_id,
            o.goal_surface_id,
        )
    raise AssertionError("did not finish")


def test_swap_gets_two_valid_buffers_near_the_partner_goal(ref):
    objs = [
        obj("a", (-0.3, 0.0), (0.3, 0.0)),
        obj("b", (0.3, 0.0), (-0.3, 0.0)),
        obj("c", (0.0, 0.3), (0.0, 0.3)),
    ]
    grid = table_grid()
    res = resolve_collisions(objs, grid)
    assert res.swaps == (("a", "b"),) and res.feasible
    assert res["a"].case == res["b"].case == "swap" and res["c"].case == "none"
    assert res["a"].is_buffer and res["b"].is_buffer and res["a"].buffer_for == "b"
    assert ref.buffer_violations(res, objs, grid) == []
    # F = exp(-distance) between resting points; CEM within 5% of the exact optimum here
    a = res["a"]
    d = math.dist(a.resolved_goal.position[:2], (-0.3, 0.0))
    assert a.buffer_objective == pytest.approx(
        math.exp(-math.hypot(d, a.resolved_goal.position[2] - 0.05 - Z))
    )
    space = BufferSpace(grid.with_occupancy([o.current for o in objs]))
    obstacles = BoxArray.from_boxes([objs[1].current, objs[2].current] + [o.goal for o in objs])
    best = space.exhaustive(BufferQuery(objs[0].current, (-0.3, 0.0, Z), obstacles))
    assert a.buffer_objective >= 0.95 * best.objective
    assert res.precedence == () and set(res.movable_now()) == {"a", "b"}
    assert execute(objs, grid, ref=ref) == 3


def test_blocked_goal_is_held_until_the_blocker_leaves(ref):
    objs = [obj("blocker", (0.3, 0.0), (-0.4, 0.2)), obj("held", (-0.3, -0.2), (0.3, 0.0))]
    res = resolve_collisions(objs, table_grid())
    held = res["held"]
    assert held.case == "blocked" and held.blocked_by == ("blocker",) and held.is_static
    assert held.resolved_goal.position == objs[1].current.center  # P^B = where it is now
    assert res["blocker"].case == "none" and res["blocker"].blocks == ("held",)
    assert res["blocker"].resolved_goal.kind == "goal"
    assert res.precedence == (("blocker", "held"),) and res.movable_now() == ("blocker",)
    assert execute(objs, table_grid(), ref=ref) == 2


def test_chain_is_ordered_blocker_first(ref):
    # a blocks b's goal, b blocks c's goal, a's goal is free
    objs = [
        obj("c", (-0.45, 0.3), (0.0, 0.0)),
        obj("b", (0.0, 0.0), (0.3, 0.0)),
        obj("a", (0.3, 0.0), (0.45, -0.3)),
    ]
    res = resolve_collisions(objs, table_grid())
    assert [res[i].case for i in "abc"] == ["none", "blocked", "blocked"]
    assert set(res.precedence) == {("a", "b"), ("b", "c")}
    assert res.move_order() == ("a", "b", "c") and res.movable_now() == ("a",)
    assert execute(objs, table_grid(), ref=ref) == 3


@pytest.mark.parametrize("length", [3, 4, 5])
def test_cycles_longer_than_two_are_broken_with_one_buffer(ref, length):
    xs = [-0.45 + 0.9 * k / (length - 1) for k in range(length)]
    # object k sits at slot k and belongs at slot k+1 (the last one at slot 0)
    objs = [obj(f"o{k}", (xs[k], 0.0), (xs[(k + 1) % length], 0.0)) for k in range(length)]
    res = resolve_collisions(objs, table_grid())
    assert (
        res.feasible and len(res.cycles) == 1 and set(res.cycles[0]) == {o.object_id for o in objs}
    )
    assert all(r.case == "cycle" for r in res)
    assert sum(r.is_buffer for r in res) == 1
    assert ref.buffer_violations(res, objs, table_grid()) == []
    order = res.move_order()
    assert res[order[0]].is_buffer and len(order) == length
    assert execute(objs, table_grid(), ref=ref) == length + 1


def test_reachability_callback_is_respected(ref):
    objs = [obj("a", (-0.3, 0.0), (0.3, 0.0)), obj("b", (0.3, 0.0), (-0.3, 0.0))]

    def reachable(points):
        return points[:, 1] > 0.2  # only the back strip of the table can be reached

    res = resolve_collisions(objs, table_grid(), reachable=reachable)
    assert res.feasible
    for r in res:
        assert r.is_buffer and r.resolved_goal.position[1] > 0.2
    assert ref.buffer_violations(res, objs, table_grid(), reachable) == []


def test_no_room_anywhere_gives_a_reason_and_holds_the_objects():
    tight = SurfaceRect(
        "shelf", "s0", (0.0, 0.0), 0.0, (0.15, 0.075), Z
    )  # room for exactly two cubes
    objs = [
        obj("a", (-0.075, 0.0), (0.075, 0.0), 0.15),
        obj("b", (0.075, 0.0), (-0.075, 0.0), 0.15),
    ]
    objs = [ObjectFootprint(o.object_id, o.current, o.goal, "shelf", "shelf") for o in objs]
    res = resolve_collisions(objs, ReceptacleGrid.from_surfaces([tight]))
    assert not res.feasible
    (inf,) = res.infeasible
    assert inf.reason == "no_buffer" and set(inf.object_ids) == {"a", "b"}
    assert "room for" in inf.message or "overlaps" in inf.message
    assert all(r.case == "swap" and r.is_static for r in res) and res.movable_now() == ()
    res.move_order()  # precedence stays a DAG even when unresolved


def test_floor_area_is_the_fallback_when_receptacles_are_full(ref):
    tight = SurfaceRect("shelf", "s0", (0.0, 0.0), 0.0, (0.15, 0.075), Z)
    objs = [
        obj("a", (-0.075, 0.0), (0.075, 0.0), 0.15),
        obj("b", (0.075, 0.0), (-0.075, 0.0), 0.15),
    ]
    floor = ReceptacleGrid.floor_areas([(1.0, -0.5, 2.0, 0.5)])
    res = resolve_collisions(objs, ReceptacleGrid.from_surfaces([tight]), floor=floor)
    assert res.feasible
    for r in res:
        assert (
            r.is_buffer and r.buffer_source == "floor" and r.resolved_goal.receptacle_id == "floor"
        )
        assert r.resolved_goal.position[2] == pytest.approx(0.075)  # resting on the floor
        assert 1.0 <= r.resolved_goal.position[0] <= 2.0
    assert ref.buffer_violations(res, objs, floor) == []


def test_cem_miss_falls_back_to_exhaustive_search(ref):
    # the only free spot is far from the target and outside CEM's search radius
    far = SurfaceRect("side", "top", (5.0, 0.0), 0.0, (0.2, 0.2), Z)
    tight = SurfaceRect("shelf", "s0", (0.0, 0.0), 0.0, (0.15, 0.075), Z)
    objs = [
        obj("a", (-0.075, 0.0), (0.075, 0.0), 0.15),
        obj("b", (0.075, 0.0), (-0.075, 0.0), 0.15),
    ]
    grid = ReceptacleGrid.from_surfaces([tight, far])
    res = resolve_collisions(objs, grid)
    assert res.feasible
    sources = {r.buffer_source for r in res if r.is_buffer}
    assert sources == {"exhaustive"} and all(
        r.resolved_goal.receptacle_id == "side" for r in res if r.is_buffer
    )
    assert ref.buffer_violations(res, objs, grid) == []
    no_fallback = resolve_collisions(objs, grid, config=CEMConfig(exhaustive_fallback=False))
    assert not no_fallback.feasible and no_fallback.infeasible[0].reason == "no_buffer"


def test_goal_under_an_object_already_at_its_goal_is_reported():
    objs = [obj("tidy", (0.0, 0.0), (0.0, 0.0)), obj("stuck", (0.4, 0.2), (0.05, 0.0))]
    res = resolve_collisions(objs, table_grid())
    reasons = {i.reason for i in res.infeasible}
    assert reasons == {"goals_overlap", "goal_blocked_by_static"}
    assert res["stuck"].is_static and res["stuck"].blocked_by == ("tidy",)
    assert res["tidy"].case == "none" and not res["tidy"].misplaced


def test_same_seed_same_buffers():
    scene = random_scene(
        7, n_objects=16, n_swaps=3, n_blocked=2, n_receptacles=6, floor_m=(7.0, 6.0)
    )
    a = resolve_collisions(scene.objects, scene.grid, seed=3)
    b = resolve_collisions(scene.objects, scene.grid, seed=3)
    assert a.resolved_goals() == b.resolved_goals()


def test_buffers_do_not_depend_on_how_loaded_the_machine_is(monkeypatch):
    """A buffer search on a starved core (here: a clock that jumps a second per reading) finds
    the buffers an idle one finds; only an explicit ``time_budget_s`` may cut it short."""
    import mopor_maniskill.policies.collision.buffer as buffer_mod

    scene = random_scene(7, n_objects=16, n_swaps=3, n_blocked=2, n_receptacles=6, floor_m=(7.0, 6.0))
    idle = resolve_collisions(scene.objects, scene.grid, seed=3).resolved_goals()
    clock = iter(range(10**9))
    monkeypatch.setattr(buffer_mod.time, "perf_counter", lambda: float(next(clock)))
    assert resolve_collisions(scene.objects, scene.grid, seed=3).resolved_goals() == idle
    capped = resolve_collisions(scene.objects, scene.grid, seed=3, config=CEMConfig(time_budget_s=0.5))
    assert capped.resolved_goals() != idle  # the cap stops every search after one iteration


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="n_elite"):
        CEMConfig(n_samples=8, n_elite=9)
    with pytest.raises(ValueError, match="time_budget_s"):
        CEMConfig(time_budget_s=0.0)
    with pytest.raises(ValueError, match="footprint_mode"):
        CEMConfig(footprint_mode="circle")


@settings(max_examples=12, deadline=None)
@given(
    st.integers(0, 10_000),
    st.integers(0, 2),
    st.integers(0, 2),
    st.integers(0, 2),
    st.integers(0, 1_000),
)
def test_random_scenes_are_solved_by_following_the_resolution(
    ref, seed, n_swaps, n_cycles, n_blocked, pick_seed
):
    scene = random_scene(
        seed,
        n_objects=14,
        n_swaps=n_swaps,
        n_cycles=n_cycles,
        n_blocked=n_blocked,
        n_receptacles=6,
        floor_m=(7.0, 6.0),
    )
    res = resolve_collisions(scene.objects, scene.grid, seed=seed)
    assert ref.buffer_violations(res, scene.objects, scene.grid) == []
    assert {frozenset(p) for p in res.swaps} >= {frozenset(p) for p in scene.swap_pairs}
    for cyc in scene.cycles:
        assert any(set(cyc) <= set(c) for c in res.cycles)
        assert sum(res[i].is_buffer for i in cyc) >= 1
    for b in scene.blocked:
        assert res[b].blocked_by and res[b].is_static
    rng = np.random.default_rng(pick_seed)
    execute(
        scene.objects,
        scene.grid,
        pick=lambda movable, step: movable[int(rng.integers(len(movable)))],
        ref=ref,
    )


def test_keep_clear_boxes_are_avoided(ref):
    objs = [obj("a", (-0.3, 0.0), (0.3, 0.0)), obj("b", (0.3, 0.0), (-0.3, 0.0))]
    free = resolve_collisions(objs, table_grid())
    spot = free["a"].resolved_goal.position
    unseen_goal = Box3D(spot, (0.12, 0.12, 0.1))
    res = resolve_collisions(objs, table_grid(), keep_clear=[unseen_goal])
    moved = objs[0].current.moved_to(res["a"].resolved_goal.position)
    assert ref.footprint_overlap_area(moved, unseen_goal) < 1e-6
    assert res["a"].resolved_goal.position != spot
    assert res["a"].buffer_objective <= free["a"].buffer_objective


def test_paper_aabb_footprints_give_valid_buffers_too(ref):
    rotated = [
        ObjectFootprint(
            o.object_id,
            o.current.moved_to(o.current.center, 0.6),
            o.goal.moved_to(o.goal.center, 0.6),
            "table",
            "table",
        )
        for o in (obj("a", (-0.3, 0.0), (0.3, 0.0)), obj("b", (0.3, 0.0), (-0.3, 0.0)))
    ]
    exact = resolve_collisions(rotated, table_grid())
    paper = resolve_collisions(rotated, table_grid(), config=CEMConfig(footprint_mode="aabb"))
    assert paper.swaps == exact.swaps == (("a", "b"),)
    assert ref.buffer_violations(paper, rotated, table_grid()) == []
    # enclosing rectangles are larger, so the paper's buffers sit no closer than the exact ones
    for i in "ab":
        assert paper[i].buffer_objective <= exact[i].buffer_objective + 0.02


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_default_episode_cases_agree_with_its_tags(seed):
    spec = default_episode(seed=seed, n_objects=20, n_misplaced=14)
    res = resolve_collisions(
        footprints_from_episode(spec),
        ReceptacleGrid.from_episode(spec),
        config=CEMConfig(footprint_mode="aabb"),
    )
    assert res.feasible
    assert len(res.swaps) == spec.tags.n_swap_pairs
    assert sum(r.case == "blocked" for r in res) == spec.tags.n_blocked
