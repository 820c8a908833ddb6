"""WorldModel / SkillResult contracts and the PlanningState derived from a world model."""

from __future__ import annotations

import pytest

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.planning import PickPlace, Search
from mopor_maniskill.core.world_model import (
    ObjectEntry,
    ReceptacleEntry,
    SkillResult,
    WorldModel,
    WorldModelError,
    planning_state_from_world_model,
)


def entry(oid, xyz, label="thing"):
    return ObjectEntry(oid, label, xyz, Box3D(xyz, (0.1, 0.1, 0.1)))


RECS = (ReceptacleEntry("r1", "kitchen", "fridge", (5.0, 5.0, 0.8), articulated=True),
        ReceptacleEntry("r2", "kitchen", "counter", (6.0, 5.0, 0.45)))


def model():
    goal = (entry("a", (0, 0, 0.5)), entry("b", (2, 0, 0.5)), entry("c", (4, 0, 0.5)), entry("d", (8, 0, 0.5)))
    return WorldModel.from_goal_state((1.0, 1.0, 0.0), goal, RECS)


def test_observations_statuses_and_unseen_labels():
    wm = model().with_observations([entry("a", (2, 0, 0.5)), entry("b", (0, 0, 0.5)), entry("c", (4.05, 0, 0.5))])
    assert [o.object_id for o in wm.visible] == ["a", "b"]
    assert wm.object("c").status == "done"
    assert [o.object_id for o in wm.unseen] == ["d"] and wm.unseen_labels == ("thing",)
    with pytest.raises(WorldModelError, match="not in the goal state"):
        wm.with_observations([entry("zz", (0, 0, 0))])


def test_planning_state_blocked_swaps_buffers_and_searches():
    wm = model().with_observations([entry("a", (2, 0, 0.5)), entry("b", (0, 0, 0.5)), entry("c", (4.05, 0, 0.5))])
    wm = wm.with_candidates({"d": ("r1", "r2")})
    ps = planning_state_from_world_model(wm)
    a, b, c, d = (ps.object(x) for x in "abcd")
    assert a.blocked and b.blocked and a.occupies_goal_of == ("b",) and b.occupies_goal_of == ("a",)
    assert c.done and d.unseen and d.source_position == (5.0, 5.0)
    assert ps.valid_actions() == [Search("d", "r1")]
    ps2 = planning_state_from_world_model(wm, buffers={"a": (9.0, 9.0)})
    assert ps2.object("a").buffer and ps2.object("a").goal_position == (9.0, 9.0)
    assert not ps2.object("b").blocked  # its blocker goes to a buffer
    assert PickPlace("a", "buffer") in ps2.valid_actions() and PickPlace("b", "goal") in ps2.valid_actions()


def test_searched_receptacles_leave_the_candidates():
    wm = model().with_candidates({"d": ("r1", "r2")}).with_searched(["r1"])
    assert wm.object("d").candidate_receptacles == ("r2",) and wm.receptacle("r1").searched
    assert RECS[0].label == "kitchen|fridge"


def test_contract_errors_name_the_problem():
    with pytest.raises(WorldModelError, match="candidate receptacle 'nope'"):
        model().with_candidates({"a": ("nope",)})
    with pytest.raises(WorldModelError, match="no candidate receptacles"):
        planning_state_from_world_model(model())
    with pytest.raises(WorldModelError, match="reason must be empty"):
        SkillResult("pick", False)
    with pytest.raises(WorldModelError, match="reason must be empty"):
        SkillResult("pick", True, "why")
    with pytest.raises(WorldModelError, match="duplicate"):
        WorldModel((0, 0, 0), (entry("a", (0, 0, 0)), entry("a", (1, 0, 0))), ())
