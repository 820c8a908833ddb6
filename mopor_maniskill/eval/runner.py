"""Algorithm 1 of the paper in ManiSkill: the one place that wires env, perception, policies and skills.

One episode, for one :class:`~mopor_maniskill.eval.methods.Method`:

1. **Goal state.** ``reset(phase="goal")``; the agent explores (every room, every receptacle,
   opening what opens: :func:`mopor_maniskill.skills.explore.explore`) and perception fuses
   the views into ``O`` (objects: label, centroid, box) and ``R`` (room|receptacle labels).
2. **Current state.** ``reset(phase="current")``; one egocentric view gives ``O^V``; every
   other object of ``O`` is unseen (``O^~V``).
3. **Loop** (:meth:`EpisodeRunner.decide` then :meth:`EpisodeRunner.execute`):
   candidate receptacles for each unseen object (UODM ranking, or random; ``coverage``
   instead explores first: a greedy tour of viewpoints while anything is unseen) → collision
   resolution with CEM buffers on ``M^R``
   (:func:`mopor_maniskill.policies.collision.resolve_collisions`) → the planner (DSG-CQL,
   greedy, or the full-knowledge oracle) picks one object → the skills pick-place it (to its
   goal or its buffer), or search for it (go to the receptacle, open it if articulated, look;
   pick-place if found, else drop that receptacle from its candidates). Objects seen on the
   way are discovered. Stops when every known object is done, or at the step limit, or when
   the base no longer moves (``STUCK_STEPS``); the last two are failures, their ``error`` says which.

What the planner sees comes from perception only (``gt``: simulator poses of what the camera
sees; ``rgbd``: boxes from depth). The skills localise the object they are told to pick
themselves (the named object's pose: the usual oracle-skill abstraction of task-planning
research); place targets are the perceived goal centroids (drawer goals are kept relative to
the drawer, as the goal-state map stores them). TTL counts the rearrangement phase only.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field, replace

import numpy as np

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.collision import CollisionResolution, ObjectFootprint, ResolvedGoal
from mopor_maniskill.core.episode import EpisodeSpec
from mopor_maniskill.core.navgrid import M2D, GeodesicDistance
from mopor_maniskill.core.planning import (
    Action,
    PickPlace,
    PlanningState,
    PlanningStateError,
    Search,
)
from mopor_maniskill.core.receptacle_grid import ReceptacleGrid
from mopor_maniskill.core.world_model import (
    ObjectEntry,
    WorldModel,
    planning_state_from_world_model,
)
from mopor_maniskill.perception import PerceptionConfig
from mopor_maniskill.perception.current import surfaces_of

from .methods import Method, get_method
from .task import EvalConfig

__all__ = ["Decision", "EpisodeOutcome", "EpisodeRunner", "StepRecord", "episode_row", "make_env", "run_episode"]


@dataclass(frozen=True)
class Decision:
    """One planning decision: what the planner saw and chose.

    ``candidates``: unseen object id → ranked ``(receptacle id, score)`` (UODM scores; 0 for
    random order). ``resolution``: collision resolution of the visible objects (swaps, blocked
    goals, CEM buffers).
    """

    state: PlanningState
    resolution: CollisionResolution | None
    candidates: dict[str, tuple[tuple[str, float], ...]]
    action: Action
    planning_s: float


@dataclass(frozen=True)
class StepRecord:
    """One executed high-level step (a pick-place, a buffer move, a search or a coverage look).

    ``reason`` says why a failed step failed; on a successful step it is empty, or a note on
    what was left undone (``"placed; left open (...)"``: the receptacle would not close again)."""

    index: int
    kind: str
    object_id: str
    target: str
    success: bool
    reason: str
    traversal_m: float
    found: tuple[str, ...] = ()
    searched_empty: tuple[str, ...] = ()
    path: tuple[tuple[float, float], ...] = ()


@dataclass
class EpisodeOutcome:
    """Everything a CSV row needs, plus the step trace."""

    success: bool = False
    num_misplaced: int = -1
    n_steps: int = 0
    n_search_attempts: int = 0
    n_unseen_start: int = 0
    n_unseen_found: int = 0
    traversal_m: float = 0.0
    exploration_m: float = 0.0
    perception_s: float = 0.0
    planning_s: float = 0.0
    skills_s: float = 0.0
    wall_s: float = 0.0
    error: str = ""
    goal_missed: tuple[str, ...] = ()
    """Episode objects the goal-state exploration never perceived (their goals stay unknown)."""
    steps: list[StepRecord] = field(default_factory=list)


STUCK_STEPS = 4
"""A run ends once this many high-level steps in a row failed with a drive that stopped short
while the base stayed within ``STUCK_M`` of where it was: a base caught on furniture does not
come free (seed 41 multi-20-po ep 14, ours-gt: wedged against a wardrobe at step 27, the next
63 steps moved it 0 m until the step limit)."""

STUCK_M = 0.02

CLEARED_GOAL_M = 0.3
"""An object given up after failed carries is tried again once another object is carried away
from within this distance of its goal (what blocked it may have been that object)."""

# ------------------------------------------------------------------------ shared policies
_UODM = None
_PLANNERS: dict[str, object] = {}


def _uodm():
    global _UODM
    if _UODM is None:
        from mopor_maniskill.policies.uodm import UODM

        _UODM = UODM.load()
    return _UODM


def _planner(name: str, spec: EpisodeSpec, metric, route_cost=None, buffers=None, buffer_fallback=None):
    from mopor_maniskill.policies.planner.registry import make_planner

    if name == "oracle":
        from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode

        mdp = mdp_from_episode(spec, metric, seed=0, buffers=buffers, buffer_fallback=buffer_fallback)
        return make_planner("oracle", mdp=mdp, route_cost=route_cost)
    if name not in _PLANNERS:  # stateless between episodes: load the network once per process
        _PLANNERS[name] = make_planner(name)
    return _PLANNERS[name]


class EpisodeRunner:
    """Runs one method on the episode loaded in ``env`` (a MoPOR-Rearrange-v1 env with
    ``control_mode="pd_base_pos"`` and ``obs_mode="rgb+depth+segmentation"``).

    Use :meth:`run`, or step through it: :meth:`explore_goal`, :meth:`observe_current`, then
    ``while not runner.finished: runner.execute(runner.decide())``.
    """

    def __init__(self, env, method: Method | str, config: EvalConfig | None = None, *, seed: int = 0):
        from mopor_maniskill.skills.primitives import Perceiver, SkillContext

        self.env = env
        self.u = env.unwrapped
        self.spec: EpisodeSpec = self.u.episode_spec
        self.method = get_method(method) if isinstance(method, str) else method
        self.config = config or EvalConfig()
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.grid = M2D.from_episode(self.spec)
        self.metric = GeodesicDistance(self.grid)
        noisy = self.method.perception == "rgbd"
        self.perception_config = PerceptionConfig(
            mode=self.method.perception, seed=self.seed,
            miss_rate=self.config.miss_rate if noisy else 0.0,
            confusion_rate=self.config.confusion_rate if noisy else 0.0)
        self._Perceiver = Perceiver
        self.goal_perceiver = Perceiver(self.perception_config, self.spec)
        self.ctx = SkillContext(env, grid=self.grid, perceivers=[self.goal_perceiver], record_trajectory=True)
        self._process = self.ctx.process
        self.ctx.process = self._timed_process
        self.outcome = EpisodeOutcome()
        self.wm: WorldModel | None = None
        self.current_perceiver = None
        self._scores: dict[str, dict[str, float]] = {}
        self._random_order: dict[str, list[str]] = {}
        self._tried: dict[str, set[str]] = {}
        self._unreached: set[tuple[str, str]] = set()  # (object, receptacle) searches whose drive stopped short once
        self._failed_carries: dict[str, int] = {}
        self._searched: set[str] = set()
        self._abandoned: set[str] = set()
        self._viewpoints: list[tuple[float, float]] = []
        self._next_view = 0
        self._floor = None
        self._in_buffer: set[str] = set()  # put in a buffer and not moved since: offer its goal next
        # the last carry home failed: not done, whatever a view says, until a carry succeeds (the
        # place skill measured it settled off the target, e.g. a bottle that toppled in a fridge,
        # while the perceived centre can still fall within the done radius of the perceived goal)
        self._missed_goal: set[str] = set()
        self._oracle_buffers: dict = {}  # the oracle's planned buffers (object id -> resolved goal)
        self._stalls = 0  # failed steps in a row that stopped short without moving the base
        self._stall_pose: tuple[float, float, float] | None = None
        self._stuck = ""  # why the run ended early: the base no longer moves

    # ------------------------------------------------------------------ timing
    def _timed_process(self, obs):
        t = time.perf_counter()
        try:
            return self._process(obs)
        finally:
            self.outcome.perception_s += time.perf_counter() - t

    def _fused(self, read):
        """A memory read (boxes are fitted lazily, on read: clustering, outlier removal), timed
        as perception."""
        t = time.perf_counter()
        try:
            return read()
        finally:
            self.outcome.perception_s += time.perf_counter() - t

    @property
    def step_limit(self) -> int:
        return int(self.config.max_steps_factor * len(self.spec.objects) + 10)

    # ------------------------------------------------------------------ phase 1 and 2
    def explore_goal(self):
        """Algorithm 1 line 1: explore the goal state; returns the exploration report."""
        from mopor_maniskill.skills.explore import explore

        self.env.reset(options={"phase": "goal"})
        self.ctx.last_obs = None
        rep = explore(self.ctx)
        self.outcome.exploration_m = rep.traversal_m
        mem = self.goal_perceiver.memory
        self.goal_objects = self._fused(mem.objects)
        self.receptacles = self._fused(mem.receptacles)
        seen = {o.object_id for o in self.goal_objects}
        self.outcome.goal_missed = tuple(o.id for o in self.spec.objects if o.id not in seen)
        if self.method.search == "oracle":
            self.goal_objects = self._with_missed_goals(self.goal_objects)
        return rep

    def _with_missed_goals(self, goal_objects):
        """The oracle knows every goal: objects the goal-state exploration never saw (seed 53
        multi-20-po ep 2: a marker beside a stapler on a desk) are added at their spec goal.
        Without them the oracle's plan, made from the spec, named objects its world model
        lacked. No other method can know them; their failed episodes name them (``run``)."""
        seen = {o.object_id for o in goal_objects}
        return tuple(goal_objects) + tuple(
            ObjectEntry(o.id, o.category, o.goal.position, Box3D(o.goal.position, o.size, o.goal.yaw))
            for o in self.spec.objects if o.id not in seen)

    def observe_current(self) -> WorldModel:
        """Algorithm 1 line 2: the shuffled state from the agent's first view."""
        from mopor_maniskill.skills.primitives import look

        self.env.reset(options={"phase": "current"})
        self.ctx.last_obs = None
        self.ctx.trajectory.clear()
        self.current_perceiver = self._Perceiver(self.perception_config, self.spec)
        self.ctx.perceivers = [self.current_perceiver]
        if hasattr(self.env, "active"):  # a FrameRecorder: film the rearrangement phase
            self.env.active = True
        look(self.ctx)
        pose = self._pose()
        wm = WorldModel.from_goal_state(pose, self.goal_objects, self.receptacles, occupancy=self.grid)
        if self.method.search == "oracle":  # full knowledge: every object's true box
            from mopor_maniskill.skills.scene import object_box

            known = {o.object_id for o in self.goal_objects}
            entries = [ObjectEntry(oid, wm.object(oid).label, b.center, b)
                       for oid in known for b in [object_box(self.env, oid)]]
            wm = wm.with_observations(entries, pose)
        else:
            wm = self._observe(wm)
        self.wm = wm
        self.outcome.n_unseen_start = len(wm.unseen)
        self._unseen_start = {o.object_id for o in wm.unseen}
        if self.method.search == "uodm" and wm.unseen:
            self._score_receptacles()
        if self.method.search == "coverage":
            self._viewpoints = self._coverage_viewpoints()
        return wm

    def _pose(self) -> tuple[float, float, float]:
        from mopor_maniskill.skills.motion import base_pose

        p = base_pose(self.env)
        return (float(p[0]), float(p[1]), float(p[2]))

    def _observe(self, wm: WorldModel) -> WorldModel:
        """Fold the current-phase memory into the world model (discoveries included)."""
        known = {o.object_id for o in wm.objects}
        entries = [e for e in self._fused(self.current_perceiver.memory.objects) if e.object_id in known]
        return self._unless_missed(wm.with_observations(entries, self._pose()))

    def _unless_missed(self, wm: WorldModel) -> WorldModel:
        if not any(o.status == "done" and o.object_id in self._missed_goal for o in wm.objects):
            return wm
        return replace(wm, objects=tuple(replace(o, status="visible")
                                         if o.status == "done" and o.object_id in self._missed_goal else o
                                         for o in wm.objects))

    # ------------------------------------------------------------------ candidates
    def _score_receptacles(self) -> None:
        from mopor_maniskill.policies.uodm import ReceptacleCandidate

        t = time.perf_counter()
        labels = sorted({self.wm.object(oid).label for oid in self._unseen_start})
        # the world model names rooms by id ("kitchen_0"); UODM reads the room *type*
        room_type = {room.id: room.type for room in self.spec.layout.rooms}
        cands = [ReceptacleCandidate(room_type.get(r.room, r.room), r.category, r.receptacle_id)
                 for r in self.receptacles]
        if cands:
            for label, ranked in zip(labels, _uodm().rank_receptacles_batch(labels, cands)):
                self._scores[label] = dict(ranked)
        self.outcome.planning_s += time.perf_counter() - t

    def _candidates(self, oid: str) -> tuple[tuple[str, float], ...]:
        """Ranked receptacles still worth searching for ``oid``."""
        left = [r.receptacle_id for r in self.receptacles
                if r.receptacle_id not in self._searched and r.receptacle_id not in self._tried.get(oid, set())]
        if not left:  # every receptacle tried once: a second pass over all but the explicit tries
            self._searched.clear()
            left = [r.receptacle_id for r in self.receptacles if r.receptacle_id not in self._tried.get(oid, set())]
        # its own goal receptacle last: the shuffle moved it away from there, and an object still
        # where it belongs needs no search (UODM scores the places objects are kept highest, so its
        # first guess was often the goal receptacle: seed 41 multi-10-po, 6 of the 80 unseen objects)
        goal = self.spec.object(oid).goal.receptacle_id
        if self.method.search == "uodm":
            sc = self._scores.get(self.wm.object(oid).label, {})
            return tuple(sorted(((r, sc.get(r, 0.0)) for r in left), key=lambda t: (t[0] == goal, -t[1])))
        order = self._random_order.setdefault(oid, list(self.rng.permutation([r.receptacle_id for r in self.receptacles])))
        return tuple(sorted(((r, 0.0) for r in order if r in left), key=lambda t: t[0] == goal))

    def _coverage_viewpoints(self) -> list[tuple[float, float]]:
        """Room centres, then a point in front of every receptacle (never opened), reachable only."""
        from mopor_maniskill.skills.scene import stand_candidates

        pts = [r.center for r in self.spec.layout.rooms]
        for rec in self.spec.receptacles:
            pts.append(stand_candidates(rec, None, 0.8)[0][0])
        out = []
        for p in pts:
            app = self.ctx.geodesics.approach(p, max_snap_m=0.6)
            if app.ok and all(math.dist(app.xy, q) > 0.75 for q in out):
                out.append((float(app.xy[0]), float(app.xy[1])))
        if not out:
            return out
        # visited as a greedy tour: always the nearest (geodesic) viewpoint not yet visited
        start = self._pose()[:2]
        order = greedy_tour(self.metric.precompute([start, *out]))
        return [out[k - 1] for k in order]

    def _view_anchor(self, k: int) -> str:
        xy = self._viewpoints[k]
        return min(self.receptacles, key=lambda r: math.dist(xy, r.centroid[:2])).receptacle_id

    # ------------------------------------------------------------------ decide
    @property
    def finished(self) -> bool:
        """Every object done or given up, the step limit reached, or the base stuck (``STUCK_STEPS``)."""
        if self.wm is None:
            return False
        if self.outcome.n_steps >= self.step_limit or self._stuck:
            return True
        if self.method.search == "coverage" and self._next_view >= len(self._viewpoints) and all(
                o.status == "unseen" or o.object_id in self._abandoned for o in self.wm.objects if o.status != "done"):
            return True  # nothing left to look at and nothing visible to move
        return all(o.status == "done" or o.object_id in self._abandoned for o in self.wm.objects)

    def _footprints(self) -> list[ObjectFootprint]:
        from mopor_maniskill.skills.scene import support_of

        out = []
        for o in self.wm.objects:
            if o.current is None or o.object_id in self._abandoned:
                continue
            g = self.spec.object(o.object_id).goal
            if o.status == "done":
                cur = (g.receptacle_id, g.surface_id)
            else:
                cur = support_of(self.env, o.object_id, position=o.current.centroid, z_tol_m=0.08) or ("floor", None)
            out.append(ObjectFootprint(o.object_id, o.current.box, o.goal.box, cur[0], g.receptacle_id,
                                       cur[1], g.surface_id))
        return out

    def _reachable(self, centres: np.ndarray) -> np.ndarray:
        from scipy.spatial import cKDTree

        from mopor_maniskill.skills.scene import REACH_M

        if self._floor is None:
            geo = self.ctx.geodesics
            rows, cols = np.nonzero(geo.labels == geo.main_component)
            self._floor = cKDTree(self.grid.cell_to_world(np.stack([rows, cols], axis=1)))
        d, _ = self._floor.query(np.asarray(centres, dtype=float).reshape(-1, 3)[:, :2])
        return d <= REACH_M - 0.3

    def _resolve(self) -> CollisionResolution | None:
        from mopor_maniskill.policies.collision import resolve_collisions

        fps = self._footprints()
        if not fps:
            return None
        grid = ReceptacleGrid.from_surfaces(surfaces_of(self.spec))
        keep = [o.goal.box for o in self.wm.objects if o.current is None]
        return resolve_collisions(fps, grid, reachable=self._reachable, keep_clear=keep, seed=self.seed)

    def decide(self) -> Decision:
        """Algorithm 1 lines 4-14: candidates, collision resolution, DSG, the planner's choice."""
        t = time.perf_counter()
        wm = self.wm
        cands: dict[str, tuple[tuple[str, float], ...]] = {}
        rec_pos = {r.receptacle_id: (r.centroid[0], r.centroid[1]) for r in self.receptacles}
        for o in wm.unseen:
            if o.object_id in self._abandoned:
                continue
            if self.method.search == "coverage":
                if self._next_view >= len(self._viewpoints):
                    self._abandoned.add(o.object_id)
                    continue
                # the world model only knows receptacles: the next viewpoint stands in as the
                # receptacle nearest to it, placed at the viewpoint (execute() goes there and looks)
                cands[o.object_id] = ((self._view_anchor(self._next_view), 0.0),)
            else:
                c = self._candidates(o.object_id)
                if not c:
                    self._abandoned.add(o.object_id)
                    continue
                cands[o.object_id] = c
        if self.method.search == "coverage" and self._next_view < len(self._viewpoints):
            rec_pos[self._view_anchor(self._next_view)] = self._viewpoints[self._next_view]
        wm = wm.with_candidates({oid: tuple(r for r, _ in c) for oid, c in cands.items()})
        res = self._resolve()
        keep = wm.objects
        if self._abandoned:
            keep = tuple(o for o in wm.objects if o.object_id not in self._abandoned)
        keep_wm = replace(wm, objects=keep)

        def state_with(skip: set[str]) -> PlanningState:
            buffers = {} if res is None else {
                r.object_id: (r.resolved_goal.position[0], r.resolved_goal.position[1])
                for r in res if r.is_buffer and r.object_id not in skip}
            return replace(planning_state_from_world_model(keep_wm, buffers, rec_pos), metric=self.metric)

        state = state_with(self._in_buffer)
        action = self._exploration_step(keep_wm)
        if action is None and not any(o.actionable for o in state.objects):
            # everything left is blocked: let buffered objects move on to new buffers, and if
            # that is not enough break the cycle by buffering the nearest blocked object
            self._in_buffer.clear()
            state = state_with(set())
            if not any(o.actionable for o in state.objects):
                blocked = [o for o in state.objects if o.blocked]
                if not blocked:
                    raise PlanningStateError("no valid action and no blocked object to move")
                o = min(blocked, key=lambda o: math.dist(o.source_position, state.agent_position))
                action = PickPlace(o.object_id, "buffer")
        if action is None:
            action = self._planner_for_episode(res).act(state)
        dt = time.perf_counter() - t
        self.outcome.planning_s += dt
        self._last_resolution = res
        return Decision(state, res, cands, action, dt)

    def _exploration_step(self, wm: WorldModel) -> Search | None:
        """``coverage`` search explores explicitly, before any rearrangement, as the paper's
        exploration baseline does (Ours-GE explores the apartment to find the P.O. objects, where
        the other methods interleave search and rearrangement): while an object is unseen and a
        viewpoint is left, the step is the next viewpoint of the tour; the planner picks nothing
        until then. ``None`` for the other search policies, or when exploration is over."""
        if self.method.search != "coverage" or self._next_view >= len(self._viewpoints):
            return None
        unseen = [o.object_id for o in wm.unseen if o.object_id not in self._abandoned]
        if not unseen:
            return None
        return Search(unseen[0], self._view_anchor(self._next_view))

    def _planner_for_episode(self, res: CollisionResolution | None = None):
        if not hasattr(self, "_planner"):
            if self.method.planner == "oracle":
                from mopor_maniskill.skills.scene import StandPointMetric

                # planned with the metres the skills drive (stand point to stand point), the
                # order then refined for the stands the skills really take one after another;
                # its buffers are the first resolution's, which the carries then use (a later
                # resolution, from another state, may put a buffer elsewhere than was planned)
                self._oracle_buffers = {r.object_id: r.resolved_goal for r in (res or ()) if r.is_buffer}
                stand_metric = StandPointMetric(self.spec, self.grid.geodesics, self.metric)
                start = (self.spec.agent_start.x, self.spec.agent_start.y)
                buffers = {oid: tuple(g.position[:2]) for oid, g in self._oracle_buffers.items()}
                self._planner = _OracleQueue(_planner("oracle", self.spec, stand_metric, buffers=buffers,
                                                      buffer_fallback=self._oracle_buffer_search,
                                                      route_cost=lambda legs: stand_metric.route_m(start, legs)))
            else:
                self._planner = _planner(self.method.planner, self.spec, self.metric)
            self._planner.reset(self.seed)
        return self._planner

    def _oracle_buffer_search(self, object_index: int, goal: np.ndarray, occupied: np.ndarray):
        """The oracle MDP's buffer for a swap member the first resolution left unbuffered: the
        spot the carry would find (:func:`~mopor_maniskill.skills.tidy.find_buffer` near the goal,
        clear of the buffers already promised), found once and kept in ``_oracle_buffers`` so the
        carry goes where the plan priced it. Without it both members of a pair could not be
        weighed on equal terms: the other one was priced at a ring point the skills never use.
        A ring point still stands in when no spot is free (the carry then searches again)."""
        from mopor_maniskill.policies.planner.mdp import RingBuffer
        from mopor_maniskill.skills.tidy import find_buffer

        oid = self.spec.objects[object_index].id
        if oid not in self._oracle_buffers:
            avoid = [Box3D(tuple(g.position), tuple(self.spec.object(b).size), g.yaw)
                     for b, g in self._oracle_buffers.items()]
            fb = find_buffer(self.ctx, oid, self.wm.object(oid).goal.centroid[:2], avoid=avoid)
            if fb is None:
                return RingBuffer()(object_index, goal, occupied)
            self._oracle_buffers[oid] = ResolvedGoal(tuple(float(v) for v in fb[2]), 0.0, fb[0], fb[1], "buffer")
        g = self._oracle_buffers[oid]
        return float(g.position[0]), float(g.position[1])

    # ------------------------------------------------------------------ execute
    def execute(self, decision: Decision) -> StepRecord:
        """Run the chosen action with the skills and update the world model."""
        t = time.perf_counter()
        p0 = self.outcome.perception_s
        a = decision.action
        if isinstance(a, Search):
            rec = self._search(a)
        else:
            rec = self._pick_place(a.object_id, a.target, decision.resolution)
        self.outcome.steps.append(rec)
        self.outcome.skills_s += time.perf_counter() - t - (self.outcome.perception_s - p0)
        self._note_stall(rec)
        return rec

    def _note_stall(self, rec: StepRecord) -> None:
        """Count the failed steps in a row whose drives stopped short (navigate's reason "stopped
        ... short of ..."), each after the first ending where the one before it ended
        (``STUCK_M``); at ``STUCK_STEPS`` the run is over, and its error names where the base is
        and what it touches."""
        pose = self._pose()
        still = self._stall_pose is not None and math.dist(pose[:2], self._stall_pose[:2]) <= STUCK_M
        self._stall_pose = pose
        if rec.success or "short of" not in rec.reason:
            self._stalls = 0
            return
        self._stalls = self._stalls + 1 if still else 1
        if self._stalls >= STUCK_STEPS and not self._stuck:
            touching = self.u.agent_contacts() if hasattr(self.u, "agent_contacts") else ()
            self._stuck = (f"base stuck at ({pose[0]:.2f}, {pose[1]:.2f}): {self._stalls} steps in a row "
                           f"stopped short without moving it (touching {list(touching)})")

    def _begin(self) -> int:
        return len(self.ctx.trajectory)

    def _path_since(self, k: int) -> tuple[tuple[float, float], ...]:
        return tuple((round(x, 3), round(y, 3)) for x, y, _ in self.ctx.trajectory[k:])

    def _place_target(self, oid: str) -> tuple[tuple[str, str], np.ndarray, float]:
        """Where to put ``oid`` at its goal: the perceived goal centroid, completed to the object's
        footprint where the goal views saw only part of it, resting on its goal surface."""
        o = self.spec.object(oid)
        rec = self.spec.receptacle(o.goal.receptacle_id)
        surf = rec.surface(o.goal.surface_id)
        dst = (o.goal.receptacle_id, o.goal.surface_id)
        if rec.articulated and surf.link != "body":  # drawer: the goal rides with the drawer
            return dst, self.u.goal_positions_now()[oid], o.goal.yaw
        cy, sy = abs(math.cos(o.goal.yaw)), abs(math.sin(o.goal.yaw))
        extent = (cy * o.size[0] + sy * o.size[1], sy * o.size[0] + cy * o.size[1])
        c = self.wm.object(oid).goal.completed_centroid(extent)
        z = surf.z + o.size[2] / 2
        return dst, np.array([c[0], c[1], z]), o.goal.yaw

    def _pick_place(self, oid: str, target: str, res: CollisionResolution | None, kind: str = "pick-place") -> StepRecord:
        from mopor_maniskill.skills.tidy import _carry, _Failed, _Run, find_buffer, stash

        k0 = self._begin()
        index = self.outcome.n_steps
        self.outcome.n_steps += 1
        run = _Run(self.ctx)
        reason = ""
        left_open = ""  # the object was put down, but its receptacle would not close again
        was = self.wm.object(oid).current
        if target == "buffer":
            rg = self._oracle_buffers.get(oid)
            if rg is None and res is not None:
                try:
                    rg = res[oid].resolved_goal if res[oid].is_buffer else None
                except KeyError:
                    rg = None
            if rg is not None:
                dst, xyz, yaw = (rg.receptacle_id, rg.surface_id), np.asarray(rg.position, float), rg.yaw
            else:
                fb = find_buffer(self.ctx, oid, self.wm.object(oid).goal.centroid[:2])
                if fb is None:
                    reason = f"no buffer for {oid}"
                else:
                    dst, xyz, yaw = (fb[0], fb[1]), np.asarray(fb[2], float), 0.0
            goal_fn = (lambda: xyz) if not reason else None
        else:
            dst, xyz, yaw = self._place_target(oid)
            drawer = self.spec.receptacle(dst[0]).articulated and \
                self.spec.receptacle(dst[0]).surface(dst[1]).link != "body"
            goal_fn = (lambda: self.u.goal_positions_now()[oid]) if drawer else (lambda: xyz)
        if not reason:
            try:
                left_open = _carry(run, oid, dst, goal_fn, yaw)
            except _Failed as exc:
                reason = str(exc)
        stashed = None  # where a failed carry put the object down, when on a free surface
        if reason and self.u.held_object == oid:
            stashed = stash(run, oid, self.wm.object(oid).goal.centroid[:2])
        travelled = float(sum(r.traversal_m for r in run.results))
        self.outcome.traversal_m += travelled
        if target == "buffer" and not reason:
            self._in_buffer.add(oid)
        else:
            self._in_buffer.discard(oid)
        self._failed_carries[oid] = self._failed_carries.get(oid, 0) + 1 if reason else 0
        if reason and target == "goal":
            self._missed_goal.add(oid)
        else:
            self._missed_goal.discard(oid)
        if reason and 0 < self.config.max_failed_carries <= self._failed_carries[oid]:
            self._abandoned.add(oid)
        if not reason and was is not None:
            self._retry_cleared_goals(was.centroid)
        if stashed is not None:
            found = self._after_move(oid, ok=True, placed_at=stashed, at_goal=False, placed_yaw=0.0)
        else:
            found = self._after_move(oid, ok=not reason, placed_at=None if reason else np.asarray(goal_fn(), float),
                                     at_goal=target == "goal", placed_yaw=yaw if not reason else 0.0)
        note = reason or (f"placed; left open ({left_open})" if left_open else "")
        return StepRecord(index, kind if target == "goal" else "buffer", oid, target, not reason, note,
                          travelled, found, (), self._path_since(k0))

    def _retry_cleared_goals(self, xyz, radius_m: float = CLEARED_GOAL_M) -> None:
        """An object was just carried away from ``xyz``: objects given up after failed carries
        whose goal lies within ``radius_m`` get another chance (seed 31 multi-10-po ep 11: a
        cereal box toppled three times over a marker hidden on its goal; the marker was found and
        moved next, but the box stayed given up)."""
        for a in sorted(self._abandoned):
            if self._failed_carries.get(a, 0) < max(self.config.max_failed_carries, 1):
                continue  # given up for another reason (not found)
            g = self.wm.object(a).goal.centroid
            if math.dist(g[:2], xyz[:2]) <= radius_m and abs(g[2] - xyz[2]) <= radius_m:
                self._abandoned.discard(a)
                self._failed_carries[a] = 0

    def _after_move(self, oid: str | None, ok: bool, placed_at=None, before: set[str] | None = None,
                    at_goal: bool = False, placed_yaw: float = 0.0) -> tuple[str, ...]:
        """Update the world model after a skill: the moved object where it was put, at the
        heading it was put down with (done when it was put at its goal: the place skill checks it
        settled within 5 cm of the target),
        discoveries (objects unseen in ``before``, default: unseen now, that are seen now)."""
        from mopor_maniskill.skills.primitives import look

        u = self.u
        if u.held_object is not None:  # a failed carry: put it down where it is
            p = u.object_positions()[u.held_object]
            u.detach(tuple(float(v) for v in p), 0.0)
            look(self.ctx)
        mem = self.current_perceiver.memory
        if before is None:
            before = {o.object_id for o in self.wm.objects if o.status == "unseen"}
        wm = self.wm
        if oid is not None:
            mem.forget("object", oid)
            o = wm.object(oid)
            if ok and placed_at is not None:
                size = self.spec.object(oid).size
                # the heading matters: an elongated object recorded across its true heading can
                # seem to overlap a neighbour's goal and re-open a swap that was just resolved
                box = Box3D(tuple(float(v) for v in placed_at), tuple(size), float(placed_yaw))
                entry = ObjectEntry(oid, o.label, box.center, box)
                wm = replace(wm, objects=tuple(replace(x, current=entry, status="done" if at_goal else "visible")
                                               if x.object_id == oid else x for x in wm.objects))
            else:  # where it ended up is what the next views say
                look(self.ctx)
                wm = replace(wm, objects=tuple(replace(x, current=None, status="unseen") if x.object_id == oid else x
                                               for x in wm.objects))
        seen = self._fused(mem.objects)
        others = [e for e in seen if e.object_id != oid and e.object_id in {x.object_id for x in wm.objects}]
        if oid is not None and not ok:
            others = [e for e in seen if e.object_id in {x.object_id for x in wm.objects}]
        wm = self._unless_missed(wm.with_observations(others, self._pose()))
        self.wm = wm
        found = tuple(sorted(before - {o.object_id for o in wm.objects if o.status == "unseen"}))
        found = tuple(f for f in found if f in self._unseen_start)
        self.outcome.n_unseen_found = len(self._unseen_start - {o.object_id for o in wm.objects if o.status == "unseen"})
        return found

    def _search(self, a: Search) -> StepRecord:
        from mopor_maniskill.skills.explore import (
            _groups,
            look_at_receptacle,
            look_from_sides,
            look_into,
        )
        from mopor_maniskill.skills.primitives import (
            _Tracker,
            close_receptacle,
            navigate,
            open_receptacle,
        )
        from mopor_maniskill.skills.scene import open_stand_distance

        k0 = self._begin()
        index = self.outcome.n_steps
        self.outcome.n_steps += 1
        self.outcome.n_search_attempts += 1
        sought = tuple(o.object_id for o in self.wm.unseen)
        before = set(sought)
        results = []
        coverage = self.method.search == "coverage"
        if coverage:  # go to the next viewpoint and look around
            from mopor_maniskill.skills import motion

            xy = self._viewpoints[self._next_view]
            self._next_view += 1
            results.append(navigate(self.ctx, xy, sought=sought))
            t = _Tracker(self.ctx)
            yaw0 = motion.base_pose(self.env)[2]
            for k in range(8):
                motion.turn_to(self.env, yaw0 + 2 * math.pi * k / 8, on_step=t.on_step)
                t.view()
            target = f"viewpoint {xy[0]:.2f},{xy[1]:.2f}"
        else:
            rid = a.receptacle_id
            target = rid
            rec = self.spec.receptacle(rid)
            if rec.articulated:
                nav = navigate(self.ctx, rid, sought=sought, distance_m=open_stand_distance(rec))
                results.append(nav)
                reached = nav.success
                if nav.success:
                    for group in _groups(rec):
                        results.append(open_receptacle(self.ctx, rid, joint=group, sought=sought))
                        results.extend(look_into(self.ctx, rec, group, sought=sought, sides=False))
                        self.wm = self._observe(self.wm)
                        hit = a.object_id in {o.object_id for o in self.wm.objects if o.status != "unseen"}
                        if not hit and any(j.name in group and j.kind == "revolute" for j in rec.joints):
                            # before calling it empty: from the sides, past whatever stands in front
                            results.extend(look_from_sides(self.ctx, rec, sought=sought))
                            self.wm = self._observe(self.wm)
                            hit = a.object_id in {o.object_id for o in self.wm.objects if o.status != "unseen"}
                        results.append(navigate(self.ctx, rid, distance_m=open_stand_distance(rec), sought=sought))
                        results.append(close_receptacle(self.ctx, rid, joint=group, sought=sought))
                        if hit:
                            break
            else:
                looks = look_at_receptacle(self.ctx, rec, sought=sought)
                results.extend(looks)
                reached = any(r.success for r in looks)
            self._count_try(a.object_id, rid, reached)
        travelled = float(sum(r.traversal_m for r in results))
        self.outcome.traversal_m += travelled
        found = self._after_move(None, ok=True, before=before)
        ok = all(r.success for r in results)
        hit = a.object_id in found or self.wm.object(a.object_id).status != "unseen"
        empty: tuple[str, ...] = ()
        # looked at (and into) it without the sought object, nor any other unseen one inside
        if not coverage and ok and not hit and not any(self._inside(o, a.receptacle_id) for o in found):
            self._searched.add(a.receptacle_id)
            empty = (a.receptacle_id,)
        tries = len(self._tried.get(a.object_id, ()))
        limit = self.config.max_searches_per_object or len(self.receptacles)
        if not hit and tries >= limit:
            self._abandoned.add(a.object_id)
        reason = "" if ok else "; ".join(r.reason for r in results if not r.success)[:300]
        return StepRecord(index, "search", a.object_id, target, ok, reason, travelled, found, empty,
                          self._path_since(k0))

    def _count_try(self, oid: str, rid: str, reached: bool) -> None:
        """Count a search of ``rid`` for ``oid`` as tried, unless its drive stopped short of every
        stand for the first time: that receptacle was not looked at, and one more search of it
        is allowed before it is struck off for the object (a tried receptacle is never offered
        again for that object, not even in the second pass over all receptacles)."""
        if not reached and (oid, rid) not in self._unreached:
            self._unreached.add((oid, rid))
            return
        self._tried.setdefault(oid, set()).add(rid)

    def _inside(self, oid: str, rid: str) -> bool:
        from mopor_maniskill.skills.primitives import receptacle_contains

        o = self.wm.object(oid)
        return o.current is not None and receptacle_contains(self.spec.receptacle(rid), o.current.centroid)

    # ------------------------------------------------------------------ whole episode
    def run(self) -> EpisodeOutcome:
        """Explore, observe, loop; the outcome carries the env's success verdict at the end."""
        t0 = time.perf_counter()
        p0, q0 = self.outcome.perception_s, self.outcome.planning_s
        try:
            self.explore_goal()
            self.observe_current()
            while not self.finished:
                self.execute(self.decide())
            if self._stuck and not self._all_done():
                self.outcome.error = self._stuck
            elif self.outcome.n_steps >= self.step_limit and not self._all_done():
                self.outcome.error = f"step limit {self.step_limit} reached"
            elif self._abandoned:
                self.outcome.error = f"gave up on {sorted(self._abandoned)}"
        except Exception as exc:  # noqa: BLE001  (a crash is a recorded failure; the run goes on)
            self.outcome.error = f"{type(exc).__name__}: {exc} | {_where(exc)}"
        info = self.u.evaluate()
        self.outcome.success = bool(info["success"][0]) and not self.outcome.error.startswith(("step limit",))
        self.outcome.num_misplaced = int(info["num_misplaced"][0])
        if not self.outcome.success and not self.outcome.error:
            self.outcome.error = f"{self.outcome.num_misplaced} objects not at their goal"
        if not self.outcome.success and self.outcome.goal_missed and self.method.search != "oracle":
            self.outcome.error += f"; goal-state exploration missed {list(self.outcome.goal_missed)}"
        self.outcome.wall_s = time.perf_counter() - t0
        # skills: everything that is neither perception nor planning (motion, joints, physics, rendering)
        self.outcome.skills_s = self.outcome.wall_s - (self.outcome.perception_s - p0) - (self.outcome.planning_s - q0)
        return self.outcome

    def _all_done(self) -> bool:
        return self.wm is not None and all(o.status == "done" for o in self.wm.objects)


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


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    return " < ".join(f"{f.filename.rsplit('/', 1)[-1]}:{f.lineno}" for f in tb[-3:][::-1])


