"""Search strategies: where the runner looks for objects it has not seen (docs/design.md, Evaluation).

A :class:`SearchStrategy` ranks receptacles for each unseen object (Algorithm 1, lines 5-6),
may take over the step while it explores (the coverage baseline), and executes a search step
(lines 17-24). The runner never tests a method's name: a method names its strategy, and
:func:`make_searcher` builds it from the registry. Registered here:

- ``uodm``: receptacles ranked by UODM's scores for the object's label (the paper's method);
- ``random``: one uniformly random receptacle order per object (the paper's Ours-RS);
- ``coverage``: before any rearranging, a greedy tour of viewpoints (room centres, then a point
  in front of every receptacle), looking around at each, never opening anything (Ours-GE);
- ``oracle``: full knowledge: every object's current pose and every goal is known from the
  start, so nothing is ever searched.

Every receptacle strategy offers an object's own goal receptacle last: the shuffle moved the
object away from there, and one still where it belongs needs no search. A user strategy is a
class with this protocol's methods, registered with :func:`register_searcher` (or named as
``module:Class`` in a method, see :mod:`.methods`).
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from mopor_maniskill.core.planning import Search
from mopor_maniskill.core.world_model import SkillResult
from mopor_maniskill.skills.scene import stand_candidates
from mopor_maniskill.skills.search import look_around, search_receptacle

from .methods import MethodError, load_object

__all__ = ["CoverageSearch", "FullKnowledge", "RandomSearch", "ReceptacleSearch", "SearchLook", "SearchStrategy",
           "UODMSearch", "greedy_tour", "make_searcher", "register_searcher", "searcher_names"]


@dataclass(frozen=True)
class SearchLook:
    """What one search step did: its skill results, what it looked at (``target``, for the step
    record), the receptacle it searched (None for a look that searched no single receptacle:
    no try is counted and nothing is called empty) and whether a stand in front of it was reached."""

    results: list[SkillResult]
    target: str
    receptacle: str | None
    reached: bool = True


@runtime_checkable
class SearchStrategy(Protocol):
    """Where unseen objects are looked for, for one episode.

    The runner calls :meth:`start` once after the first view of the current state, then for
    each decision :meth:`candidates` for every unseen object (an empty result gives the object
    up), :meth:`exploration_step` (a search step that comes before the planner's choice, or
    None), and :meth:`look` to execute a chosen search. ``episode`` is the
    :class:`~mopor_maniskill.eval.runner.EpisodeRunner` (``spec``, ``wm``, ``receptacles``,
    ``ctx``, ``metric``, ``searches``, ``seed``, ``pose()``, ``observe()``, ``outcome``).
    """

    full_knowledge: bool
    """True: the current pose of every object (and every goal the exploration missed) is known."""

    def start(self, episode) -> None: ...

    def candidates(self, episode, oid: str) -> tuple[tuple[str, float], ...]: ...

    def receptacle_positions(self, episode, positions: dict[str, tuple[float, float]]) -> dict: ...

    def exploration_step(self, episode, unseen: Sequence[str]) -> Search | None: ...

    def exhausted(self, episode) -> bool: ...

    def look(self, episode, action: Search) -> SearchLook: ...


class ReceptacleSearch(ABC):
    """Base of the strategies that search one receptacle at a time; subclasses give :meth:`rank`."""

    full_knowledge = False

    def start(self, episode) -> None:
        pass

    @abstractmethod
    def rank(self, episode, oid: str, left: list[str]) -> list[tuple[str, float]]:
        """(receptacle id, score) for the receptacles ``left`` to search for ``oid``, best first."""

    def candidates(self, episode, oid: str) -> tuple[tuple[str, float], ...]:
        left = episode.searches.left_for(oid, [r.receptacle_id for r in episode.receptacles])
        goal = episode.spec.object(oid).goal.receptacle_id
        return tuple(sorted(self.rank(episode, oid, left), key=lambda t: t[0] == goal))

    def receptacle_positions(self, episode, positions):
        return positions

    def exploration_step(self, episode, unseen):
        return None

    def exhausted(self, episode) -> bool:
        return False

    def look(self, episode, action: Search) -> SearchLook:
        rec = episode.spec.receptacle(action.receptacle_id)
        sought = tuple(o.object_id for o in episode.wm.unseen)

        def found() -> bool:
            episode.observe()
            return episode.wm.object(action.object_id).status != "unseen"

        results, reached = search_receptacle(episode.ctx, rec, sought, found)
        return SearchLook(results, rec.id, rec.id, reached)


class UODMSearch(ReceptacleSearch):
    """Receptacles by UODM's score for the object's label, best first."""

    def __init__(self):
        self.scores: dict[str, dict[str, float]] = {}

    def scorer(self):
        """What ranks the receptacles (``rank_receptacles_batch``): the shipped UODM."""
        return shared_uodm()

    def start(self, episode) -> None:
        from mopor_maniskill.policies.uodm import ReceptacleCandidate

        unseen = episode.outcome.unseen_start
        if not unseen:
            return
        t = time.perf_counter()
        labels = sorted({episode.wm.object(oid).label for oid in unseen})
        # the world model names rooms by id ("kitchen_0"); UODM reads the room *type*
        room_type = {room.id: room.type for room in episode.spec.layout.rooms}
        cands = [ReceptacleCandidate(room_type.get(r.room, r.room), r.category, r.receptacle_id)
                 for r in episode.receptacles]
        if cands:
            for label, ranked in zip(labels, self.scorer().rank_receptacles_batch(labels, cands)):
                self.scores[label] = dict(ranked)
        episode.outcome.planning_s += time.perf_counter() - t

    def rank(self, episode, oid, left):
        sc = self.scores.get(episode.wm.object(oid).label, {})
        return sorted(((r, sc.get(r, 0.0)) for r in left), key=lambda t: -t[1])


class RandomSearch(ReceptacleSearch):
    """One uniformly random order of all receptacles per object, drawn when first asked."""

    def __init__(self):
        self.order: dict[str, list[str]] = {}
        self.rng: np.random.Generator | None = None

    def start(self, episode) -> None:
        self.rng = np.random.default_rng(episode.seed)

    def rank(self, episode, oid, left):
        if self.rng is None:
            self.start(episode)
        order = self.order.setdefault(oid, list(self.rng.permutation([r.receptacle_id for r in episode.receptacles])))
        return [(r, 0.0) for r in order if r in left]


class FullKnowledge(RandomSearch):
    """The oracle's: nothing is unseen, so nothing is ranked in practice (random order if it were)."""

    full_knowledge = True


