"""Collision-resolution contracts: what goes into it (object footprints) and what comes out.

Input: one :class:`ObjectFootprint` per object the planner knows the current box of (current
box, goal box, receptacle of each). Output: a :class:`CollisionResolution` giving every object
its case (none / blocked / swap / cycle), who blocks whom, the resolved goal ``P^B`` the
planner should use for it now (its goal, its current spot while it is held static, or a
buffer), the order constraints between moves, and every case that could not be resolved with
the reason why. Pure data (numpy-free), so the simulator-free planning MDP and the ManiSkill
runner share it. The algorithm lives in ``mopor_maniskill.policies.collision``.

Vocabulary: object ``a`` **blocks** object ``b`` when ``a``'s current box overlaps ``b``'s goal
box (the paper's condition (i) for the pair, seen from ``b``). A **swap** is a pair that blocks
each other; a **cycle** is a longer loop of blocks (a blocks b blocks c blocks a).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from .boxes import Box3D

if TYPE_CHECKING:
    from .episode import EpisodeSpec, Placement

__all__ = [
    "MISPLACED_THRESHOLD_M",
    "BufferSource",
    "CollisionCase",
    "CollisionResolution",
    "GoalKind",
    "Infeasibility",
    "InfeasibleReason",
    "ObjectFootprint",
    "ObjectResolution",
    "ResolvedGoal",
    "footprints_from_episode",
]

MISPLACED_THRESHOLD_M = 0.10

CollisionCase = Literal["none", "blocked", "swap", "cycle"]
"""``none``: goal free (or already there). ``blocked``: another object sits on its goal and it is
not part of a loop. ``swap``: it and a partner each sit on the other's goal. ``cycle``: it is on
a loop of three or more blocks."""

GoalKind = Literal["goal", "hold", "buffer"]
"""What ``P^B`` is: the object's own goal, its current spot (held static until its blocker
leaves), or a temporary buffer."""

BufferSource = Literal["cem", "exhaustive", "floor"]
"""How a buffer was found: CEM over ``M^R``; exhaustive search over every free cell of ``M^R``
(after CEM found none); or a caller-provided floor area (after ``M^R`` had none)."""

InfeasibleReason = Literal[
    "no_buffer",  # no free, large-enough, reachable place on M^R or the floor areas
    "goal_blocked_by_static",  # its goal is under an object that is already at its own goal
    "goals_overlap",  # two goal boxes overlap: the goal state itself is inconsistent
    "currents_overlap",  # two current boxes interpenetrate: the current state is inconsistent
]


@dataclass(frozen=True)
class ObjectFootprint:
    """One object as collision resolution sees it: its current and goal boxes and receptacles."""

    object_id: str
    current: Box3D
    goal: Box3D
    current_receptacle_id: str
    goal_receptacle_id: str
    current_surface_id: str | None = None
    goal_surface_id: str | None = None

    @property
    def misplaced(self) -> bool:
        """Same rule as the episode: other receptacle, or more than 0.10 m from the goal."""
        if self.current_receptacle_id != self.goal_receptacle_id:
            return True
        return math.dist(self.current.center, self.goal.center) > MISPLACED_THRESHOLD_M


@dataclass(frozen=True)
class ResolvedGoal:
    """``P^B`` for one object: where to put it next. ``position`` is the box centre (world, m)."""

    position: tuple[float, float, float]
    yaw: float
    receptacle_id: str
    surface_id: str | None
    kind: GoalKind


@dataclass(frozen=True)
class ObjectResolution:
    """The outcome for one object.

    ``blocked_by``: objects whose current box overlaps this object's goal. ``blocks``: objects
    whose goal this object's current box overlaps. ``resolved_goal`` is ``P^B``. For a buffer,
    ``buffer_objective`` is the paper's F at the buffer (``exp(-distance)`` to the goal it makes
    room for), ``buffer_source`` how it was found and ``buffer_for`` the object it makes room for.
    ``resolved_goal.kind == "hold"`` means the planner must leave the object where it is for now.
    """

    object_id: str
    case: CollisionCase
    misplaced: bool
    blocked_by: tuple[str, ...]
    blocks: tuple[str, ...]
    resolved_goal: ResolvedGoal
    buffer_objective: float | None = None
    buffer_source: BufferSource | None = None
    buffer_for: str | None = None

    @property
    def is_buffer(self) -> bool:
        return self.resolved_goal.kind == "buffer"

    @property
    def is_static(self) -> bool:
        """Held where it is (blocked, or a loop member whose buffer could not be found)."""
        return self.resolved_goal.kind == "hold"


@dataclass(frozen=True)
class Infeasibility:
    """A case the resolver could not resolve: the objects involved, a reason code and a message."""

    object_ids: tuple[str, ...]
    reason: InfeasibleReason
    message: str


@dataclass(frozen=True)
class CollisionResolution:
    """Everything the planner needs from collision resolution at one planning step.

    ``objects`` follows the input order. ``precedence`` holds pairs ``(first, then)``: ``then``
    may go to its goal only after ``first`` has left it. They are the blocks relation minus the
    edges into buffered objects (those constrain the later move from the buffer to the goal, not
    the buffer move) and the edges inside loops reported as infeasible, so the pairs always
    form a DAG. ``swaps`` and ``cycles`` list the loops
    found (as object-id tuples); ``infeasible`` what could not be resolved.

    The resolution is a pure function of the current state: call it again after every move (a
    swapped object put in its buffer then shows up as ``blocked``, its partner as ``none``).
    """

    objects: tuple[ObjectResolution, ...]
    precedence: tuple[tuple[str, str], ...]
    swaps: tuple[tuple[str, str], ...]
    cycles: tuple[tuple[str, ...], ...]
    infeasible: tuple[Infeasibility, ...]
    elapsed_s: float = 0.0

    def __getitem__(self, object_id: str) -> ObjectResolution:
        for r in self.objects:
            if r.object_id == object_id:
                return r
        raise KeyError(f"no object {object_id!r} in this collision resolution")

    def __iter__(self):
        return iter(self.objects)

    def __len__(self) -> int:
        return len(self.objects)

    @property
    def feasible(self) -> bool:
        return not self.infeasible

    def resolved_goals(self) -> dict[str, ResolvedGoal]:
        """``P^B`` for every object, by id."""
        return {r.object_id: r.resolved_goal for r in self.objects}

    def movable_now(self) -> tuple[str, ...]:
        """Misplaced objects the planner may pick next: not held, and no unmet precedence."""
        waiting = {then for _, then in self.precedence}
        return tuple(
            r.object_id
            for r in self.objects
            if r.misplaced and not r.is_static and r.object_id not in waiting
        )

    def move_order(self) -> tuple[str, ...]:
        """An order of the misplaced objects consistent with ``precedence`` (stable in input order).

        A buffered object appears once, where its buffer move goes; its later move from the
        buffer to its goal is not listed (re-resolve after each move to get it).
        """
        ids = [r.object_id for r in self.objects if r.misplaced]
        idset = set(ids)
        preds: dict[str, set[str]] = {i: set() for i in ids}
        for a, b in self.precedence:
            if a in idset and b in idset:
                preds[b].add(a)
        done: list[str] = []
        placed: set[str] = set()
        while len(done) < len(ids):
            for i in ids:
                if i not in placed and preds[i] <= placed:
                    done.append(i)
                    placed.add(i)
                    break
            else:  # precedence is a DAG by construction; guard anyway
                raise RuntimeError(f"precedence has a cycle among {sorted(idset - placed)}")
        return tuple(done)


def footprints_from_episode(
    spec: EpisodeSpec, current: Mapping[str, Placement] | None = None
) -> tuple[ObjectFootprint, ...]:
    """One :class:`ObjectFootprint` per episode object; ``current`` overrides current placements
    by object id."""
    out = []
    overrides = dict(current or {})
    unknown = set(overrides) - {o.id for o in spec.objects}
    if unknown:
        raise KeyError(f"current placements given for unknown objects {sorted(unknown)}")
    for o in spec.objects:
        cur = overrides.get(o.id, o.current)
        out.append(
            ObjectFootprint(
                o.id,
                Box3D(tuple(cur.position), tuple(o.size), cur.yaw),
                Box3D(tuple(o.goal.position), tuple(o.size), o.goal.yaw),
                cur.receptacle_id,
                o.goal.receptacle_id,
                cur.surface_id,
                o.goal.surface_id,
            )
        )
    return tuple(out)