class _OracleQueue:
    """The oracle's optimal order, executed against the runtime state.

    Objects already done are dropped. An entry whose plan and runtime disagree (the plan sends
    an object home, but the runtime collision check still finds its goal taken) waits while the
    next entry that fits goes first: buffering it instead would add a leg the plan never paid
    for. A buffer entry goes when planned, even where the runtime check calls the object blocked:
    a buffer needs no free goal, and the plan knows the true boxes where the world model may
    not (a goal inside a drawer is recorded where the open drawer showed it, so a swap through
    that drawer looks like a one-way block). When no entry fits, the first actionable one goes
    as the runtime says, then nearest-first.
    """

    name = "oracle"

    def __init__(self, oracle):
        self.oracle = oracle

    def reset(self, seed=None):
        self.oracle.reset(seed)
        from mopor_maniskill.policies.planner.baselines import NearestPlanner

        self.queue = list(self.oracle.plan)
        self.fallback = NearestPlanner()

    def act(self, state: PlanningState) -> Action:
        ids = {o.object_id for o in state.objects}
        self.queue = [a for a in self.queue if a.object_id in ids and not state.object(a.object_id).done]
        for k, a in enumerate(self.queue):
            o = state.object(a.object_id)
            if a.target == "buffer" and not o.unseen:
                self.queue.pop(k)
                return PickPlace(a.object_id, "buffer")
            if not o.actionable:
                continue
            action = state.action_for(a.object_id)
            if isinstance(action, PickPlace) and action.target == a.target:
                self.queue.pop(k)
                return action
        for k, a in enumerate(self.queue):
            if state.object(a.object_id).actionable:
                self.queue.pop(k)
                return state.action_for(a.object_id)
        return self.fallback.act(state)


