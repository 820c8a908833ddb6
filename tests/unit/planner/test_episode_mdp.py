"""The planning MDP built from an episode: who is done at the start, and where buffers come from."""

from __future__ import annotations

import numpy as np
from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
from mopor_maniskill.policies.planner.oracle import oracle_solution

from mopor_maniskill.benchmark.generator import generate_episode

# this episode has dice_set_0 and tv_remote_0 trading the two shelves of one cabinet
SHELF_SWAP = ("multi-10-fo", 1, 15)
PAIR = ("dice_set_0", "tv_remote_0")


def test_a_shelf_swap_is_still_to_do_and_its_buffers_come_from_the_fallback():
    spec = generate_episode(*SHELF_SWAP)
    members = [spec.object(oid) for oid in PAIR]
    assert all(o.misplaced for o in members)
    assert all(np.hypot(*np.subtract(o.current.position[:2], o.goal.position[:2])) <= 0.10 for o in members)

    asked: dict[str, tuple[float, float]] = {}

    def fallback(i, goal, occupied):  # stands in for the executor's own buffer search
        oid = spec.objects[i].id
        asked[oid] = (float(goal[0]) + 1.0 + i, float(goal[1]))
        return asked[oid]

    mdp = mdp_from_episode(spec, buffers={}, buffer_fallback=fallback)
    done = dict(zip(mdp.object_ids, mdp.start_done))
    assert [done[oid] for oid in PAIR] == [False, False]
    assert done == {o.id: not o.misplaced for o in spec.objects}

    sol = oracle_solution(mdp)
    moved = {mdp.object_ids[sol.chains[j].object_index] for j in sol.order}
    assert set(PAIR) <= moved
    assert set(PAIR) <= set(asked)  # both members priced with the buffer the executor would use
    for c in sol.chains:
        if c.to_buffer:
            assert c.dst == asked[mdp.object_ids[c.object_index]]
