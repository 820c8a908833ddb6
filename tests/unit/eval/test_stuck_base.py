"""A base that no longer moves ends the run: the rule keys on the drive's status code."""

from __future__ import annotations

from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.eval.ledgers import STUCK_STEPS, StallDetector
from mopor_maniskill.eval.records import StepRecord

HERE = (3.822, 7.276, -1.36)


def _short(i: int, reason: str = "stopped 1.11 m short of 'kitchen_0/counter_0'") -> StepRecord:
    return StepRecord(i, "search", "cup_0", "kitchen_0/counter_0", False, reason, 0.0,
                      failures=(SkillStatus.NAV_SHORT,))


def test_steps_that_stop_short_in_place_end_the_run():
    d = StallDetector()
    for i in range(STUCK_STEPS - 1):
        assert not d.note(_short(i), HERE)
    assert d.note(_short(STUCK_STEPS), HERE)
    assert d.stuck and d.stalls == STUCK_STEPS
    assert not d.note(_short(STUCK_STEPS + 1), HERE)  # said once


def test_the_rule_reads_the_code_not_the_wording():
    d = StallDetector()
    for i in range(STUCK_STEPS):
        d.note(_short(i, reason="the drive ended 1.1 m before its goal"), HERE)  # reworded
    assert d.stuck
    d = StallDetector()
    for i in range(2 * STUCK_STEPS):  # "short of" in the text, but another code: not a stall
        d.note(StepRecord(i, "pick-place", "cup_0", "goal", False, "place: fell short of the target", 0.0,
                          failures=(SkillStatus.PLACE_OFF_TARGET,)), HERE)
    assert not d.stuck and d.stalls == 0


def test_a_stall_counts_when_any_failed_skill_of_the_step_stopped_short():
    d = StallDetector()
    rec = StepRecord(0, "search", "cup_0", "r", False, "...", 0.0,
                     failures=(SkillStatus.JOINT_STALLED, SkillStatus.NAV_SHORT))
    for _ in range(STUCK_STEPS):
        d.note(rec, HERE)
    assert d.stuck


def test_a_base_that_still_moves_is_not_stuck():
    d = StallDetector()
    for i in range(2 * STUCK_STEPS):
        d.note(_short(i), (1.0 + 0.5 * i, 2.0, 0.0))
    assert not d.stuck and d.stalls == 1


def test_a_step_that_succeeds_or_fails_otherwise_resets_the_count():
    d = StallDetector()
    occupied = StepRecord(0, "pick-place", "cup_0", "goal", False, "place: target is occupied by mug_0", 0.5,
                          failures=(SkillStatus.TARGET_OCCUPIED,))
    for i in range(STUCK_STEPS - 1):
        d.note(_short(i), HERE)
    d.note(occupied, HERE)
    assert d.stalls == 0
    for i in range(STUCK_STEPS - 1):
        d.note(_short(i), HERE)
    assert not d.stuck