def run_episode(env, method: Method | str, config: EvalConfig | None = None, seed: int = 0) -> EpisodeOutcome:
    """Run one method on the episode loaded in ``env``; see :class:`EpisodeRunner`."""
    return EpisodeRunner(env, method, config, seed=seed).run()


def make_env(spec: EpisodeSpec, config: EvalConfig, video: bool = False):
    """The env the runner expects, for ``spec``; with ``video`` wrapped in a FrameRecorder."""
    import gymnasium as gym

    import mopor_maniskill  # noqa: F401  (registers the env)

    kw = {"render_mode": "rgb_array", "human_render_camera_configs": {"width": 320, "height": 320}} if video else {}
    env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                   control_mode="pd_base_pos", camera_width=config.camera, camera_height=config.camera,
                   asset_tier=config.asset_tier, **kw)
    if video:
        from .video import FrameRecorder

        env = FrameRecorder(env)
    return env


def run_episode_task(task) -> EpisodeRow:  # noqa: F821  (imported lazily below)
    """:func:`mopor_maniskill.eval.task.run_task`'s body: never raises for a failing episode."""
    import torch

    torch.set_num_threads(max(1, task.config.torch_threads))
    t0 = time.perf_counter()
    spec = None
    out = EpisodeOutcome()
    env = None
    try:
        if task.episode is not None:
            spec = EpisodeSpec.from_dict(task.episode)
        else:
            from mopor_maniskill.benchmark.generator import generate_episode

            spec = generate_episode(task.split, task.seed, task.index)
        video = bool(task.config.video_dir)
        env = make_env(spec, task.config, video)
        env.reset()
        out = EpisodeRunner(env, task.method, task.config, seed=task.seed * 1000 + task.index).run()
        if video:
            env.write(task.config.video_dir, f"{spec.episode_id}_{task.method}")
    except Exception as exc:  # noqa: BLE001  (an env that fails to build or reset: a recorded failure too)
        out.error = f"{type(exc).__name__}: {exc} | {_where(exc)}"
        out.success = False
    finally:
        if env is not None:
            env.close()
    return episode_row(task, spec, out, time.perf_counter() - t0)


