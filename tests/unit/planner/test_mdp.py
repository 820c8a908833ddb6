"""The planning MDP: swaps through buffers, blocked goals, search and discovery, rewards."""

import numpy as np
import pytest
from mopor_maniskill.policies.planner.mdp import MDPRewards, RearrangementMDP

from mopor_maniskill.core.planning import PickPlace, PlanningStateError, Search


def test_swap_pair_goes_through_a_buffer():
    # a sits on b's goal and b on a's: both get buffers; after a goes to its buffer, b is free
    mdp = RearrangementMDP(positions=[[5, 0], [0, 0]], goals=[[0, 0], [5, 0]], agent_start=(0, 3))
    s = mdp.observation()
    assert all(o.buffer and not o.blocked for o in s.objects)
    _, r, done, info = mdp.step(PickPlace("obj0", "buffer"))
    assert info.valid and not done and r < 0
    s = mdp.observation()
    a, b = s.objects
    assert a.blocked and not a.buffer and not b.buffer and not b.blocked
    _, _, done, info = mdp.step(PickPlace("obj0", "goal"))  # still blocked: penalised, nothing moves
    assert not info.valid and info.travel_m == 0
    mdp.step(PickPlace("obj1", "goal"))
    _, r, done, _ = mdp.step(PickPlace("obj0", "goal"))
    assert done and mdp.success and mdp.n_invalid == 1
    assert r > -20  # includes the completion bonus


def test_blocked_goal_waits_for_blocker_and_rewards():
    rewards = MDPRewards(static_penalty=3.0, completion_bonus=10.0, goal_occupant_bonus=0.5)
    mdp = RearrangementMDP(positions=[[2, 0], [4, 0]], goals=[[6, 0], [2, 0]], agent_start=(0, 0), rewards=rewards)
    s = mdp.observation()
    assert s.object("obj1").blocked and s.object("obj0").occupies_goal_of == ("obj1",)
    _, r, _, info = mdp.step(PickPlace("obj1"))
    assert r == -3.0 and not info.valid
    _, r, _, _ = mdp.step(PickPlace("obj0"))
    assert r == pytest.approx(-(2 + 4) + 0.5)  # path length, plus the goal-occupant priority
    _, r, done, _ = mdp.step(PickPlace("obj1"))
    assert done and r == pytest.approx(-(2 + 2) + 10.0)
    assert mdp.ttl_m == pytest.approx(10.0)


def _search_mdp():
    # receptacles: r0 open at (10, 0), r1 enclosed at (0, 10), r2 open at (-10, 0)
    return RearrangementMDP(
        positions=[[10, 0.2], [0, 10.2]], goals=[[0, -5], [0, -6]], agent_start=(0, 0),
        observability=["po", "fo"], receptacle_ids=["r0", "r1", "r2"],
        receptacle_positions=[[10, 0], [0, 10], [-10, 0]], receptacle_enclosed=[False, True, False],
        current_receptacle=[0, 1], candidates={0: [2, 0], 1: [1]}, view_radius_m=1.0)


def test_search_failure_drops_the_receptacle_and_success_pick_places():
    mdp = _search_mdp()
    s = mdp.observation()
    assert s.object("obj0").unseen and s.object("obj0").source_position == (-10.0, 0.0)
    _, _, _, info = mdp.step(Search("obj0", "r2"))
    assert info.valid and info.found is False and mdp.n_search_attempts == 1
    assert mdp.observation().object("obj0").candidate_receptacles == ("r0",)
    _, _, _, info = mdp.step(Search("obj0", "r0"))
    assert info.found and info.moved == 0 and mdp.observation().object("obj0").done
    _, _, done, info = mdp.step(Search("obj1", "r1"))
    assert done and mdp.success and mdp.n_search_attempts == 3


def test_fo_objects_are_seen_only_when_searched_po_when_passed():
    mdp = _search_mdp()
    mdp.agent = np.array([0.0, 9.5])  # standing next to the enclosed r1 does not reveal obj1
    info = type("I", (), {"discovered": []})()
    mdp._look([mdp.agent], info)
    assert not mdp.known[1]
    mdp._look([np.array([10.0, 0.5])], info)  # next to the open r0: obj0 ('po') is discovered
    assert mdp.known[0] and info.discovered == [0]


def test_bad_input_is_named():
    with pytest.raises(PlanningStateError, match="observability"):
        RearrangementMDP(positions=[[0, 0]], goals=[[1, 1]], agent_start=(0, 0), observability=["hidden"])
    with pytest.raises(PlanningStateError, match="candidate"):
        RearrangementMDP(positions=[[0, 0]], goals=[[1, 1]], agent_start=(0, 0), observability=["po"],
                         receptacle_ids=["r"], receptacle_positions=[[0, 0]], current_receptacle=[0])
    mdp = RearrangementMDP(positions=[[0, 0]], goals=[[1, 1]], agent_start=(0, 0))
    with pytest.raises(PlanningStateError, match="unknown object"):
        mdp.step(PickPlace("nope"))


def test_a_buffer_near_the_partners_goal_neither_loops_nor_deadlocks():
    """A generated episode's buffer can lie, in the plane, on the swap partner's goal (two
    shelves of one cabinet). An object in its buffer occupies nothing and is never sent to the
    buffer again (a free move, paid the occupant bonus, over and over); both reach their goals."""
    pa, pb = (0.0, 0.0), (4.0, 0.0)
    near_b_goal = (0.1, 0.0)  # a's buffer: 0.1 m from b's goal (= a's start)

    mdp = RearrangementMDP(positions=np.array([pa, pb]), goals=np.array([pb, pa]), agent_start=(2.0, 1.0),
                           object_ids=["a", "b"], buffer_provider=lambda i, goal, occ: near_b_goal if i == 0 else (4.0, 0.9))
    s = mdp.reset()
    assert s.object("a").buffer and s.object("b").buffer
    _, _, _, info = mdp.step(PickPlace("a", "buffer"))
    assert info.valid
    s, reward, _, info = mdp.step(PickPlace("a", "buffer"))
    assert not info.valid and reward == -MDPRewards().static_penalty  # no second trip to the buffer
    assert s.object("a").blocked and not s.object("b").blocked and not s.object("b").buffer
    mdp.step(PickPlace("b", "goal"))
    s, _, done, _ = mdp.step(PickPlace("a", "goal"))
    assert done and mdp.success
