"""Search strategies: where the runner looks for objects it has not seen (docs/design.md, Evaluation).

A :class:`SearchStrategy` ranks receptacles for each unseen object (Algorithm 1, lines 5-6),
may take over the step while it explores (the coverage baseline), and executes a search step
(lines 17-24). The runner never tests a method's name: a method names its strategy, and
:func:`make_searcher` builds it from the registry. Registered here:

- with Algorithm 1 in full (lines 18-19: a search ends at the first view that shows the object;
  24: a receptacle seen empty leaves that object's candidates) and a belief per unseen object
  (prior from the scorer, Bayes after every view): ``uodm-belief`` (``ours``, ``ours-gt``,
  ``ours-hp``, ``ours-rgbd``: the index rule, the receptacle with the most expected unseen
  objects per metre of travel), ``prior-belief`` (``ours-prior``: the same with the object-blind
  receptacle prior's scores), ``random-a1`` (``ours-rs``: one uniformly random receptacle order
  per object), ``uodm-index-node`` and ``uodm-rank`` (UODM's top rank first);
- the paper's searches as ``results/table1-seed53`` ran them, for comparison (methods
  :data:`OURS_V0`, :data:`OURS_RS_V0`): ``uodm`` (UODM's top-ranked receptacle first, wherever
  it is), ``prior`` and ``random``; a search runs its looks to the end and the receptacle
  searched leaves every candidate list;
- ``frontier`` (``ours-ge``): frontier exploration of the current state on the agent's own map,
  before any rearranging, never opening anything (the paper's Ours-GE; :mod:`.frontier`);
  ``frontier-interleaved`` (method :data:`OURS_GE_INTERLEAVED`) rearranges what has come into
  view before the next frontier;
- ``coverage``: before any rearranging, a greedy tour of viewpoints (room centres, then a point
  in front of every receptacle), looking around at each, never opening anything (Ours-GE until
  the frontier exploration; much stronger than the paper's, being aimed at the receptacles);
- ``oracle``: full knowledge: every object's current pose and every goal is known from the
  start, so nothing is ever searched.

The receptacle strategies but the index rule's offer an object's own goal receptacle last (the
shuffle moved it away from there); the index rule's prior down-weights it only (some objects
rest, moved, on their own goal receptacle). A user strategy is a
class with this protocol's methods, registered with :func:`register_searcher` (or named as
``module:Class`` in a method, see :mod:`.methods`).
"""

from __future__ import annotations

import functools
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Protocol, runtime_checkable

import numpy as np

from mopor_maniskill.core.belief import BeliefConfig, LocationBelief, miss_probability, search_index
from mopor_maniskill.core.planning import Search
from mopor_maniskill.core.world_model import SkillResult
from mopor_maniskill.skills.scene import stand_candidates
from mopor_maniskill.skills.search import look_around, search_receptacle

from .frontier import FrontierConfig, FrontierSearch
from .methods import Method, MethodError, load_object

__all__ = [
    "CoverageSearch",
    "FullKnowledge",
    "PriorSearch",
    "RandomSearch",
    "ReceptacleScorer",
    "ReceptacleSearch",
    "SearchLook",
    "SearchStrategy",
    "UODMSearch",
    "greedy_tour",
    "make_searcher",
    "no_scores",
    "prior_scores",
    "ranker_scores",
    "register_searcher",
    "searcher_names",
    "shared_prior",
    "uodm_scores",
]


@dataclass(frozen=True)
class SearchLook:
    """What one search step did: its skill results, what it looked at (``target``, for the step
    record), the receptacle it searched (None for a look that searched no single receptacle:
    no try is counted and nothing is called empty), whether a stand in front of it was reached,
    and the search attempts it counts (N_SV̄ of EOD: 1 for a receptacle searched; a frontier
    look counts more, see :attr:`~mopor_maniskill.eval.frontier.FrontierConfig.goal_every_steps`)."""

    results: list[SkillResult]
    target: str
    receptacle: str | None
    reached: bool = True
    attempts: int = 1


