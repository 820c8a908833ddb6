"""Objects the goal state never showed: kept as obstacles, moved off a known goal once."""

from __future__ import annotations

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix
from mopor_maniskill.core.world_model import ObjectEntry, WorldModel
from mopor_maniskill.eval.strangers import Strangers


def _entry(oid, xyz, size=(0.1, 0.1, 0.1)):
    return ObjectEntry(oid, oid.rsplit("_", 1)[0], xyz, Box3D(xyz, size))


def _wm():
    goals = (_entry("mug_0", (1.0, 1.0, 0.8)), _entry("book_0", (3.0, 1.0, 0.8)))
    return WorldModel.from_goal_state((0.0, 0.0, 0.0), goals, ())


def boxes_overlap(a, b):
    """The overlap test :meth:`Strangers.blocking` uses (axis-aligned, 5 mm of play)."""
    return bool(boxes_overlap_matrix(BoxArray.from_boxes([a]), BoxArray.from_boxes([b]), tol_m=0.005,
                                     mode="aabb")[0, 0])


def test_boxes_overlap_needs_overlap_on_every_axis():
    a = Box3D((0.0, 0.0, 0.5), (0.2, 0.2, 0.2))
    assert boxes_overlap(a, Box3D((0.15, 0.0, 0.5), (0.2, 0.2, 0.2)))
    assert not boxes_overlap(a, Box3D((0.25, 0.0, 0.5), (0.2, 0.2, 0.2)))
    assert not boxes_overlap(a, Box3D((0.0, 0.0, 0.75), (0.2, 0.2, 0.2)))  # above it, not on it


def test_only_objects_outside_the_goal_list_are_strangers_and_one_on_a_goal_is_moved_once():
    wm = _wm()
    s = Strangers()
    s.note([_entry("mug_0", (2.0, 2.0, 0.8)), _entry("tea_box_0", (1.02, 1.0, 0.8)),
            _entry("cup_0", (5.0, 5.0, 0.8))], {o.object_id for o in wm.objects})
    assert sorted(s.seen) == ["cup_0", "tea_box_0"]
    assert len(s.boxes()) == 2
    assert s.blocking(wm) == "tea_box_0"  # it stands on mug_0's goal; cup_0 blocks nothing
    s.cleared.add("tea_box_0")
    assert s.blocking(wm) is None  # never twice: the runner cannot loop on it


def test_a_stranger_on_a_done_objects_goal_is_left_alone():
    wm = _wm()
    wm = wm.with_object("mug_0", current=_entry("mug_0", (1.0, 1.0, 0.8)), status="done")
    s = Strangers()
    s.note([_entry("tea_box_0", (1.02, 1.0, 0.8))], {o.object_id for o in wm.objects})
    assert s.blocking(wm) is None
