"""The oracle's executor: its planned order against the runtime state."""

from __future__ import annotations

from mopor_maniskill.core.planning import ObjectState, PickPlace, PlanningState
from mopor_maniskill.eval.oracle_queue import OracleQueue


class _Plan:
    def __init__(self, plan):
        self.plan = tuple(plan)

    def reset(self, seed=None):
        pass


def _obj(oid, x, buffer=False, done=False, blocked=False):
    return ObjectState(oid, "thing", (x, 0.0), (x, 1.0), buffer=buffer, done=done, blocked=blocked)


def _queue(*plan):
    q = OracleQueue(_Plan(plan))
    q.reset(0)
    return q


def test_an_entry_whose_goal_is_still_taken_waits_for_the_next_that_fits():
    q = _queue(PickPlace("a", "goal"), PickPlace("b", "goal"))
    # the runtime collision check finds a's goal taken (it would go to a buffer): b goes first
    s1 = PlanningState((0.0, 0.0), (_obj("a", 1.0, buffer=True), _obj("b", 2.0)))
    assert q.act(s1) == PickPlace("b", "goal")
    s2 = PlanningState((0.0, 0.0), (_obj("a", 1.0), _obj("b", 2.0, done=True)))
    assert q.act(s2) == PickPlace("a", "goal")


def test_planned_buffer_moves_and_done_objects():
    q = _queue(PickPlace("a", "goal"), PickPlace("b", "buffer"), PickPlace("c", "goal"), PickPlace("b", "goal"))
    s = PlanningState((0.0, 0.0), (_obj("a", 1.0, done=True), _obj("b", 2.0), _obj("c", 3.0)))
    assert q.act(s) == PickPlace("b", "buffer")  # a is done: dropped; b's planned buffer leg
    s = PlanningState((0.0, 0.0), (_obj("a", 1.0, done=True), _obj("b", 2.0), _obj("c", 3.0)))
    assert q.act(s) == PickPlace("c", "goal")
    assert q.act(s) == PickPlace("b", "goal")


def test_a_planned_buffer_move_goes_even_where_the_runtime_calls_the_object_blocked():
    """A swap through a drawer: the world model holds the drawer goal where the open drawer
    showed it, so it sees only b on a's goal (a blocked, b free to go home). The plan knows the
    pair and buffers a first; sending b home first would fail on a's box."""
    q = _queue(PickPlace("a", "buffer"), PickPlace("b", "goal"), PickPlace("a", "goal"))
    s = PlanningState((0.0, 0.0), (_obj("a", 1.0, blocked=True), _obj("b", 2.0)))
    assert q.act(s) == PickPlace("a", "buffer")
    assert q.act(s) == PickPlace("b", "goal")


def test_when_no_entry_fits_the_runtime_decides():
    q = _queue(PickPlace("a", "goal"), PickPlace("b", "goal"))
    s = PlanningState((0.0, 0.0), (_obj("a", 1.0, buffer=True), _obj("b", 2.0, blocked=True)))
    assert q.act(s) == PickPlace("a", "buffer")
    # nothing left in the plan: nearest first
    s = PlanningState((0.0, 0.0), (_obj("a", 1.0, done=True), _obj("b", 2.0)))
    assert q.act(s) == PickPlace("b", "goal")


def test_a_missed_place_is_not_done_until_a_carry_home_succeeds():
    """The place skill said the object settled off the target (a bottle toppled in a fridge):
    a view whose perceived centre falls within the done radius does not make it done."""
    from mopor_maniskill.core.boxes import Box3D
    from mopor_maniskill.core.world_model import ObjectEntry, WorldModel
    from mopor_maniskill.eval.ledgers import not_done_while_missed

    box = Box3D((1.0, 1.0, 1.2), (0.07, 0.07, 0.2))
    goal = ObjectEntry("water_bottle_0", "water_bottle", box.center, box)
    wm = WorldModel.from_goal_state((0.0, 0.0, 0.0), [goal], [])
    near = ObjectEntry("water_bottle_0", "water_bottle", (1.04, 1.03, 1.15), box)
    seen = wm.with_observations([near])
    assert seen.object("water_bottle_0").status == "done"
    assert not_done_while_missed(seen, {"water_bottle_0"}).object("water_bottle_0").status == "visible"
    assert not_done_while_missed(seen, set()).object("water_bottle_0").status == "done"