@runtime_checkable
class SearchStrategy(Protocol):
    """Where unseen objects are looked for, for one episode.

    The runner calls :meth:`start` once after the first view of the current state, then for
    each decision ``update(episode)`` where the strategy has one (the receptacle strategies fold
    the views since the last decision into the beliefs there), :meth:`candidates` for every
    unseen object (an empty result gives the object
    up), :meth:`exploration_step` (a search step that comes before the planner's choice, or
    None), and :meth:`look` to execute a chosen search. ``episode`` is the
    :class:`~mopor_maniskill.eval.runner.EpisodeRunner` (``agent``: the episode as the agent
    knows it, an :class:`~mopor_maniskill.core.agent_episode.AgentEpisode`; ``wm``,
    ``receptacles``, ``ctx`` (the skills'), ``metric`` and ``geodesics`` (on the agent's map),
    ``searches``, ``seed``, ``pose()``, ``observe()``, ``outcome``). A strategy is agent side: it
    reads no spec (docs/design.md, "Agent side and skills").
    """

    full_knowledge: bool
    """True: the current pose of every object (and every goal the exploration missed) is known."""

    def start(self, episode) -> None: ...

    def candidates(self, episode, oid: str) -> tuple[tuple[str, float], ...]: ...

    def receptacle_positions(self, episode, positions: dict[str, tuple[float, float]]) -> dict: ...

    def exploration_step(self, episode, unseen: Sequence[str]) -> Search | None: ...

    def exhausted(self, episode) -> bool: ...

    def look(self, episode, action: Search) -> SearchLook: ...


ReceptacleScorer = Callable[[object, Sequence[str]], dict[str, dict[str, float]]]
"""Scores receptacles for object labels: ``scorer(episode, labels) -> {label: {receptacle id:
score}}`` over the receptacles of ``episode.receptacles`` (higher: more likely). The prior of
each unseen object's belief is made from its label's scores (:func:`~mopor_maniskill.core.belief.prior_from_scores`)."""


def ranker_scores(ranker: Callable[[], object], episode, labels: Sequence[str]) -> dict[str, dict[str, float]]:
    """The scores of a ranker with UODM's ``rank_receptacles_batch`` (``ranker()`` gives it) for
    the episode's receptacles, planning time counted in the outcome."""
    from mopor_maniskill.policies.uodm import ReceptacleCandidate

    out: dict[str, dict[str, float]] = {}
    if not labels or not episode.receptacles:
        return out
    t = time.perf_counter()
    # perception names each receptacle's room by its type ("kitchen"), which UODM reads
    cands = [ReceptacleCandidate(r.room, r.category, r.receptacle_id) for r in episode.receptacles]
    for label, ranked in zip(labels, ranker().rank_receptacles_batch(list(labels), cands)):
        out[label] = dict(ranked)
    episode.outcome.planning_s += time.perf_counter() - t
    return out


def uodm_scores(episode, labels: Sequence[str]) -> dict[str, dict[str, float]]:
    """The shipped UODM's scores (the paper's method)."""
    return ranker_scores(shared_uodm, episode, labels)


def no_scores(episode, labels: Sequence[str]) -> dict[str, dict[str, float]]:
    """No information: every receptacle alike (the prior is uniform but for the goal weight)."""
    return {}


