"""Failures are codes: an episode's error names each failure by its code, and rows are counted by it;
the metric inputs of a row come from the step records."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from mopor_maniskill.core.status import EpisodeFailure, SkillStatus, failure_codes, tagged
from mopor_maniskill.core.world_model import SkillResult, WorldModelError
from mopor_maniskill.eval.records import EpisodeOutcome, StepRecord
from mopor_maniskill.eval.summary import failure_counts


def test_an_error_carries_each_failure_code_in_order():
    out = EpisodeOutcome()
    out.fail(EpisodeFailure.GAVE_UP, "gave up on ['marker_0']")
    out.fail(EpisodeFailure.GOAL_MISSED, "goal-state exploration missed ['marker_0']")
    assert out.failure is EpisodeFailure.GAVE_UP  # the first is the episode's
    assert out.error == "[gave_up] gave up on ['marker_0']; [goal_missed] goal-state exploration missed ['marker_0']"
    assert failure_codes(out.error) == ["gave_up", "goal_missed"]
    assert tagged(EpisodeFailure.CRASH, "") == "[crash]"


def test_failed_rows_are_counted_by_their_first_code():
    rows = [SimpleNamespace(success=False, error="[step_limit] step limit 50 reached"),
            SimpleNamespace(success=False, error="[gave_up] a; [goal_missed] b"),
            SimpleNamespace(success=False, error="[gave_up] c"),
            SimpleNamespace(success=True, error="[gave_up] given up, but the scorer found it home")]
    assert failure_counts(rows) == "gave_up=2 step_limit=1"
    assert failure_counts([]) == ""


def test_a_skill_failure_must_name_its_code_and_a_success_has_none():
    assert SkillResult("navigate", True).status is SkillStatus.OK
    assert SkillResult("navigate", False, "stopped", status=SkillStatus.NAV_SHORT).status is SkillStatus.NAV_SHORT
    with pytest.raises(WorldModelError):
        SkillResult("navigate", False, "stopped")  # a failure without a code
    with pytest.raises(WorldModelError):
        SkillResult("navigate", True, status=SkillStatus.NAV_SHORT)


def test_metric_inputs_come_from_the_step_records():
    out = EpisodeOutcome(unseen_start=frozenset({"cup_0", "mug_0"}))
    out.steps += [StepRecord(0, "search", "cup_0", "kitchen_0/counter_0", True, "", 4.5, found=("cup_0",)),
                  StepRecord(1, "pick-place", "cup_0", "goal", False, "place: occupied", 3.0,
                             failures=(SkillStatus.TARGET_OCCUPIED,), lost=("cup_0",)),
                  StepRecord(2, "search", "mug_0", "bedroom_0/bed_0", True, "", 2.25, found=("mug_0",))]
    assert (out.n_steps, out.n_search_attempts, out.traversal_m) == (3, 2, 9.75)
    assert out.n_unseen_found == 1  # cup_0 was found, then lost from view by a failed carry
    assert out.steps[1].status is SkillStatus.TARGET_OCCUPIED and out.steps[0].status is SkillStatus.OK
