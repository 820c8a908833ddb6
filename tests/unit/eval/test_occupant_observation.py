"""A place that fails on an occupied target enters the occupant where the target was when it
failed (``detail["at"]``), not where the target function points after the carry: a drawer
the carry closed again takes a goal inside it away from the occupant (seed 900, multi-10-fo,
episode 1: the towel's place failed three times on a candle that then blocked nothing)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.status import SkillStatus
from mopor_maniskill.core.world_model import SkillResult
from mopor_maniskill.eval.runner import EpisodeRunner

TOWEL_GOAL = Box3D((7.876, 3.707, 0.150), (0.344, 0.240, 0.016), 0.0)  # perceived in the open drawer
CANDLE_GOAL = Box3D((1.279, 8.815, 0.653), (0.074, 0.074, 0.107), 0.0)


def _runner():
    objs = {"towel_0": SimpleNamespace(object_id="towel_0", label="towel", goal=SimpleNamespace(box=TOWEL_GOAL)),
            "candle_0": SimpleNamespace(object_id="candle_0", label="candle", goal=SimpleNamespace(box=CANDLE_GOAL))}
    wm = SimpleNamespace(objects=list(objs.values()), object=objs.__getitem__)
    return SimpleNamespace(wm=wm)


def _occupied(**detail) -> SkillResult:
    return SkillResult("place", False, "target is occupied by candle_0", status=SkillStatus.TARGET_OCCUPIED,
                       detail={"occupant": "candle_0", **detail})


def closed_drawer_target():  # where the target function points once the drawer is shut again
    return np.array([7.876, 4.094, 0.1255])


def test_the_occupant_is_entered_where_the_failed_place_was_aimed():
    at = (7.876, 3.707, 0.1255)
    [e], target = EpisodeRunner._occupant_seen(_runner(), "towel_0", _occupied(at=at), closed_drawer_target)
    assert e.object_id == "candle_0" and e.label == "candle"
    assert target.center == at and target.size == TOWEL_GOAL.size  # the box the towel would have filled
    assert e.centroid[:2] == at[:2]
    assert e.box.size == CANDLE_GOAL.size
    # resting on the surface the towel was to rest on
    assert abs((e.centroid[2] - CANDLE_GOAL.size[2] / 2) - (at[2] - TOWEL_GOAL.size[2] / 2)) < 1e-9


def test_without_the_aim_the_target_function_is_used():
    [e], _target = EpisodeRunner._occupant_seen(_runner(), "towel_0", _occupied(), closed_drawer_target)
    assert e.centroid[:2] == tuple(closed_drawer_target()[:2])


def test_other_failures_are_no_observation():
    res = SkillResult("place", False, "far", status=SkillStatus.OUT_OF_REACH, detail={"occupant": "candle_0"})
    assert EpisodeRunner._occupant_seen(_runner(), "towel_0", res, closed_drawer_target) == ([], None)
