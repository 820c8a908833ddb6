"""A swap buffer stays on the partner's side of every wall (docs/design.md, "Collision resolution and buffers")."""

from dataclasses import replace
from types import SimpleNamespace

from mopor_maniskill.policies.collision import resolve_collisions

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.collision import footprints_from_episode
from mopor_maniskill.core.navgrid import M2D
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid
from mopor_maniskill.eval.privileged import agent_episode_from_spec
from mopor_maniskill.eval.resolution import KnownCollisions


def _buffers(spec, kc, same_side):
    res = resolve_collisions(footprints_from_episode(spec), ReceptacleGrid.from_episode(spec),
                             reachable=kc.reachable, same_side=same_side, seed=0)
    return {o.id: res[o.id].resolved_goal for o in spec.objects if res[o.id].resolved_goal.kind == "buffer"}


def test_a_swap_buffer_is_not_put_behind_the_wall_of_its_partner():
    # seed 53, multi-10-po #7: a swap pair on a TV stand against the kitchen wall; by Euclidean
    # distance alone the nearest free spot for board_game_0 is on the kitchen fridge behind it
    spec = generate_episode("multi-10-po", 53, 7)
    grid = M2D.from_episode(spec)
    agent = agent_episode_from_spec(spec, SimpleNamespace(grid=grid), (), ())
    kc = KnownCollisions(agent, 0, None)
    free = _buffers(spec, kc, None)
    assert spec.layout.room_at(*free["board_game_0"].position[:2]).id == "kitchen_0"
    kept = _buffers(spec, kc, kc.same_side)
    assert set(kept) == set(free)
    for oid, g in kept.items():
        partner_room = spec.layout.room_at(*spec.object(oid).current.position[:2]).id
        assert spec.layout.room_at(*g.position[:2]).id == partner_room, (oid, g.receptacle_id)
    # without wall knowledge nothing is ruled out
    blind = KnownCollisions(replace(agent, walls=None), 0, None)
    assert _buffers(spec, blind, blind.same_side) == free
