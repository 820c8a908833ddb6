"""WorldModel: what the agent believes about an episode, and SkillResult: what a skill did.

The world model is written by perception (goal-state exploration gives ``O`` and ``R``; views of
the current state give ``O^V``) and by skill results (objects moved, receptacles searched). It is
a frozen snapshot: every update returns a new one. :func:`planning_state_from_world_model`
turns it into the planner-facing :class:`~mopor_maniskill.core.planning.PlanningState`, the same
type the simulator-free planning MDP produces.

Frames and units as in :mod:`mopor_maniskill.core.episode`: world frame z-up, metres, radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from .belief import LocationBelief
from .boxes import Box3D, BoxArray, boxes_overlap_matrix, rect_overlap
from .navgrid import M2D
from .planning import CallableMetric, EuclideanMetric, ObjectState, PlanningState, Point
from .receptacle_grid import ReceptacleGrid
from .status import SkillStatus

__all__ = [
    "AT_GOAL_M",
    "ObjectBelief",
    "ObjectEntry",
    "ObjectStatus",
    "ReceptacleEntry",
    "SkillResult",
    "WorldModel",
    "WorldModelError",
    "planning_state_from_world_model",
    "with_felt",
]

AT_GOAL_M = 0.10
"""An object whose centre is within this of its goal centre counts as done (the env's threshold)."""
COMPLETION_MIN_DEFICIT_M = 0.01
"""A box shorter than the object by less than this along an axis is taken as complete there."""
COMPLETION_MIN_OFF_AXIS = 0.25
"""See :meth:`ObjectEntry.completed_centroid`."""

ObjectStatus = Literal["visible", "unseen", "done"]


class WorldModelError(ValueError):
    """A WorldModel or SkillResult that breaks the contract; the message names the id and field."""


def _xyz(v, what: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise WorldModelError(f"{what} must be three finite numbers, got {v!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class ObjectEntry:
    """One perceived object: an element of ``O`` (goal state) or of ``O^V`` (current view).

    ``centroid`` is the centre of ``box`` (world, metres); ``n_views`` how many rendered views
    contributed to it; ``viewpoint`` the mean camera position of those views (rgbd perception;
    None where the box is the simulator's), see :meth:`completed_centroid`.
    """

    object_id: str
    label: str
    centroid: tuple[float, float, float]
    box: Box3D
    n_views: int = 1
    viewpoint: tuple[float, float, float] | None = None

    def __post_init__(self):
        object.__setattr__(self, "centroid", _xyz(self.centroid, f"object {self.object_id}: centroid"))
        if self.viewpoint is not None:
            object.__setattr__(self, "viewpoint", _xyz(self.viewpoint, f"object {self.object_id}: viewpoint"))

    def completed_centroid(self, extent_xy, min_off_axis: float = COMPLETION_MIN_OFF_AXIS) -> tuple[float, float, float]:
        """The centroid of an object whose world footprint is ``extent_xy`` (x, y extents, m), given
        that only part of it was seen.

        A box fused from depth covers the visible surfaces only: an object on a shelf above the
        camera shows its front face, and the box centre sits short of the true centre by half the
        unseen depth (11-13 cm for a towel on a wardrobe shelf, past the 10 cm success radius).
        Along an axis where the box is shorter than the object, the hidden part is taken to lie on
        the side away from the viewpoint: the centre is the near face plus half the extent. An axis
        the views looked along at a glancing angle (offset under ``min_off_axis`` of the horizontal
        distance) gives no side and stays centred, as does every axis of a box without viewpoint.
        """
        c = list(self.centroid)
        if self.viewpoint is None:
            return tuple(c)  # type: ignore[return-value]
        off = np.subtract(c[:2], self.viewpoint[:2])
        dist = float(np.hypot(*off))
        for a in (0, 1):
            ext, want = float(self.box.size[a]), float(extent_xy[a])
            if want - ext <= COMPLETION_MIN_DEFICIT_M or dist <= 0 or abs(off[a]) < min_off_axis * dist:
                continue
            lo, hi = c[a] - ext / 2, c[a] + ext / 2
            c[a] = lo + want / 2 if off[a] > 0 else hi - want / 2
        return tuple(float(v) for v in c)  # type: ignore[return-value]


def with_felt(seen, felt) -> tuple[ObjectEntry, ...]:
    """The view-perceived entries ``seen`` with the observations ``felt`` taken in: pairs of an
    entry not from the views and the target where it was felt (a place that failed on the
    occupied target, the box the carried object would have filled, names its occupant there;
    None: no target). A felt object the views did not show is added, and one they showed clear
    of its target in the floor plane is moved to where it was felt. The views alone can leave
    the target free in the world model (they saw only the occupant's near face: a teddy bear in
    a fridge seen as a 1 cm slab in front of the apple's goal), and the same place is tried
    again (multi-10-fo seed 4545 #4: three places on one occupied goal)."""
    out = list(seen)
    at = {e.object_id: k for k, e in enumerate(out)}
    for f, target in felt:
        k = at.get(f.object_id)
        if k is None:
            at[f.object_id] = len(out)
            out.append(f)
            continue
        if target is None:
            continue
        a = out[k].box
        if not rect_overlap(np.array(a.center[:2]), np.array(a.size[:2]) / 2, np.array(a.yaw),
                            np.array(target.center[:2]), np.array(target.size[:2]) / 2, np.array(target.yaw)):
            out[k] = f
    return tuple(out)


@dataclass(frozen=True)
class ReceptacleEntry:
    """One element of ``R``: a receptacle instance with its room.

    ``label`` is ``"room|category"`` (the paper's room-receptacle label); ``articulated``
    receptacles hide their enclosed surfaces until opened. ``is_open`` and ``searched`` are the
    agent's belief (a searched receptacle was seen, open where needed, without a sought object).
    """

    receptacle_id: str
    room: str
    category: str
    centroid: tuple[float, float, float]
    box: Box3D | None = None
    articulated: bool = False
    is_open: bool = False
    searched: bool = False

    def __post_init__(self):
        object.__setattr__(self, "centroid", _xyz(self.centroid, f"receptacle {self.receptacle_id}: centroid"))

    @property
    def label(self) -> str:
        return f"{self.room}|{self.category}"


@dataclass(frozen=True)
class ObjectBelief:
    """What the agent believes about one object of the goal state.

    ``goal`` is its entry in ``O``; ``current`` the last observation of it in the current state
    (None while unseen); ``status`` visible / unseen / done; ``candidate_receptacles`` the
    receptacle ids where an unseen object may be, in the search strategy's order (the first is
    searched next); ``location`` the belief where an unseen object is, a probability per
    receptacle (:class:`~mopor_maniskill.core.belief.LocationBelief`; None when seen, or where
    the search strategy keeps none).
    """

    object_id: str
    label: str
    goal: ObjectEntry
    status: ObjectStatus = "unseen"
    current: ObjectEntry | None = None
    candidate_receptacles: tuple[str, ...] = ()
    location: LocationBelief | None = None

    def __post_init__(self):
        if self.status not in ("visible", "unseen", "done"):
            raise WorldModelError(f"object {self.object_id}: status must be visible/unseen/done, got {self.status!r}")
        if self.status != "unseen" and self.current is None:
            raise WorldModelError(f"object {self.object_id}: status {self.status!r} needs a current observation")
        if self.goal.object_id != self.object_id:
            raise WorldModelError(f"object {self.object_id}: goal entry is for {self.goal.object_id!r}")


@dataclass(frozen=True, eq=False)
class WorldModel:
    """The agent's belief at one moment (docs/design.md, "WorldModel").

    ``goal_objects`` is ``O`` and ``receptacles`` is ``R`` (from goal-state exploration);
    ``objects`` holds one :class:`ObjectBelief` per goal object; ``occupancy`` is ``M2D`` (its
    geodesics give travel distances); ``free_space`` is ``M^R``.
    """

    agent_pose: tuple[float, float, float]
    goal_objects: tuple[ObjectEntry, ...]
    receptacles: tuple[ReceptacleEntry, ...]
    objects: tuple[ObjectBelief, ...] = ()
    occupancy: M2D | None = None
    free_space: ReceptacleGrid | None = None

    def __post_init__(self):
        object.__setattr__(self, "agent_pose", _xyz(self.agent_pose, "agent_pose"))
        for what, ids in (("goal object", [o.object_id for o in self.goal_objects]),
                          ("receptacle", [r.receptacle_id for r in self.receptacles]),
                          ("object belief", [o.object_id for o in self.objects])):
            dup = {i for i in ids if ids.count(i) > 1}
            if dup:
                raise WorldModelError(f"WorldModel: duplicate {what} ids {sorted(dup)}")
        rec_ids = {r.receptacle_id for r in self.receptacles}
        for o in self.objects:
            for r in o.candidate_receptacles:
                if r not in rec_ids:
                    raise WorldModelError(f"object {o.object_id}: candidate receptacle {r!r} is not in R")

    # ------------------------------------------------------------ construction
    @classmethod
    def from_goal_state(cls, agent_pose, goal_objects, receptacles, occupancy: M2D | None = None,
                        free_space: ReceptacleGrid | None = None) -> WorldModel:
        """A fresh belief after goal-state exploration: every object unseen, no candidates yet."""
        objs = tuple(ObjectBelief(o.object_id, o.label, o) for o in goal_objects)
        return cls(tuple(agent_pose), tuple(goal_objects), tuple(receptacles), objs, occupancy, free_space)

    # ------------------------------------------------------------ views
    def object(self, object_id: str) -> ObjectBelief:
        for o in self.objects:
            if o.object_id == object_id:
                return o
        raise KeyError(f"unknown object {object_id!r}")

    def receptacle(self, receptacle_id: str) -> ReceptacleEntry:
        for r in self.receptacles:
            if r.receptacle_id == receptacle_id:
                return r
        raise KeyError(f"unknown receptacle {receptacle_id!r}")

    @property
    def visible(self) -> tuple[ObjectBelief, ...]:
        """``O^V``: objects whose current position is known and that are not yet done."""
        return tuple(o for o in self.objects if o.status == "visible")

    @property
    def unseen(self) -> tuple[ObjectBelief, ...]:
        """``O^~V``: goal objects not observed in the current state."""
        return tuple(o for o in self.objects if o.status == "unseen")

    @property
    def unseen_labels(self) -> tuple[str, ...]:
        return tuple(o.label for o in self.unseen)

    def distance(self, a: Point, b: Point) -> float:
        """Travel distance: geodesic on ``occupancy`` when there is one, else straight line."""
        if self.occupancy is None:
            return math.hypot(a[0] - b[0], a[1] - b[1])
        return float(self.occupancy.geodesics.distance(a, b))

    # ------------------------------------------------------------ updates
    def with_observations(self, entries, agent_pose=None, at_goal_m: float = AT_GOAL_M) -> WorldModel:
        """Record current-state observations: each seen object becomes visible (or done when its
        centroid is within ``at_goal_m`` of its goal centroid). Unknown ids are an error."""
        by_id = {e.object_id: e for e in entries}
        known = {o.object_id for o in self.objects}
        extra = sorted(set(by_id) - known)
        if extra:
            raise WorldModelError(f"observations of objects not in the goal state: {extra}")
        objs = []
        for o in self.objects:
            e = by_id.get(o.object_id)
            if e is None:
                objs.append(o)
                continue
            d = float(np.linalg.norm(np.subtract(e.centroid, o.goal.centroid)))
            objs.append(replace(o, current=e, status="done" if d <= at_goal_m else "visible", location=None))
        pose = self.agent_pose if agent_pose is None else agent_pose
        return replace(self, objects=tuple(objs), agent_pose=_xyz(pose, "agent_pose"))

    def with_object(self, object_id: str, **changes) -> WorldModel:
        """One object's belief changed (``current``, ``status``, ...); the others as they are."""
        self.object(object_id)  # unknown ids are an error
        return replace(self, objects=tuple(replace(o, **changes) if o.object_id == object_id else o
                                           for o in self.objects))

    def with_candidates(self, candidates: Mapping[str, tuple[str, ...]]) -> WorldModel:
        """Set the candidate receptacles of unseen objects (UODM's ranking)."""
        objs = tuple(replace(o, candidate_receptacles=tuple(candidates[o.object_id]))
                     if o.object_id in candidates else o for o in self.objects)
        return replace(self, objects=objs)

    def with_location_beliefs(self, beliefs: Mapping[str, LocationBelief]) -> WorldModel:
        """Set the location beliefs of unseen objects (a prior, or a belief kept elsewhere)."""
        rec_ids = {r.receptacle_id for r in self.receptacles}
        for oid, b in beliefs.items():
            bad = sorted(set(b.probabilities) - rec_ids)
            if bad:
                raise WorldModelError(f"object {oid}: belief over receptacles not in R: {bad}")
        objs = tuple(replace(o, location=beliefs[o.object_id]) if o.object_id in beliefs and o.status == "unseen"
                     else o for o in self.objects)
        return replace(self, objects=objs)

    def with_view_evidence(self, miss: Mapping[str, Mapping[str, float]]) -> WorldModel:
        """Bayes after views that did not show the unseen objects: ``miss[object][receptacle]``
        is the probability of not having seen the object there given it is there (see
        :meth:`~mopor_maniskill.core.belief.LocationBelief.observe`)."""
        objs = tuple(replace(o, location=o.location.observe(miss[o.object_id]))
                     if o.location is not None and o.status == "unseen" and o.object_id in miss else o
                     for o in self.objects)
        return replace(self, objects=objs)

    def probabilities(self, object_id: str) -> dict[str, float]:
        """``P(object in receptacle)`` for an unseen object with a belief; {} otherwise."""
        o = self.object(object_id)
        return dict(o.location.probabilities) if o.location is not None and o.status == "unseen" else {}

    def with_searched(self, receptacle_ids) -> WorldModel:
        """Mark receptacles seen empty: dropped from every object's candidates."""
        gone = set(receptacle_ids)
        recs = tuple(replace(r, searched=True) if r.receptacle_id in gone else r for r in self.receptacles)
        objs = tuple(replace(o, candidate_receptacles=tuple(c for c in o.candidate_receptacles if c not in gone))
                     for o in self.objects)
        return replace(self, receptacles=recs, objects=objs)


@dataclass(frozen=True)
class SkillResult:
    """What one skill call did.

    ``traversal_m`` is the distance the base moved (from simulator base poses); ``sim_steps``
    the control steps used; ``seen_objects`` / ``seen_receptacles`` the ids perceived on the way
    (views every ~0.5 m of motion and at the end); ``seen_empty_receptacles`` those seen with
    none of the sought objects on or in them. ``reason`` is empty exactly when ``success``.
    ``status`` is the code every rule keys on (:class:`~mopor_maniskill.core.status.SkillStatus`):
    ``OK`` exactly when ``success``; a failure must name its code (``reason`` is for people).
    """

    skill: str
    success: bool
    reason: str = ""
    traversal_m: float = 0.0
    sim_steps: int = 0
    seen_objects: tuple[str, ...] = ()
    seen_receptacles: tuple[str, ...] = ()
    seen_empty_receptacles: tuple[str, ...] = ()
    detail: dict = field(default_factory=dict)
    status: SkillStatus | None = None

    def __post_init__(self):
        if self.success == bool(self.reason):
            raise WorldModelError(f"SkillResult {self.skill}: reason must be empty exactly when success "
                                  f"(success={self.success}, reason={self.reason!r})")
        if self.status is None and self.success:
            object.__setattr__(self, "status", SkillStatus.OK)
        if not isinstance(self.status, SkillStatus) or (self.status is SkillStatus.OK) != self.success:
            raise WorldModelError(f"SkillResult {self.skill}: status must be OK exactly when success, and a "
                                  f"failure needs a SkillStatus code (success={self.success}, status={self.status!r})")
        if not (self.traversal_m >= 0 and math.isfinite(self.traversal_m)):
            raise WorldModelError(f"SkillResult {self.skill}: traversal_m must be finite and >= 0, got {self.traversal_m}")


def planning_state_from_world_model(wm: WorldModel, buffers: Mapping[str, Point] | None = None,
                                    receptacle_positions: Mapping[str, Point] | None = None) -> PlanningState:
    """The planner's view of a world model.

    Source: current centroid for seen objects, else the first candidate receptacle's position.
    Goal: the goal centroid, or ``buffers[object_id]`` (then ``buffer=True``). ``blocked``: the
    goal box overlaps the current box of another object that is not done (swap partners listed in
    ``buffers`` are not blocked). ``receptacle_positions`` defaults to receptacle centroids; the
    metric is geodesic on ``occupancy`` when the model has one.
    """
    buffers = dict(buffers or {})
    unknown = sorted(set(buffers) - {o.object_id for o in wm.objects})
    if unknown:
        raise WorldModelError(f"buffers for objects not in the world model: {unknown}")
    rec_pos = dict(receptacle_positions) if receptacle_positions is not None else {
        r.receptacle_id: (r.centroid[0], r.centroid[1]) for r in wm.receptacles}
    seen = [o for o in wm.objects if o.current is not None and o.status != "done"]
    goal_boxes = BoxArray.from_boxes([o.goal.box for o in wm.objects])
    cur_boxes = BoxArray.from_boxes([o.current.box for o in seen])
    overlap = boxes_overlap_matrix(goal_boxes, cur_boxes) if len(seen) and len(wm.objects) else \
        np.zeros((len(wm.objects), len(seen)), bool)
    occupies: dict[str, list[str]] = {o.object_id: [] for o in wm.objects}
    blocked_by: dict[str, list[str]] = {o.object_id: [] for o in wm.objects}
    for i, o in enumerate(wm.objects):
        for j, s in enumerate(seen):
            if s.object_id != o.object_id and overlap[i, j]:
                occupies[s.object_id].append(o.object_id)
                blocked_by[o.object_id].append(s.object_id)
    states = []
    for o in wm.objects:
        if o.current is not None:
            src = (o.current.centroid[0], o.current.centroid[1])
        elif o.candidate_receptacles:
            src = rec_pos[o.candidate_receptacles[0]]
        else:
            raise WorldModelError(f"object {o.object_id}: unseen with no candidate receptacles "
                                  "(set them with WorldModel.with_candidates)")
        done = o.status == "done"
        is_buffer = o.object_id in buffers
        goal = buffers[o.object_id] if is_buffer else (o.goal.centroid[0], o.goal.centroid[1])
        blocked = (not done and not is_buffer and o.status != "unseen"
                   and any(b not in buffers for b in blocked_by[o.object_id]))
        states.append(ObjectState(
            o.object_id, o.label, (float(src[0]), float(src[1])), (float(goal[0]), float(goal[1])),
            unseen=o.status == "unseen", blocked=blocked, buffer=is_buffer, done=done,
            candidate_receptacles=o.candidate_receptacles if o.status == "unseen" else (),
            occupies_goal_of=tuple(occupies[o.object_id]),
            candidate_probabilities=tuple(o.location.probability(r) for r in o.candidate_receptacles)
            if o.status == "unseen" and o.location is not None else ()))
    metric = EuclideanMetric() if wm.occupancy is None else CallableMetric(wm.occupancy.geodesics.distance)
    return PlanningState((wm.agent_pose[0], wm.agent_pose[1]), tuple(states), rec_pos, metric)
