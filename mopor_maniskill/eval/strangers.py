"""Objects the current state shows that the goal-state exploration never perceived.

Their goals are unknown, so they cannot be tidied, but they take up room: the runner keeps them
as obstacles (no buffer is put on them) and, when one stands on the goal of an object the agent
knows, moves it once to a free spot so that goal can be reached. Each is moved at most once, so
none can make the runner loop; the row still fails with ``goal_missed`` (the scorer finds a
stranger away from its goal unless it happened to be there). See docs/design.md, "Episode runner".
"""

from __future__ import annotations

from collections.abc import Iterable

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap_matrix
from mopor_maniskill.core.world_model import ObjectEntry, WorldModel

__all__ = ["Strangers"]


class Strangers:
    """The current-state objects absent from the goal object list, and which were moved."""

    def __init__(self):
        self.seen: dict[str, ObjectEntry] = {}
        """Stranger id -> its latest current-state entry."""
        self.cleared: set[str] = set()
        """Strangers already moved off a goal (each is moved once)."""

    def note(self, entries: Iterable[ObjectEntry], known: set[str]) -> None:
        """Take in current-state entries: those not in ``known`` are strangers (latest entry kept)."""
        for e in entries:
            if e.object_id not in known:
                self.seen[e.object_id] = e

    def forget(self, object_id: str) -> None:
        """Drop a stranger's entry (it was just moved; the next views say where it is)."""
        self.seen.pop(object_id, None)

    def boxes(self) -> list[Box3D]:
        return [e.box for e in self.seen.values()]

    def blocking(self, wm: WorldModel) -> str | None:
        """The first stranger (by id) not moved yet whose box overlaps the goal of an object of
        ``wm`` that is not done, or None."""
        goals = [o.goal.box for o in wm.objects if o.status != "done"]
        if not goals:
            return None
        goal_arr = BoxArray.from_boxes(goals)
        for sid in sorted(self.seen):
            if sid in self.cleared:
                continue
            box = BoxArray.from_boxes([self.seen[sid].box])
            if boxes_overlap_matrix(box, goal_arr, tol_m=0.005, mode="aabb").any():
                return sid
        return None