class ReceptacleSearch(ABC):
    """Base of the strategies that search one receptacle at a time; subclasses give :meth:`rank`.

    With ``algorithm1`` (the default) the strategy follows the paper's Algorithm 1 in full:
    a search ends at the first view that shows the object searched for (lines 18-19), and a
    receptacle seen empty for an object (its surfaces in view at enough pixels: see
    :mod:`mopor_maniskill.skills.coverage`) leaves that object's candidates (line 24). It keeps a
    belief per unseen object in the world model (prior from ``scorer``, Bayes after every view).
    Without it, the behaviour before these (a search runs its looks to the end; a receptacle
    searched without finding any unseen object leaves every candidate list), for comparison.
    """

    full_knowledge = False
    goal_last = True
    """Offer an object's own goal receptacle last (the shuffle moved it away from there)."""
    stop_when_seen_empty = True
    """With ``algorithm1``: a look also ends once the receptacle is seen empty for the object
    (the rest of its looks, the side looks behind doors among them, could show nothing more)."""

    def __init__(self, scorer: ReceptacleScorer = no_scores, algorithm1: bool = True,
                 belief: BeliefConfig | None = None):
        self.scorer = scorer
        self.algorithm1 = bool(algorithm1)
        self.belief_config = belief or BeliefConfig()
        self.scores: dict[str, dict[str, float]] = {}
        self._covered: dict[tuple[str, str], float] = {}

    def start(self, episode) -> None:
        unseen = sorted(episode.outcome.unseen_start)
        if not unseen:
            return
        self.scores = self.scorer(episode, sorted({episode.wm.object(o).label for o in unseen}))
        if self.algorithm1:
            episode.wm = episode.wm.with_location_beliefs({o: self.prior(episode, o) for o in unseen})

    def prior(self, episode, oid: str) -> LocationBelief:
        """The belief of an object before any view of the current state: the scorer's prior."""
        return LocationBelief.from_scores(oid, self.scores.get(episode.wm.object(oid).label, {}),
                                          [r.receptacle_id for r in episode.receptacles],
                                          episode.agent.goal_receptacle(oid), self.belief_config,
                                          {r.receptacle_id for r in episode.receptacles if r.articulated},
                                          self.goal_hosts(episode, oid))

    @staticmethod
    def goal_hosts(episode, oid: str) -> set[str]:
        """The receptacles holding another object's goal, as the agent saw the goal state."""
        hosts = {episode.agent.goal_receptacle(o.object_id) for o in episode.wm.objects if o.object_id != oid}
        return {h for h in hosts if h is not None}

    # -------------------------------------------------------------- belief (Algorithm 1, line 25)
    def covered(self, episode, oid: str, rid: str) -> float:
        """Share of ``rid``'s surfaces seen at enough pixels for ``oid`` this phase (0 without
        coverage); the object's size is its perceived goal box."""
        cov = episode.ctx.coverage
        if cov is None:
            return 0.0
        return cov.covered_fraction(rid, episode.wm.object(oid).goal.box.size)

    def update(self, episode) -> None:
        """Bayes on every unseen object's belief for the views since the last update: per
        receptacle the ratio of the miss probabilities after and before (the product over the
        views is the miss probability of their union). Objects seen lost their belief; an
        object unseen again (lost after a failed carry) starts from its prior."""
        if not self.algorithm1 or episode.ctx.coverage is None:
            return
        wm = episode.wm
        fresh = {o.object_id: self.prior(episode, o.object_id) for o in wm.unseen if o.location is None}
        if fresh:
            for oid in fresh:
                for r in wm.receptacles:
                    self._covered.pop((oid, r.receptacle_id), None)
            wm = wm.with_location_beliefs(fresh)
        cfg = self.belief_config
        miss: dict[str, dict[str, float]] = {}
        for o in wm.unseen:
            m = {}
            for r in wm.receptacles:
                key = (o.object_id, r.receptacle_id)
                c = self.covered(episode, o.object_id, r.receptacle_id)
                before = self._covered.get(key, 0.0)
                if c > before:
                    m[r.receptacle_id] = miss_probability(c, cfg) / miss_probability(before, cfg)
                    self._covered[key] = c
            if m:
                miss[o.object_id] = m
        episode.wm = wm.with_view_evidence(miss) if miss else wm

    def seen_empty(self, episode, oid: str, rid: str) -> bool:
        """Algorithm 1, line 24: ``rid``'s surfaces were in view enough to show ``oid``, and did not."""
        return self.covered(episode, oid, rid) >= self.belief_config.seen_empty_fraction

    # -------------------------------------------------------------- ranking
    @abstractmethod
    def rank(self, episode, oid: str, left: list[str]) -> list[tuple[str, float]]:
        """(receptacle id, score) for the receptacles ``left`` to search for ``oid``, best first."""

    def candidates(self, episode, oid: str) -> tuple[tuple[str, float], ...]:
        left = episode.searches.left_for(oid, [r.receptacle_id for r in episode.receptacles])
        if self.algorithm1:  # a second chance for all only once every one was seen empty
            left = [r for r in left if not self.seen_empty(episode, oid, r)] or left
        ranked = self.rank(episode, oid, left)
        if not self.goal_last:
            return tuple(ranked)
        goal = episode.agent.goal_receptacle(oid)
        return tuple(sorted(ranked, key=lambda t: t[0] == goal))

    def receptacle_positions(self, episode, positions):
        return positions

    def exploration_step(self, episode, unseen):
        return None

    def exhausted(self, episode) -> bool:
        return False

    def look(self, episode, action: Search) -> SearchLook:
        rid = action.receptacle_id
        sought = tuple(o.object_id for o in episode.wm.unseen)

        def found() -> bool:
            episode.observe()
            return episode.wm.object(action.object_id).status != "unseen"

        stop = None
        if self.algorithm1:
            memory = episode.current_perceiver.memory
            # the second chance (every candidate was seen empty, see candidates) looks for real:
            # stopping on line 24 there would end each of its searches at the first view
            empty_stop = self.stop_when_seen_empty and not self.seen_empty(episode, action.object_id, rid)

            def stop() -> bool:  # lines 18-19: the object is seen; line 24: or it cannot be there
                return action.object_id in memory.seen("object") or (
                    empty_stop and self.seen_empty(episode, action.object_id, rid))

        results, reached = search_receptacle(episode.ctx, rid, sought, found, stop=stop)
        return SearchLook(results, rid, rid, reached)


