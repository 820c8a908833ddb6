"""Planner-facing contracts: PlanningState, Action, Planner, and distance metrics.

A :class:`PlanningState` is what a task planner sees at one decision: the agent's position and,
per object, where its source node is (current position if known, else the predicted
receptacle's position), where its goal node is (goal, or a buffer for a swap), and flags.
The same type is produced by the simulator-free ``RearrangementMDP`` and, in the simulator,
derived from a ``WorldModel``: a planner trained on the MDP runs unchanged in ManiSkill.

Positions are planar ``(x, y)`` in metres (world frame, docs/design.md, "Frames and units").
Distances come from a :class:`Metric`: Euclidean for random configurations, geodesic on an
occupancy grid for real layouts. A metric answers point pairs and, for speed, whole blocks of
pairs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np

Point = tuple[float, float]

__all__ = [
    "Action",
    "CallableMetric",
    "EuclideanMetric",
    "MatrixMetric",
    "Metric",
    "ObjectState",
    "PickPlace",
    "Planner",
    "PlanningState",
    "PlanningStateError",
    "Point",
    "QValuePlanner",
    "Search",
    "as_metric",
    "points_array",
]


class PlanningStateError(ValueError):
    """A PlanningState or Action that breaks the contract; the message names the object/field."""


# ---------------------------------------------------------------------------------- metrics
@runtime_checkable
class Metric(Protocol):
    """Travel distance between floor points (metres).

    ``pairwise(a, b)`` takes arrays of shape ``(n, 2)`` and ``(m, 2)`` and returns ``(n, m)``.
    """

    def __call__(self, p: Point, q: Point) -> float: ...

    def pairwise(self, a: np.ndarray, b: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class EuclideanMetric:
    """Straight-line distance: the metric of obstacle-free random configurations."""

    def __call__(self, p: Point, q: Point) -> float:
        return math.hypot(p[0] - q[0], p[1] - q[1])

    def pairwise(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))


@dataclass(frozen=True)
class CallableMetric:
    """Wraps any ``distance_fn(p, q) -> float`` (e.g. a navgrid geodesic) as a :class:`Metric`."""

    distance_fn: Callable[[Point, Point], float]

    def __call__(self, p: Point, q: Point) -> float:
        return float(self.distance_fn((float(p[0]), float(p[1])), (float(q[0]), float(q[1]))))

    def pairwise(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        out = np.empty((len(a), len(b)))
        for i, p in enumerate(a):
            for j, q in enumerate(b):
                out[i, j] = self((p[0], p[1]), (q[0], q[1]))
        return out


@dataclass(frozen=True)
class MatrixMetric:
    """A precomputed distance matrix over a fixed set of points (e.g. all-pairs geodesics).

    A query point must lie within ``snap_m`` of one of ``points``; anything else is an error,
    not a silent Euclidean fallback.
    """

    points: np.ndarray
    matrix: np.ndarray
    snap_m: float = 1e-6

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=np.float64)
        mat = np.asarray(self.matrix, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise PlanningStateError(f"MatrixMetric.points must have shape (n, 2), got {pts.shape}")
        if mat.shape != (len(pts), len(pts)):
            raise PlanningStateError(
                f"MatrixMetric.matrix must have shape ({len(pts)}, {len(pts)}), got {mat.shape}")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "matrix", mat)

    def _index(self, a: np.ndarray) -> np.ndarray:
        d = np.sqrt(((a[:, None, :] - self.points[None, :, :]) ** 2).sum(-1))
        idx = d.argmin(1)
        far = d[np.arange(len(a)), idx] > self.snap_m
        if far.any():
            bad = a[np.argmax(far)]
            raise PlanningStateError(
                f"MatrixMetric: point ({bad[0]:.3f}, {bad[1]:.3f}) is not one of its points "
                f"(nearest is {d[np.argmax(far)].min():.3f} m away, snap_m={self.snap_m})")
        return idx

    def __call__(self, p: Point, q: Point) -> float:
        return float(self.pairwise(np.array([p]), np.array([q]))[0, 0])

    def pairwise(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        return self.matrix[np.ix_(self._index(a), self._index(b))]


def as_metric(distance: Metric | Callable[[Point, Point], float] | None) -> Metric:
    """Accept a Metric, a plain ``(p, q) -> float`` callable, or ``None`` (Euclidean)."""
    if distance is None:
        return EuclideanMetric()
    if isinstance(distance, Metric):
        return distance
    if callable(distance):
        return CallableMetric(distance)
    raise PlanningStateError(f"distance must be a Metric or a callable (p, q) -> float, got {type(distance)!r}")


# ---------------------------------------------------------------------------------- state
@dataclass(frozen=True)
class ObjectState:
    """One object as the planner sees it.

    ``source_position``: current position when known, else the position of the first of its
    ``candidate_receptacles`` (the predicted location). ``goal_position``: the goal, or the
    buffer when ``buffer`` is true. ``unseen``: not observed yet (only Search applies).
    ``blocked``: its goal is occupied by another object, so it is static until that one leaves.
    ``done``: at its goal. ``occupies_goal_of``: ids of objects whose goal this one sits on.
    """

    object_id: str
    label: str
    source_position: Point
    goal_position: Point
    unseen: bool = False
    blocked: bool = False
    buffer: bool = False
    done: bool = False
    candidate_receptacles: tuple[str, ...] = ()
    occupies_goal_of: tuple[str, ...] = ()
    candidate_probabilities: tuple[float, ...] = ()
    """The belief's probability of each candidate receptacle (aligned with
    ``candidate_receptacles``; empty where no belief is kept): for planners that read it."""

    def __post_init__(self):
        if self.candidate_probabilities and len(self.candidate_probabilities) != len(self.candidate_receptacles):
            raise PlanningStateError(f"object {self.object_id}: candidate_probabilities must align with "
                                     "candidate_receptacles")
        if self.unseen and not self.candidate_receptacles:
            raise PlanningStateError(f"object {self.object_id}: unseen but has no candidate receptacles")
        if self.done and (self.unseen or self.blocked):
            raise PlanningStateError(f"object {self.object_id}: done cannot be unseen or blocked")

    @property
    def actionable(self) -> bool:
        """True if some action on this object is valid now (pick-place or search)."""
        return not self.done and not self.blocked


@dataclass(frozen=True)
class PlanningState:
    """What a planner sees at one decision (docs/design.md, "PlanningState and actions").

    ``receptacle_positions`` maps receptacle id -> ``(x, y)`` (where the agent stands to look
    into or open it); every candidate receptacle of an unseen object must be in it.
    ``metric`` gives travel distances (geodesic on the occupancy grid, or Euclidean).
    """

    agent_position: Point
    objects: tuple[ObjectState, ...]
    receptacle_positions: dict[str, Point] = field(default_factory=dict)
    metric: Metric = field(default_factory=EuclideanMetric)

    def __post_init__(self):
        ids = [o.object_id for o in self.objects]
        if len(set(ids)) != len(ids):
            raise PlanningStateError("PlanningState: duplicate object ids")
        for o in self.objects:
            for r in o.candidate_receptacles:
                if r not in self.receptacle_positions:
                    raise PlanningStateError(
                        f"object {o.object_id}: candidate receptacle {r!r} missing from receptacle_positions")

    @property
    def finished(self) -> bool:
        return all(o.done for o in self.objects)

    def object(self, object_id: str) -> ObjectState:
        for o in self.objects:
            if o.object_id == object_id:
                return o
        raise KeyError(f"unknown object {object_id!r}")

    def valid_actions(self) -> list[Action]:
        """Every action a planner may choose now, in object order."""
        out: list[Action] = []
        for o in self.objects:
            if not o.actionable:
                continue
            if o.unseen:
                out.append(Search(o.object_id, o.candidate_receptacles[0]))
            else:
                out.append(PickPlace(o.object_id, "buffer" if o.buffer else "goal"))
        return out

    def action_for(self, object_id: str) -> Action:
        """The one valid action on ``object_id`` (pick-place, or search at its first candidate)."""
        o = self.object(object_id)
        if not o.actionable:
            raise PlanningStateError(f"object {object_id} is {'done' if o.done else 'blocked'}: no valid action")
        if o.unseen:
            return Search(o.object_id, o.candidate_receptacles[0])
        return PickPlace(o.object_id, "buffer" if o.buffer else "goal")


# ---------------------------------------------------------------------------------- actions
@dataclass(frozen=True)
class PickPlace:
    """Go to a known object, pick it, carry it to its goal or to its buffer, place it."""

    object_id: str
    target: Literal["goal", "buffer"] = "goal"

    def __post_init__(self):
        if self.target not in ("goal", "buffer"):
            raise PlanningStateError(f"PickPlace.target must be 'goal' or 'buffer', got {self.target!r}")


@dataclass(frozen=True)
class Search:
    """Go to a predicted receptacle of an unseen object, open/look; pick-place it if found."""

    object_id: str
    receptacle_id: str


Action = PickPlace | Search


@runtime_checkable
class Planner(Protocol):
    """Chooses the next high-level action. ``reset`` starts a new episode."""

    name: str

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, state: PlanningState) -> Action: ...


@runtime_checkable
class QValuePlanner(Planner, Protocol):
    """A :class:`Planner` that also scores its choices (e.g. DSG-CQL's Q-network): ``q_values``
    maps the object id of every valid action to its value, higher is better."""

    def q_values(self, state: PlanningState) -> Mapping[str, float]: ...


def points_array(points: Sequence[Point]) -> np.ndarray:
    """``[(x, y), ...]`` -> float64 array of shape (n, 2) (also for n = 0)."""
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)