class CoverageSearch:
    """Explore before rearranging: while any object is unseen, the step is the next viewpoint of
    a greedy tour (room centres, then a stand in front of every receptacle, reachable ones only),
    where the agent looks around without opening anything. The world model knows only
    receptacles, so the next viewpoint stands in as the receptacle nearest to it, placed at the
    viewpoint."""

    full_knowledge = False

    def __init__(self):
        self.viewpoints: list[tuple[float, float]] = []
        self.next_view = 0

    def start(self, episode) -> None:
        self.viewpoints = coverage_viewpoints(episode)

    def exhausted(self, episode) -> bool:
        return self.next_view >= len(self.viewpoints)

    def _anchor(self, episode, k: int) -> str:
        xy = self.viewpoints[k]
        return min(episode.receptacles, key=lambda r: math.dist(xy, r.centroid[:2])).receptacle_id

    def candidates(self, episode, oid):
        if self.exhausted(episode):
            return ()
        return ((self._anchor(episode, self.next_view), 0.0),)

    def receptacle_positions(self, episode, positions):
        if not self.exhausted(episode):
            positions[self._anchor(episode, self.next_view)] = self.viewpoints[self.next_view]
        return positions

    def exploration_step(self, episode, unseen):
        if self.exhausted(episode) or not unseen:
            return None
        return Search(unseen[0], self._anchor(episode, self.next_view))

    def look(self, episode, action: Search) -> SearchLook:
        xy = self.viewpoints[self.next_view]
        self.next_view += 1
        sought = tuple(o.object_id for o in episode.wm.unseen)
        return SearchLook(look_around(episode.ctx, xy, sought), f"viewpoint {xy[0]:.2f},{xy[1]:.2f}", None)


def coverage_viewpoints(episode) -> list[tuple[float, float]]:
    """Room centres, then a point in front of every receptacle (never opened), reachable only,
    at least 0.75 m apart, in greedy-tour order from the agent."""
    spec = episode.spec
    pts = [r.center for r in spec.layout.rooms]
    for rec in spec.receptacles:
        pts.append(stand_candidates(rec, None, 0.8)[0][0])
    out: list[tuple[float, float]] = []
    for p in pts:
        app = episode.ctx.geodesics.approach(p, max_snap_m=0.6)
        if app.ok and all(math.dist(app.xy, q) > 0.75 for q in out):
            out.append((float(app.xy[0]), float(app.xy[1])))
    if not out:
        return out
    start = episode.pose()[:2]
    order = greedy_tour(episode.metric.precompute([start, *out]))
    return [out[k - 1] for k in order]


def greedy_tour(d: np.ndarray) -> list[int]:
    """Nearest-neighbour order over the points 1..n of the distance matrix ``d`` ((n+1, n+1)),
    starting from point 0 (which is not in the order); unreachable (inf) points come last."""
    left = list(range(1, len(d)))
    order: list[int] = []
    cur = 0
    while left:
        cur = min(left, key=lambda k: (d[cur, k], k))
        left.remove(cur)
        order.append(cur)
    return order


# ---------------------------------------------------------------------------- shared UODM
_UODM = None


def shared_uodm():
    """The shipped UODM, loaded once per process."""
    global _UODM
    if _UODM is None:
        from mopor_maniskill.policies.uodm import UODM

        _UODM = UODM.load()
    return _UODM


# ---------------------------------------------------------------------------- registry
_SEARCHERS: dict[str, Callable[[], SearchStrategy]] = {
    "uodm": UODMSearch,
    "random": RandomSearch,
    "coverage": CoverageSearch,
    "oracle": FullKnowledge,
}


def register_searcher(name: str, factory: Callable[[], SearchStrategy]) -> None:
    """Make ``name`` usable as a method's ``search``; ``factory()`` builds one per episode."""
    if name in _SEARCHERS:
        raise MethodError(f"search strategy {name!r} is already registered")
    _SEARCHERS[name] = factory


def searcher_names() -> list[str]:
    return list(_SEARCHERS)


def make_searcher(name: str) -> SearchStrategy:
    """A fresh strategy for one episode: a registered name, or ``module:Class``."""
    if name in _SEARCHERS:
        return _SEARCHERS[name]()
    if ":" in name:
        return load_object(name)()
    raise MethodError(f"unknown search strategy {name!r}; known: {searcher_names()} (or module:Class)")


from . import prior_search  # noqa: F401  registers "prior" (ours-prior's search)