class UODMSearch(ReceptacleSearch):
    """Receptacles for an unseen object by its belief (prior from ``scorer``, UODM's by default).

    ``order="index"`` (``uodm-belief``, ``ours``): the index rule, expected unseen objects shown per metre
    (:func:`~mopor_maniskill.core.belief.search_index`): the object's posterior probability of
    each receptacle plus the other unseen objects' (one look serves them all), over the travel
    to it (geodesic from the agent, or the detour on the way to one of the nearest known objects
    when that is shorter) plus the look's own metres. ``node`` says what the planner sees:
    ``"probable"`` (default) the candidates by posterior probability, so the object's node sits
    at its most probable receptacle (the paper's predicted location) and the search the planner
    chooses goes to the index rule's best receptacle; ``"index"`` the candidates in index order
    (the node sits where the search would go). ``order="rank"``: the scorer's top rank first
    wherever it is (the goal receptacle last; with ``algorithm1=False`` the paper's search,
    registered as ``uodm``).
    """

    def __init__(self, scorer: ReceptacleScorer = uodm_scores, order: str = "index", algorithm1: bool = True,
                 belief: BeliefConfig | None = None, node: str = "probable"):
        if order not in ("index", "rank"):
            raise MethodError(f"UODMSearch order must be 'index' or 'rank', got {order!r}")
        if order == "index" and not algorithm1:
            raise MethodError("UODMSearch order 'index' needs the belief (algorithm1=True)")
        if node not in ("probable", "index"):
            raise MethodError(f"UODMSearch node must be 'probable' or 'index', got {node!r}")
        super().__init__(scorer, algorithm1, belief)
        self.order = order
        self.node = node
        self.goal_last = order == "rank"
        self._cost_key = None
        self._cost: dict[str, float] = {}

    def rank(self, episode, oid, left):
        if self.order == "rank":
            sc = self.scores.get(episode.wm.object(oid).label, {})
            return sorted(((r, sc.get(r, 0.0)) for r in left), key=lambda t: -t[1])
        if self.node == "probable":  # the planner's node: the most probable receptacle (the paper's P^VR)
            return self.by_probability(episode, oid, left)
        return self.by_index(episode, oid, left)

    def by_probability(self, episode, oid, left):
        """The candidates by posterior probability, the object's own goal receptacle last: the
        first is where the planner's node sits, and a node on its own goal receptacle would price
        the object's pick-place at almost nothing (the search goes by the index rule anyway)."""
        own = episode.wm.object(oid).location or self.prior(episode, oid)
        keep = set(left)
        own = own.without([r for r in own.probabilities if r not in keep])
        goal = episode.agent.goal_receptacle(oid)
        return sorted(((r, own.probability(r)) for r in left), key=lambda t: (t[0] == goal, -t[1], t[0]))

    def look(self, episode, action: Search) -> SearchLook:
        """With ``node="probable"`` the planner chose the object; where to look for it is the
        index rule's best receptacle among its candidates."""
        if self.order == "index" and self.node == "probable":
            left = [r for r, _ in self.candidates(episode, action.object_id)]
            best = self.by_index(episode, action.object_id, left)
            if best:
                action = Search(action.object_id, best[0][0])
        return super().look(episode, action)

    def by_index(self, episode, oid, left):
        wm = episode.wm
        beliefs = {o.object_id: o.location for o in wm.unseen
                   if o.location is not None and o.object_id not in episode.abandoned}
        own = wm.object(oid).location
        if own is None:
            own = self.prior(episode, oid)
        keep = set(left)
        beliefs[oid] = own.without([r for r in own.probabilities if r not in keep])
        idx = search_index(oid, beliefs, self.costs(episode), self.belief_config.shared_weight)
        ranked = sorted(((r, v) for r, v in idx.items() if r in keep), key=lambda t: (-t[1], t[0]))
        return ranked + [(r, 0.0) for r in left if r not in idx]

    def costs(self, episode) -> dict[str, float]:
        """Metres a search of each receptacle adds now (see the class docstring), per decision."""
        pose = episode.pose()
        key = (episode.outcome.n_steps, round(pose[0], 3), round(pose[1], 3))
        if key == self._cost_key:
            return self._cost
        cfg = self.belief_config
        geo = episode.geodesics
        agent = (pose[0], pose[1])
        recs = [r for r in episode.receptacles]
        rxy = np.array([[r.centroid[0], r.centroid[1]] for r in recs]).reshape(-1, 2)
        known = [o for o in episode.wm.visible if o.object_id not in episode.abandoned and o.current is not None]
        kxy = np.array([[o.current.centroid[0], o.current.centroid[1]] for o in known]).reshape(-1, 2)
        d = geo.distances_from(agent, np.concatenate([rxy, kxy])) if len(rxy) else np.zeros(0)
        d_ar, d_ak = d[:len(rxy)], d[len(rxy):]
        bad = ~np.isfinite(d_ar)  # a centre the map cannot snap: straight line, padded
        d_ar[bad] = 1.3 * np.hypot(rxy[bad, 0] - agent[0], rxy[bad, 1] - agent[1])
        travel = d_ar.copy()
        if cfg.on_the_way and len(kxy):
            for k in np.argsort(d_ak)[:cfg.on_the_way_objects]:
                if not np.isfinite(d_ak[k]):
                    continue
                d_rk = geo.distances_from(kxy[k], rxy)
                detour = d_ar + d_rk - d_ak[k]
                ok = np.isfinite(detour)
                travel[ok] = np.minimum(travel[ok], np.maximum(detour[ok], 0.0))
        self._cost = {r.receptacle_id: float(travel[i]) + (cfg.look_cost_articulated_m if r.articulated
                                                            else cfg.look_cost_open_m)
                      for i, r in enumerate(recs)}
        self._cost_key = key
        return self._cost


