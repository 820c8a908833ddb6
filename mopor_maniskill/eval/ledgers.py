"""The runner's bookkeeping, one small class per concern (docs/design.md, Evaluation).

- :class:`SearchLedger`: which receptacles were searched for which object, and which of those
  searches count as tries (a drive that stopped short of every stand is not yet one).
- :class:`CarryLedger`: failed carries in a row, objects resting in a buffer, objects whose last
  carry home failed, and which given-up objects get another chance.
- :class:`StallDetector`: a base that no longer moves ends the run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

from mopor_maniskill.core.status import SkillStatus

from .records import StepRecord

__all__ = ["CLEARED_GOAL_M", "STUCK_M", "STUCK_STEPS", "CarryLedger", "SearchLedger", "StallDetector", "not_done_while_missed"]

STUCK_STEPS = 4
"""A run ends once this many high-level steps in a row failed with a drive that stopped short
while the base stayed within ``STUCK_M`` of where it was: a base caught on furniture does not
come free, and every later drive stops short too."""

STUCK_M = 0.02

CLEARED_GOAL_M = 0.3
"""An object given up after failed carries is tried again once another object is carried away
from within this distance of its goal (what blocked it may have been that object)."""


class SearchLedger:
    """Searches per object and receptacles seen empty.

    A receptacle searched for an object is a *try* of it for that object, and a tried receptacle
    is never offered for that object again. A search whose drive stopped short of every stand
    did not look at the receptacle: the first such search is not a try (one more is allowed).
    A receptacle looked into without finding any sought object is *searched* for everyone until
    every receptacle has been searched; then a second pass offers all but the tries.
    """

    def __init__(self):
        self.tried: dict[str, set[str]] = {}
        self.unreached: set[tuple[str, str]] = set()
        self.searched: set[str] = set()

    def count_try(self, oid: str, rid: str, reached: bool) -> None:
        if not reached and (oid, rid) not in self.unreached:
            self.unreached.add((oid, rid))
            return
        self.tried.setdefault(oid, set()).add(rid)

    def mark_empty(self, rid: str) -> None:
        self.searched.add(rid)

    def tries(self, oid: str) -> int:
        return len(self.tried.get(oid, ()))

    def left_for(self, oid: str, receptacle_ids: Sequence[str]) -> list[str]:
        """Receptacles still worth searching for ``oid``, in the order given."""
        tried = self.tried.get(oid, set())
        left = [r for r in receptacle_ids if r not in self.searched and r not in tried]
        if not left:  # every receptacle tried once: a second pass over all but the explicit tries
            self.searched.clear()
            left = [r for r in receptacle_ids if r not in tried]
        return left


class CarryLedger:
    """What the carries of one episode left behind.

    ``failed``: failed carries of each object in a row; ``in_buffer``: objects put in a buffer and
    not moved since (their goal is offered next); ``missed_goal``: objects whose last carry home
    failed (not done, whatever a view says, until a carry succeeds: the place skill measured the
    object settled off the target, while its perceived centre can still fall within the done
    radius of the perceived goal).
    """

    def __init__(self, max_failed: int):
        self.max_failed = int(max_failed)
        self.failed: dict[str, int] = {}
        self.in_buffer: set[str] = set()
        self.missed_goal: set[str] = set()

    def record(self, oid: str, target: str, ok: bool) -> bool:
        """Note a carry of ``oid`` to ``target`` ('goal' or 'buffer'); whether to give it up."""
        if target == "buffer" and ok:
            self.in_buffer.add(oid)
        else:
            self.in_buffer.discard(oid)
        self.failed[oid] = self.failed.get(oid, 0) + 1 if not ok else 0
        if not ok and target == "goal":
            self.missed_goal.add(oid)
        else:
            self.missed_goal.discard(oid)
        return not ok and 0 < self.max_failed <= self.failed[oid]

    def cleared(self, abandoned: Iterable[str], goal_of: Callable[[str], Sequence[float]], xyz,
                radius_m: float = CLEARED_GOAL_M) -> list[str]:
        """An object was carried away from ``xyz``: the given-up objects (after failed carries, not
        for want of finding them) whose goal lies within ``radius_m``; their count is reset."""
        out = []
        for a in sorted(abandoned):
            if self.failed.get(a, 0) < max(self.max_failed, 1):
                continue  # given up for another reason (not found)
            g = goal_of(a)
            if math.dist(g[:2], xyz[:2]) <= radius_m and abs(g[2] - xyz[2]) <= radius_m:
                self.failed[a] = 0
                out.append(a)
        return out


class StallDetector:
    """Counts the failed steps in a row whose drives stopped short (``SkillStatus.NAV_SHORT``),
    each after the first ending within ``radius_m`` of where the one before it ended."""

    def __init__(self, steps: int = STUCK_STEPS, radius_m: float = STUCK_M):
        self.steps = int(steps)
        self.radius_m = float(radius_m)
        self.stalls = 0
        self.stuck = False
        self._pose: tuple[float, ...] | None = None

    def note(self, record: StepRecord, pose: Sequence[float]) -> bool:
        """Note a step and the base pose after it; True the first time the base counts as stuck."""
        still = self._pose is not None and math.dist(pose[:2], self._pose[:2]) <= self.radius_m
        self._pose = tuple(pose)
        if record.success or SkillStatus.NAV_SHORT not in record.failures:
            self.stalls = 0
            return False
        self.stalls = self.stalls + 1 if still else 1
        if self.stalls >= self.steps and not self.stuck:
            self.stuck = True
            return True
        return False


def not_done_while_missed(wm, missed: set[str]):
    """``wm`` with every object of ``missed`` (its last carry home failed) visible, not done."""
    if not any(o.status == "done" and o.object_id in missed for o in wm.objects):
        return wm
    return replace(wm, objects=tuple(replace(o, status="visible") if o.status == "done" and o.object_id in missed else o
                                     for o in wm.objects))
