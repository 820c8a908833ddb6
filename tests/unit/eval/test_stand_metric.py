"""The oracle's travel model: metres between the stand points the skills use, not object centres."""

from __future__ import annotations

import itertools

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.navgrid import M2D, GeodesicDistance
from mopor_maniskill.core.stand_points import StandPointMetric


def test_stand_metric_is_shorter_than_centre_geodesics_and_straight_along_one_receptacle():
    spec = generate_episode("multi-10-po", 0, 4)
    grid = M2D.from_episode(spec)
    base = GeodesicDistance(grid)
    m = StandPointMetric.from_spec(spec, grid.geodesics, base)
    pts = [o.current.position[:2] for o in spec.objects] + [o.goal.position[:2] for o in spec.objects]
    pairs = list(itertools.combinations(pts, 2))
    # centres snap to the nearest free cell, stands stand off a little: within a few cells of it
    assert all(m(p, q) <= base(p, q) + 0.25 for p, q in pairs)
    assert sum(m(p, q) for p, q in pairs) < 0.85 * sum(base(p, q) for p, q in pairs)
    # two objects on one receptacle: the base only slides along its side (no detour around it)
    by_rec = {}
    for o in spec.objects:
        by_rec.setdefault(o.current.receptacle_id, []).append(o.current.position[:2])
    shared = [ps for ps in by_rec.values() if len(ps) > 1]
    assert shared, "episode should put two objects on one receptacle"
    for ps in shared:
        gap = ((ps[0][0] - ps[1][0]) ** 2 + (ps[0][1] - ps[1][1]) ** 2) ** 0.5
        assert m(ps[0], ps[1]) <= gap + 0.1
    # the agent's start lies on no receptacle: it is its own stand point
    start = (spec.agent_start.x, spec.agent_start.y)
    assert m.stands(start) == [start]


def test_oracle_plans_less_travel_with_stand_points_than_with_centres():
    from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
    from mopor_maniskill.policies.planner.oracle import oracle_solution

    spec = generate_episode("multi-10-po", 0, 4)
    grid = M2D.from_episode(spec)
    base = GeodesicDistance(grid)
    centre = oracle_solution(mdp_from_episode(spec, base, seed=0), 2.0)
    stand = oracle_solution(mdp_from_episode(spec, StandPointMetric.from_spec(spec, grid.geodesics, base), seed=0), 2.0)
    assert stand.ttl_m < centre.ttl_m


def test_oracle_order_is_refined_for_the_stands_the_skills_take_in_turn():
    from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
    from mopor_maniskill.policies.planner.oracle import OraclePlanner

    spec = generate_episode("multi-10-po", 0, 3)
    grid = M2D.from_episode(spec)
    base = GeodesicDistance(grid)
    m = StandPointMetric.from_spec(spec, grid.geodesics, base)
    start = (spec.agent_start.x, spec.agent_start.y)
    plain = OraclePlanner(mdp_from_episode(spec, m, seed=0))
    plain.reset(0)
    refined = OraclePlanner(mdp_from_episode(spec, m, seed=0), route_cost=lambda legs: m.route_m(start, legs))
    refined.reset(0)
    legs = [(c.src, c.dst) for c in (plain.solution.chains[j] for j in plain.solution.order)]
    # per-leg minima of the metric may leave a receptacle from another side than they reached it
    assert m.route_m(start, legs) >= plain.solution.ttl_m - 1e-6
    before, after = refined.route_m
    assert before == m.route_m(start, legs) and after < before  # 67.5 -> 66.2 m
    assert {a.object_id for a in refined.plan} == {a.object_id for a in plain.plan}


def test_the_oracle_plans_with_the_buffers_its_executor_will_use():
    """The executor carries a buffered object to the buffer of its own first collision
    resolution; the plan must cost that spot, not one from a second CEM run."""
    import numpy as np
    import pytest
    from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
    from mopor_maniskill.policies.planner.oracle import oracle_solution

    from mopor_maniskill.core.planning import PlanningStateError

    spec = generate_episode("multi-10-po", 0, 3)
    own = mdp_from_episode(spec, None, seed=0)
    solved = oracle_solution(own, 2.0)
    buffered = [c for c in solved.chains if c.to_buffer]
    assert buffered, "episode should need a buffer"
    oid = own.object_ids[buffered[0].object_index]
    spot = (float(buffered[0].dst[0]) + 0.7, float(buffered[0].dst[1]) - 0.4)
    given = mdp_from_episode(spec, None, seed=0, buffers={oid: spot})
    i = given.object_ids.index(oid)
    assert np.allclose(given.buffer_provider(i, given.goals[i], np.empty((0, 2))), spot)
    assert not np.allclose(own.buffer_provider(i, own.goals[i], np.empty((0, 2))), spot)
    with pytest.raises(PlanningStateError, match="unknown objects.*'nope_0'"):
        mdp_from_episode(spec, None, seed=0, buffers={"nope_0": spot})


def _privileged_agent(spec):
    from types import SimpleNamespace

    from mopor_maniskill.eval.privileged import agent_episode_from_spec

    grid = M2D.from_episode(spec)
    return agent_episode_from_spec(spec, SimpleNamespace(grid=grid), (), ()), grid


def test_agent_stand_metric_reaches_an_object_by_a_wall_from_its_own_room():
    # seed 53, multi-10-po #7: a TV stand against the living-room/kitchen wall holds a swap pair;
    # the nearest floor cell to its back half lies in the kitchen, behind the wall
    spec = generate_episode("multi-10-po", 53, 7)
    agent, grid = _privileged_agent(spec)
    base = GeodesicDistance(grid)
    m = StandPointMetric(agent.models, grid.geodesics, base)
    assert all(mod.articulated == spec.receptacle(mod.receptacle_id).articulated for mod in agent.models)
    for o in spec.objects:
        for pl in (o.current, o.goal):
            room = spec.layout.room_at(*pl.position[:2])
            for s in m.stands(pl.position[:2]):
                assert spec.layout.room_at(*s).id == room.id, (o.id, pl.receptacle_id, s)
    frame, game = spec.object("picture_frame_1"), spec.object("board_game_0")
    assert frame.current.receptacle_id == game.current.receptacle_id == "living_room_0/tv_stand_0"
    p, q = frame.current.position[:2], (4.72, 3.70)  # the stand's back half, 18 cm from the frame
    assert base(p, q) > 3.0  # the centres' geodesic goes round through the kitchen
    assert m(p, q) < 0.5
    pts = [pl.position[:2] for o in spec.objects for pl in (o.current, o.goal)] + [(spec.agent_start.x, spec.agent_start.y)]
    pw = m.pairwise(pts, pts)
    for i, j in itertools.combinations(range(len(pts)), 2):
        assert abs(pw[i, j] - m(pts[i], pts[j])) < 1e-6
