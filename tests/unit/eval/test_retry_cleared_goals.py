"""An object given up after failed carries is tried again once its goal is cleared (a cereal box
that toppled over a marker hidden on its goal is retried once the marker is carried away)."""

from __future__ import annotations

from mopor_maniskill.eval.ledgers import CarryLedger


def _ledger(failed: dict[str, int]) -> CarryLedger:
    c = CarryLedger(max_failed=3)
    c.failed.update(failed)
    return c


def test_carrying_an_object_off_a_given_up_goal_retries_it_and_only_it():
    goals = {"cereal_box_0": (8.35, 7.55, 0.16), "far_0": (2.0, 2.0, 0.5), "unfound_0": (8.4, 7.5, 0.2)}
    c = _ledger({"cereal_box_0": 3, "far_0": 3})
    # the marker hidden on the cereal box's goal was just carried away from there
    assert c.cleared(set(goals), goals.__getitem__, (8.40, 7.50, 0.09)) == ["cereal_box_0"]
    assert c.failed["cereal_box_0"] == 0 and c.failed["far_0"] == 3  # unfound_0: given up as not found


def test_a_goal_on_another_shelf_above_is_not_cleared():
    c = _ledger({"book_0": 3})
    assert c.cleared({"book_0"}, lambda a: (1.0, 1.0, 1.2), (1.0, 1.0, 0.2)) == []


def test_failed_carries_in_a_row_give_an_object_up_and_a_success_resets_them():
    c = CarryLedger(max_failed=3)
    assert not c.record("cup_0", "goal", ok=False) and not c.record("cup_0", "goal", ok=False)
    assert c.missed_goal == {"cup_0"}
    assert not c.record("cup_0", "buffer", ok=True)  # a buffer move succeeded: the count starts again
    assert c.in_buffer == {"cup_0"} and c.missed_goal == set() and c.failed["cup_0"] == 0
    assert [c.record("cup_0", "goal", ok=False) for _ in range(3)] == [False, False, True]
    assert c.in_buffer == set()
    assert not CarryLedger(max_failed=0).record("cup_0", "goal", ok=False)  # 0: never given up