class RandomSearch(ReceptacleSearch):
    """One uniformly random order of all receptacles per object, drawn when first asked (the
    paper's Ours-RS); with ``algorithm1`` the receptacles seen empty are skipped."""

    def __init__(self, algorithm1: bool = True, belief: BeliefConfig | None = None):
        super().__init__(no_scores, algorithm1, belief)
        self.order: dict[str, list[str]] = {}
        self.rng: np.random.Generator | None = None

    def start(self, episode) -> None:
        self.rng = np.random.default_rng(episode.seed)
        super().start(episode)

    def rank(self, episode, oid, left):
        if self.rng is None:
            self.rng = np.random.default_rng(episode.seed)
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
    at least 0.75 m apart, in greedy-tour order from the agent (all as the agent knows them:
    ``episode.agent``'s room points and receptacle footprints, on its own map)."""
    agent = episode.agent
    pts = list(agent.room_centres.values())
    for rec in agent.models:
        pts.append(stand_candidates(rec, None, 0.8)[0][0])
    out: list[tuple[float, float]] = []
    for p in pts:
        app = episode.geodesics.approach(p, max_snap_m=0.6)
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
@functools.cache
def shared_uodm():
    """The shipped UODM, loaded once per process."""
    from mopor_maniskill.policies.uodm import UODM

    return UODM.load()


@functools.cache
def shared_prior():
    """The shipped object-blind receptacle prior (``policies/weights/uodm_prior.json``), loaded
    once per process."""
    from mopor_maniskill.policies.uodm.prior import ReceptaclePrior

    return ReceptaclePrior.load()


def prior_scores(episode, labels: Sequence[str]) -> dict[str, dict[str, float]]:
    """The object-blind receptacle prior's scores (each room-receptacle pair's mean relevance
    over Housekeep's training objects, the same for every object): ``ours-prior``'s scorer, what
    UODM's object-specific part is worth end to end."""
    return ranker_scores(shared_prior, episode, labels)


class PriorSearch(UODMSearch):
    """:class:`UODMSearch` with the object-blind prior as its scorer (``prior``: as ``uodm``,
    the top-ranked receptacle first; ``prior-belief``: as ``uodm-belief``)."""

    def __init__(self, **kwargs):
        kwargs.setdefault("scorer", prior_scores)
        super().__init__(**kwargs)


# ---------------------------------------------------------------------------- registry
_SEARCHERS: dict[str, Callable[[], SearchStrategy]] = {
    # Algorithm 1 in full, a belief per unseen object (the methods of Table 1)
    "uodm-belief": UODMSearch,
    "uodm-index-node": partial(UODMSearch, node="index"),
    "uodm-rank": partial(UODMSearch, order="rank"),
    "random-a1": RandomSearch,
    "prior-belief": PriorSearch,  # as uodm-belief
    # the searches as results/table1-seed53 ran them: looks to the end, no belief
    "uodm": partial(UODMSearch, order="rank", algorithm1=False),
    "random": partial(RandomSearch, algorithm1=False),
    "prior": partial(PriorSearch, order="rank", algorithm1=False),  # as uodm
    "frontier": FrontierSearch,
    "frontier-interleaved": partial(FrontierSearch, FrontierConfig(interleave=True)),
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


# ---------------------------------------------------------------------------- comparison methods
# not registered (Table 1 lists the paper's methods); name them as module:ATTRIBUTE to mopor eval
OURS_INDEX_NODE = Method("ours-index-node", "rgbd", "uodm-index-node", "dsg-cql",
                         "ours with the unseen objects' planner nodes at the index rule's receptacle")
OURS_RANK = Method("ours-rank", "rgbd", "uodm-rank", "dsg-cql",
                   "ours with UODM's top rank first (no index rule), Algorithm 1 lines 18-19 and 24")
OURS_V0 = Method("ours-v0", "rgbd", "uodm", "dsg-cql",
                 "ours as results/table1-seed53 ran it: UODM's top rank first, looks to the end, no belief")
OURS_RS_V0 = Method("ours-rs-v0", "rgbd", "random", "dsg-cql",
                    "ours-rs as results/table1-seed53 ran it: a random order, looks to the end, no belief")
OURS_GE_INTERLEAVED = Method("ours-ge-interleaved", "learned", "frontier-interleaved", "dsg-cql",
                             "ours-ge rearranging what comes into view before the next frontier "
                             "(the frontier exploration's first form)")
OURS_GE_TOUR = Method("ours-ge-tour", "rgbd", "coverage", "dsg-cql",
                      "ours-ge before the frontier exploration: a tour of room centres and a stand in front of "
                      "every receptacle, before any rearranging; never opens a receptacle")