def episode_row(task, spec: EpisodeSpec | None, out: EpisodeOutcome, wall_s: float):
    """The :class:`~mopor_maniskill.eval.rows.EpisodeRow` (``episodes.csv`` row) of an outcome of ``task`` on ``spec`` (None: generation failed)."""
    from mopor_maniskill.core.metrics import eod, srn, ttl

    from .rows import EpisodeRow
    from .task import config_hash

    tags = spec.tags if spec is not None else None
    n = len(spec.objects) if spec is not None else 0
    return EpisodeRow(
        episode_id=spec.episode_id if spec is not None else "", split=task.split, method=task.method,
        seed=int(task.seed), episode_index=int(task.index), n_objects=n,
        n_visible=tags.n_visible if tags else 0, n_po=tags.n_po if tags else 0, n_fo=tags.n_fo if tags else 0,
        n_swap_pairs=tags.n_swap_pairs if tags else 0, success=bool(out.success), n_steps=out.n_steps,
        n_search_attempts=out.n_search_attempts, n_unseen_found=out.n_unseen_found,
        srn=srn(out.success, n, out.n_steps), eod=eod(out.n_unseen_start, out.n_search_attempts),
        ttl_m=ttl(out.success, out.traversal_m), traversal_m=out.traversal_m, oracle_ttl_m=math.nan,
        exploration_m=out.exploration_m, perception_s=out.perception_s, planning_s=out.planning_s,
        skills_s=out.skills_s, wall_s=float(wall_s), error=out.error,
        config_hash=config_hash(task.config), git_sha=task.git_sha)
