"""Algorithm 1 of the paper in ManiSkill: the one place that wires env, perception, policies and skills.

:class:`EpisodeRunner` runs one :class:`~mopor_maniskill.eval.methods.Method` on the episode
loaded in a MoPOR-Rearrange-v1 env. Its loop, with the lines of the paper's Algorithm 1:

- line 1, :meth:`~EpisodeRunner.explore_goal`: the agent explores the goal state (every room,
  every receptacle, opening what opens) and perception fuses the views into the objects ``O``
  and the receptacles ``R``;
- line 2, :meth:`~EpisodeRunner.observe_current`: one egocentric view of the shuffled state
  gives the visible objects; every other object of ``O`` is unseen;
- line 3, :meth:`~EpisodeRunner.run`: ``while not finished: execute(decide())``;
- lines 4-14, :meth:`~EpisodeRunner.decide`: candidate receptacles for each unseen object (4:
  the method's :mod:`search strategy <.searchers>`), collision resolution with CEM buffers
  (5-12: :class:`~.resolution.KnownCollisions`), the DSG state (13) and the planner's choice
  of one object (14);
- lines 15-25, :meth:`~EpisodeRunner.execute`: the skills pick-place it (15-16, to its goal or
  its buffer: :func:`mopor_maniskill.skills.carry.carry`) or search for it (17-23: the
  strategy's look, which ends at the first view that shows the object (18-19), then a
  pick-place once it is found); receptacles seen empty leave the candidates (24) and the world
  model takes in every object seen on the way and, for each unseen object, the evidence of
  every view in its belief (25).

The loop stops when every known object is done or given up, at the step limit, or when the
base no longer moves (:class:`~.ledgers.StallDetector`); the last two are failures, and the
row's ``error`` names each failure by its :class:`~mopor_maniskill.core.status.EpisodeFailure`
code. What the planner sees comes from perception only (``gt``: simulator poses of what the
camera sees; ``rgbd``: boxes from depth). The agent side works from an
:class:`~mopor_maniskill.core.agent_episode.AgentEpisode` (with ``EvalConfig.maps="perceived"``
its maps are its own: ``M^2D`` from the exploration's depth, ``R``'s surfaces fitted to the
perceived boxes, supports from perceived boxes); every read of the spec goes through
:mod:`.privileged` (harness, oracle, controllers, privileged maps). The skills localise the
object they are told to pick themselves (the usual oracle-skill abstraction of task-planning
research); place targets are the perceived goal centroids, completed by the place controller
(drawer goals are kept relative to the drawer). TTL counts the rearrangement phase only. See
docs/design.md, Evaluation and "Agent side and skills".
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from mopor_maniskill.core.agent_episode import AgentEpisode
from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.collision import CollisionResolution
from mopor_maniskill.core.navgrid import GeodesicDistance, Geodesics
from mopor_maniskill.core.planning import PickPlace, PlanningState, PlanningStateError, Search
from mopor_maniskill.core.stand_points import StandPointMetric
from mopor_maniskill.core.status import EpisodeFailure, SkillStatus
from mopor_maniskill.core.world_model import (
    ObjectEntry,
    WorldModel,
    planning_state_from_world_model,
    with_felt,
)
from mopor_maniskill.perception import PerceptionConfig
from mopor_maniskill.perception.floor_map import FloorEvidence
from mopor_maniskill.perception.receptacle_model import agent_episode_from_perception
from mopor_maniskill.policies.planner.registry import make_planner
from mopor_maniskill.skills.carry import CarryFailed, SkillRun, carry, find_buffer, stash
from mopor_maniskill.skills.coverage import SurfaceCoverage
from mopor_maniskill.skills.explore import explore
from mopor_maniskill.skills.motion import base_pose
from mopor_maniskill.skills.primitives import Perceiver, SkillContext, look

from . import privileged
from .config import EvalConfig
from .ledgers import CarryLedger, SearchLedger, StallDetector, not_done_while_missed
from .methods import Method, get_method, load_object
from .oracle_queue import oracle_planner
from .records import Decision, EpisodeOutcome, StepRecord
from .resolution import KnownCollisions
from .searchers import make_searcher
from .strangers import Strangers
from .video import FrameRecorder

__all__ = ["EPISODE_PLANNERS", "EpisodeRunner", "where", "with_missed_goals"]

with_missed_goals = privileged.with_missed_goals  # where it lived before .privileged

_SHARED_PLANNERS: dict[str, object] = {}

EPISODE_PLANNERS: dict[str, Callable[..., object]] = {"oracle": oracle_planner}
"""Planners built for each episode from the runner and the first collision resolution (the
oracle plans from the episode spec, :mod:`.oracle_queue`); every other name is a registry planner, shared by the
episodes of a process (stateless between episodes: the network is loaded once)."""


class EpisodeRunner:
    """Runs one method on the episode loaded in ``env`` (a MoPOR-Rearrange-v1 env with
    ``control_mode="pd_base_pos"`` and ``obs_mode="rgb+depth+segmentation"``).

    Use :meth:`run`, or step through it: :meth:`explore_goal`, :meth:`observe_current`, then
    ``while not runner.finished: runner.execute(runner.decide())``.
    """

    def __init__(self, env, method: Method | str, config: EvalConfig | None = None, *, seed: int = 0):
        self.env = env
        self.u = env.unwrapped
        self.method = get_method(method) if isinstance(method, str) else method
        self.config = config or EvalConfig()
        self.seed = int(seed)
        self._perceived_maps = self.config.maps == "perceived"
        truth = self.u.episode_spec  # read only through .privileged (docs/design.md, "Agent side and skills")
        self._step_limit = privileged.step_limit(truth, self.config)
        noisy = self.method.perception == "rgbd"
        self.perception_config = PerceptionConfig(
            mode=self.method.perception, seed=self.seed,
            miss_rate=self.config.miss_rate if noisy else 0.0,
            confusion_rate=self.config.confusion_rate if noisy else 0.0)
        self.goal_perceiver = Perceiver(self.perception_config, truth, env,
                                        floor=FloorEvidence() if self._perceived_maps else None)
        # the skills (the robot's controllers) drive on the spec's map; the agent plans on its own
        self.ctx = SkillContext(env, perceivers=[self.goal_perceiver], record_trajectory=True,
                                navigation=self.config.navigation)
        self.skill_metric = GeodesicDistance(self.ctx.grid)
        """Metres between points as the skills drive them (the oracle plans with it)."""
        self.agent: AgentEpisode | None = None
        """The episode as the agent knows it, from :meth:`explore_goal` on."""
        self.metric = self.skill_metric
        """The agent's metric, from :meth:`explore_goal` on: geodesics on its ``M^2D`` (the skills'
        map with privileged maps) between the stand points of its receptacle models (the base
        reaches an object from beside its receptacle, as the skills do)."""
        self.search = make_searcher(self.method.search)
        self.searches = SearchLedger()
        self.carries = CarryLedger(self.config.max_failed_carries)
        self.stall = StallDetector()
        self.collisions: KnownCollisions | None = None
        self.abandoned: set[str] = set()
        self.strangers = Strangers()  # current-state objects the goal state never showed
        self.felt: dict[str, tuple[ObjectEntry, Box3D, str]] = {}
        """Occupants a failed place named: occupant id -> (its entry at the target, the target's
        box, the object that was carried there); kept until the occupant is moved or the carried
        object is placed at its goal."""
        self.planned_buffers: dict = {}  # buffers an episode planner promised (object id -> ResolvedGoal)
        self.failed_buffers: list[Box3D] = []
        """Buffer spots where a carried object did not settle (``PLACE_OFF_TARGET``), as the
        object's box there: later buffers keep clear of them. A buffer of a seeded state is the
        same every time it is asked for, so without them the same spot was tried until the carry
        was abandoned (a pillow on a sofa, multi-10-po seed 1313 episode 5)."""
        self.outcome = EpisodeOutcome()
        self.wm: WorldModel | None = None
        self.current_perceiver: Perceiver | None = None
        self._planner = None
        self._fused_s = 0.0  # perception time spent reading the fused memories
        self.stuck = ""  # why the run ended early: the base no longer moves

    @property
    def step_limit(self) -> int:
        return self._step_limit

    @property
    def geodesics(self) -> Geodesics:
        """Geodesics on the agent's ``M^2D``."""
        return self.ctx.geodesics if self.agent is None else self.agent.occupancy.geodesics

    def pose(self) -> tuple[float, float, float]:
        p = base_pose(self.env)
        return (float(p[0]), float(p[1]), float(p[2]))

    def _fused(self, read):
        """A memory read (boxes are fitted lazily, on read: clustering, outlier removal), timed
        as perception."""
        t = time.perf_counter()
        try:
            return read()
        finally:
            self._fused_s += time.perf_counter() - t

    # ------------------------------------------------------------------ lines 1 and 2
    def explore_goal(self):
        """Algorithm 1 line 1: explore the goal state; returns the exploration report."""
        self.env.reset(options={"phase": "goal"})
        self.ctx.last_obs = None
        rep = explore(self.ctx)
        self.outcome.exploration_m = rep.traversal_m
        mem = self.goal_perceiver.memory
        self.goal_objects = self._fused(mem.objects)
        self.receptacles = self._fused(mem.receptacles)
        truth = self.u.episode_spec
        self.outcome.goal_missed = privileged.missed_goals(truth, self.goal_objects)
        if self.search.full_knowledge:  # every goal, also those the exploration missed
            self.goal_objects = privileged.with_missed_goals(truth, self.goal_objects)
        if self._perceived_maps:
            self.goal_perceiver.floor.add_path(self.ctx.trajectory)  # the floor its base drove over
            ident = privileged.identity(truth)
            self.agent = self._fused(lambda: agent_episode_from_perception(
                *ident, self.goal_objects, self.receptacles, self.goal_perceiver.floor))
            self.metric = StandPointMetric(self.agent.models, self.agent.occupancy.geodesics,
                                           GeodesicDistance(self.agent.occupancy))
            support = self._perceived_support
        else:
            self.agent = privileged.agent_episode_from_spec(truth, self.ctx, self.goal_objects, self.receptacles)
            self.metric = StandPointMetric(self.agent.models, self.ctx.geodesics, self.skill_metric)
            support = privileged.sim_support(self.env)
        self.collisions = KnownCollisions(self.agent, self.seed, support)
        return rep

    def _perceived_support(self, oid: str, entry: ObjectEntry) -> tuple[str, str] | None:
        return self.agent.support(entry.box)

    def observe_current(self) -> WorldModel:
        """Algorithm 1 line 2: the shuffled state from the agent's first view."""
        self.env.reset(options={"phase": "current"})
        self.ctx.last_obs = None
        self.ctx.trajectory.clear()
        self.current_perceiver = Perceiver(self.perception_config, self.u.episode_spec, self.env)
        self.ctx.perceivers = [self.current_perceiver]
        if isinstance(self.env, FrameRecorder):  # film the rearrangement phase
            self.env.active = True
        if getattr(self.search, "algorithm1", False):  # every view of the current state measures what it showed
            self.ctx.coverage = SurfaceCoverage(self.env, getattr(self.search, "belief_config", None))
        look(self.ctx)
        pose = self.pose()
        wm = WorldModel.from_goal_state(pose, self.goal_objects, self.receptacles, occupancy=self.agent.occupancy)
        if self.search.full_knowledge:  # every object's true box
            self.wm = wm.with_observations(privileged.full_knowledge_entries(self.env, wm, self.goal_objects), pose)
        else:
            self.wm = wm
            self.observe()
        self.outcome.unseen_start = frozenset(o.object_id for o in self.wm.unseen)
        self.search.start(self)
        return self.wm

    def observe(self) -> WorldModel:
        """Fold the current-phase memory into the world model (discoveries included)."""
        known = {o.object_id for o in self.wm.objects}
        seen = self._fused(self.current_perceiver.memory.objects)
        self.strangers.note(seen, known)
        entries = [e for e in seen if e.object_id in known]
        self.wm = not_done_while_missed(self.wm.with_observations(entries, self.pose()), self.carries.missed_goal)
        return self.wm

    # ------------------------------------------------------------------ lines 3-14 (3: finished)
    @property
    def finished(self) -> bool:
        """Every object done or given up, the step limit reached, or the base stuck."""
        if self.wm is None:
            return False
        if self.outcome.n_steps >= self.step_limit or self.stall.stuck:
            return True
        left = [o for o in self.wm.objects if o.status != "done"]
        if self.search.exhausted(self) and all(o.status == "unseen" or o.object_id in self.abandoned for o in left):
            return True  # nothing left to look at and nothing visible to move
        return all(o.object_id in self.abandoned for o in left)

    def decide(self) -> Decision:
        """Algorithm 1 lines 4-14: candidates, collision resolution, DSG, the planner's choice."""
        t = time.perf_counter()
        update = getattr(self.search, "update", None)
        if update is not None:  # line 25 for the beliefs: Bayes on every view since the last decision
            update(self)
        cands: dict[str, tuple[tuple[str, float], ...]] = {}
        for o in self.wm.unseen:
            if o.object_id in self.abandoned:
                continue
            c = self.search.candidates(self, o.object_id)
            if not c:  # nowhere left to look
                self.abandoned.add(o.object_id)
                continue
            cands[o.object_id] = c
        rec_pos = self.search.receptacle_positions(
            self, {r.receptacle_id: (r.centroid[0], r.centroid[1]) for r in self.receptacles})
        wm = self.wm.with_candidates({oid: tuple(r for r, _ in c) for oid, c in cands.items()})
        res = self.collisions.resolve(self.wm, self.abandoned, self.strangers.boxes() + self.failed_buffers)
        wm = replace(wm, objects=tuple(o for o in wm.objects if o.object_id not in self.abandoned))

        def state_with(skip: set[str]) -> PlanningState:
            buffers = {} if res is None else {
                r.object_id: (r.resolved_goal.position[0], r.resolved_goal.position[1])
                for r in res if r.is_buffer and r.object_id not in skip}
            return replace(planning_state_from_world_model(wm, buffers, rec_pos), metric=self.metric)

        state = state_with(self.carries.in_buffer)
        action = None
        blocker = self.strangers.blocking(wm)
        if blocker is not None:  # a stranger on a known goal: move it off first (once)
            action = PickPlace(blocker, "buffer")
        if action is None:
            action = self.search.exploration_step(self, [o.object_id for o in wm.unseen])
        if action is None and not any(o.actionable for o in state.objects):
            # everything left is blocked: let buffered objects move on to new buffers, and if
            # that is not enough break the cycle by buffering the nearest blocked object
            self.carries.in_buffer.clear()
            state = state_with(set())
            if not any(o.actionable for o in state.objects):
                blocked = [o for o in state.objects if o.blocked]
                if not blocked:
                    raise PlanningStateError("no valid action and no blocked object to move")
                o = min(blocked, key=lambda o: math.dist(o.source_position, state.agent_position))
                action = PickPlace(o.object_id, "buffer")
        if action is None:
            action = self.planner(res).act(state)
        dt = time.perf_counter() - t
        self.outcome.planning_s += dt
        return Decision(state, res, cands, action, dt)

    def planner(self, resolution: CollisionResolution | None = None):
        """The method's planner for this episode, built (and reset) on first use."""
        if self._planner is None:
            name = self.method.planner
            if name in EPISODE_PLANNERS:
                self._planner = EPISODE_PLANNERS[name](self, resolution)
            elif ":" in name:  # a user's planner class, one per episode
                self._planner = load_object(name)()
            else:
                if name not in _SHARED_PLANNERS:
                    _SHARED_PLANNERS[name] = make_planner(name)
                self._planner = _SHARED_PLANNERS[name]
            self._planner.reset(self.seed)
        return self._planner

    # ------------------------------------------------------------------ lines 15-25
    def execute(self, decision: Decision) -> StepRecord:
        """Algorithm 1 lines 15-25: run the chosen action with the skills, update the world model."""
        a = decision.action
        index = self.outcome.n_steps
        k0 = len(self.ctx.trajectory)
        try:
            if isinstance(a, Search):
                step = self._search(index, a)
            elif a.object_id in self.strangers.seen:
                step = self._clear_stranger(index, a.object_id)
            else:
                step = self._carry(index, a.object_id, a.target, decision.resolution)
        except Exception:
            # the step counts (and a search counts as one) though it crashed; the run records the crash
            self.outcome.steps.append(StepRecord(index, "search" if isinstance(a, Search) else "pick-place",
                                                 a.object_id, a.receptacle_id if isinstance(a, Search) else a.target,
                                                 False, "crashed", 0.0))
            raise
        step = replace(step, path=tuple((round(x, 3), round(y, 3)) for x, y, _ in self.ctx.trajectory[k0:]))
        self.outcome.steps.append(step)
        if self.stall.note(step, self.pose()):
            pose = self.pose()
            self.stuck = (f"base stuck at ({pose[0]:.2f}, {pose[1]:.2f}): {self.stall.stalls} steps in a row "
                          f"stopped short without moving it (touching {list(self.u.agent_contacts())})")
        return step

    def _search(self, index: int, a: Search) -> StepRecord:
        before = {o.object_id for o in self.wm.unseen}
        look_ = self.search.look(self, a)
        if look_.receptacle is not None:
            self.searches.count_try(a.object_id, look_.receptacle, look_.reached)
        travelled = float(sum(r.traversal_m for r in look_.results))
        found, lost = self._after_move(None, ok=True, before=before)
        ok = all(r.success for r in look_.results)
        hit = a.object_id in found or self.wm.object(a.object_id).status != "unseen"
        empty: tuple[str, ...] = ()
        if getattr(self.search, "algorithm1", False):
            # line 24: what the views showed empty (the strategy drops it per object, by coverage)
            empty = tuple(sorted({r for x in look_.results for r in x.seen_empty_receptacles}))
        elif look_.receptacle is not None and ok and not hit and \
                not any(self._inside(o, look_.receptacle) for o in found):
            # looked at (and into) it without the sought object, nor any other unseen one inside
            self.searches.mark_empty(look_.receptacle)
            empty = (look_.receptacle,)
        limit = self.config.max_searches_per_object or len(self.receptacles)
        if not hit and self.searches.tries(a.object_id) >= limit:
            self.abandoned.add(a.object_id)
        failed = [r for r in look_.results if not r.success]
        reason = "; ".join(r.reason for r in failed)[:300]
        return StepRecord(index, "search", a.object_id, look_.target, ok, reason, travelled, found, empty,
                          failures=tuple(r.status for r in failed), lost=lost, attempts=look_.attempts)

    def _inside(self, oid: str, rid: str) -> bool:
        o = self.wm.object(oid)
        return o.current is not None and self.agent.contains(rid, o.current.centroid)

    def _place_target(self, oid: str) -> tuple[tuple[str, str], Callable[[], np.ndarray], float]:
        """Where to put ``oid`` at its goal (destination, target function, yaw): the agent's
        perceived goal, as the place controller completes it (:func:`.privileged.place_target`)."""
        return privileged.place_target(self.ctx, oid, self.wm.object(oid).goal)

    def _placed_box(self, oid: str, at, yaw: float) -> Box3D:
        """The box the agent records for an object it just put down at ``at`` with heading ``yaw``:
        with privileged maps the controller's (true size); with perceived maps its perceived goal
        box moved there and turned by the heading's difference from the goal's."""
        if not self._perceived_maps:
            return privileged.placed_box(self.ctx, oid, at, yaw)
        goal = self.wm.object(oid).goal.box
        turn = float(yaw) - self._place_target(oid)[2]
        return Box3D(tuple(float(v) for v in at), goal.size, goal.yaw + turn)

    def _buffer_target(self, oid: str, res: CollisionResolution | None):
        """(destination, target function, yaw) of ``oid``'s buffer, or None when there is none:
        the one an episode planner promised, else the resolution's CEM buffer, else a free spot
        near its goal."""
        rg = self.planned_buffers.get(oid)
        if rg is None and res is not None:
            try:
                rg = res[oid].resolved_goal if res[oid].is_buffer else None
            except KeyError:  # not among the objects resolved
                rg = None
        if rg is not None:
            xyz = np.asarray(rg.position, float)
            return (rg.receptacle_id, rg.surface_id), lambda: xyz, rg.yaw
        fb = find_buffer(self.ctx, oid, self.wm.object(oid).goal.centroid[:2], avoid=self.failed_buffers)
        if fb is None:
            return None
        xyz = np.asarray(fb[2], float)
        return (fb[0], fb[1]), lambda: xyz, 0.0

    def _buffer_failed(self, oid: str, at: np.ndarray, yaw: float) -> None:
        """Remember a buffer spot where ``oid`` did not settle; a promised one is withdrawn."""
        size = self.wm.object(oid).goal.box.size
        self.failed_buffers.append(Box3D(tuple(float(v) for v in at), tuple(size), float(yaw)))
        self.planned_buffers.pop(oid, None)

    def _carry(self, index: int, oid: str, target: str, res: CollisionResolution | None) -> StepRecord:
        run = SkillRun(self.ctx)
        reason, left_open, failures = "", "", ()
        goal_fn = yaw = None
        was = self.wm.object(oid).current
        where = self._place_target(oid) if target == "goal" else self._buffer_target(oid, res)
        if where is None:
            reason, failures = f"no buffer for {oid}", (SkillStatus.NO_BUFFER,)
        else:
            dst, goal_fn, yaw = where
            try:
                left_open = carry(run, oid, dst, goal_fn, yaw)
            except CarryFailed as exc:
                reason, failures = str(exc), (exc.result.status,)
                occupants, at = self._occupant_seen(oid, exc.result, goal_fn)
                self.felt.update({e.object_id: (e, at, oid) for e in occupants})
                if target == "buffer" and exc.result.status == SkillStatus.PLACE_OFF_TARGET:
                    self._buffer_failed(oid, np.asarray(goal_fn(), float), yaw)
        stashed = None  # where a failed carry put the object down, when on a free surface
        if reason and self.u.held_object == oid:
            stashed = stash(run, oid, self.wm.object(oid).goal.centroid[:2])
        travelled = float(sum(r.traversal_m for r in run.results))
        if self.carries.record(oid, target, ok=not reason):
            self.abandoned.add(oid)
        if not reason and was is not None:
            self.abandoned.difference_update(
                self.carries.cleared(self.abandoned, lambda a: self.wm.object(a).goal.centroid, was.centroid))
        if stashed is not None:
            found, lost = self._after_move(oid, ok=True, placed_at=stashed, at_goal=False, placed_yaw=0.0)
        else:
            found, lost = self._after_move(oid, ok=not reason, placed_at=None if reason else np.asarray(goal_fn(), float),
                                           at_goal=target == "goal", placed_yaw=yaw if not reason else 0.0)
        note = reason or (f"placed; left open ({left_open})" if left_open else "")
        return StepRecord(index, "pick-place" if target == "goal" else "buffer", oid, target, not reason, note,
                          travelled, found, failures=failures, lost=lost)

    def _clear_stranger(self, index: int, sid: str) -> StepRecord:
        """Move stranger ``sid`` (not in the goal state) off a known goal to a free spot, once."""
        self.strangers.cleared.add(sid)
        run = SkillRun(self.ctx)
        was = self.strangers.seen[sid].centroid
        reason, failures = "", ()
        fb = find_buffer(self.ctx, sid, was[:2])
        if fb is None:
            reason, failures = f"no free spot for {sid}", (SkillStatus.NO_BUFFER,)
        else:
            xyz = np.asarray(fb[2], float)
            try:
                carry(run, sid, (fb[0], fb[1]), lambda: xyz, 0.0)
            except CarryFailed as exc:
                reason, failures = str(exc), (exc.result.status,)
        if reason and self.u.held_object == sid:
            stash(run, sid, was[:2])
        if not reason:
            self.abandoned.difference_update(
                self.carries.cleared(self.abandoned, lambda a: self.wm.object(a).goal.centroid, was))
        self.strangers.forget(sid)
        self.current_perceiver.memory.forget("object", sid)
        found, lost = self._after_move(None, ok=not reason)
        note = reason or f"{sid} is not in the goal state: moved off a goal"
        return StepRecord(index, "buffer", sid, "buffer", not reason, note,
                          float(sum(r.traversal_m for r in run.results)), found, failures=failures, lost=lost)

    def _occupant_seen(self, oid: str, result, target_fn) -> tuple[list[ObjectEntry], Box3D | None]:
        """A place that failed on an occupied target names the occupant: an observation of it
        there (Algorithm 1, lines 18-19), at the target, with its goal-state size (a stranger:
        the carried object's). It counts where the views did not perceive the occupant (a thin,
        dark object) or perceived it clear of the target (:func:`~mopor_maniskill.core.world_model.with_felt`)."""
        occ = result.detail.get("occupant")
        if result.status is not SkillStatus.TARGET_OCCUPIED or not occ or target_fn is None:
            return [], None
        size = tuple(self.wm.object(oid).goal.box.size)
        known = {o.object_id for o in self.wm.objects}
        if occ in known:
            size_occ = tuple(self.wm.object(occ).goal.box.size)
            label = self.wm.object(occ).label
        else:
            size_occ, label = size, "unknown"
        # where the target was when the place failed (a drawer still open), not where target_fn
        # says now: the carry closes what it opened, and a goal in a drawer then moves away
        # from the occupant the agent perceived in the goal state's open drawer
        xyz = np.asarray(result.detail.get("at", target_fn()), float)
        target = Box3D(tuple(float(v) for v in xyz), size)
        xyz[2] += (size_occ[2] - size[2]) / 2  # resting on the same surface
        c = tuple(float(v) for v in xyz)
        return [ObjectEntry(occ, label, c, Box3D(c, size_occ))], target

    def _after_move(self, oid: str | None, ok: bool, placed_at=None, before: set[str] | None = None,
                    at_goal: bool = False, placed_yaw: float = 0.0,
                    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Update the world model after a skill: the moved object where it was put, at the
        heading it was put down with (done when put at its goal: the place skill checks it
        settled within 5 cm of the target), then every view's discoveries and the occupants of
        :attr:`felt` (observations not from the views: see :meth:`_occupant_seen`) the views did
        not show or showed clear of their target. Returns (found: objects
        unseen at the start of the episode and in ``before`` (default: unseen now) that are seen
        now, lost: objects not in ``before`` that are unseen now)."""
        privileged.drop_held(self.ctx)  # a failed carry: put it down where it is
        mem = self.current_perceiver.memory
        if before is None:
            before = {o.object_id for o in self.wm.objects if o.status == "unseen"}
        wm = self.wm
        if oid is not None:
            mem.forget("object", oid)
            if ok and placed_at is not None:
                # the heading matters: an elongated object recorded across its true heading can
                # seem to overlap a neighbour's goal and re-open a swap that was just resolved
                box = self._placed_box(oid, placed_at, placed_yaw)
                entry = ObjectEntry(oid, wm.object(oid).label, box.center, box)
                wm = wm.with_object(oid, current=entry, status="done" if at_goal else "visible")
            else:  # where it ended up is what the next views say
                look(self.ctx)
                wm = wm.with_object(oid, current=None, status="unseen")
        known = {x.object_id for x in wm.objects}
        if oid is not None and ok:  # a moved occupant, or the carried object placed at its goal at last
            self.felt = {k: v for k, v in self.felt.items() if k != oid and not (at_goal and v[2] == oid)}
        # kept until then: the next views show the same near face
        seen = with_felt(self._fused(mem.objects), [(e, at) for e, at, _carried in self.felt.values()])
        self.strangers.note(seen, known)
        others = [e for e in seen if e.object_id in known and (e.object_id != oid or not ok)]
        self.wm = not_done_while_missed(wm.with_observations(others, self.pose()), self.carries.missed_goal)
        unseen = {o.object_id for o in self.wm.objects if o.status == "unseen"}
        found = tuple(sorted(f for f in before - unseen if f in self.outcome.unseen_start))
        return found, tuple(sorted(unseen - before))

    # ------------------------------------------------------------------ whole episode
    def run(self) -> EpisodeOutcome:
        """Algorithm 1: explore (line 1), observe (line 2), loop (line 3); the outcome carries the
        env's success verdict at the end and every failure by its code."""
        t0 = time.perf_counter()
        out = self.outcome
        p0 = self.ctx.perception_s
        try:
            self.explore_goal()
            self.observe_current()
            while not self.finished:
                self.execute(self.decide())
            if self.stall.stuck and not self._all_done():
                out.fail(EpisodeFailure.BASE_STUCK, self.stuck)
            elif out.n_steps >= self.step_limit and not self._all_done():
                out.fail(EpisodeFailure.STEP_LIMIT, f"step limit {self.step_limit} reached")
            elif self.abandoned:
                out.fail(EpisodeFailure.GAVE_UP, f"gave up on {sorted(self.abandoned)}")
        except Exception as exc:  # noqa: BLE001  (a crash is a recorded failure; the run goes on)
            out.fail(EpisodeFailure.CRASH, f"{type(exc).__name__}: {exc} | {where(exc)}")
        info = self.u.evaluate()
        out.success = bool(info["success"][0]) and out.failure is not EpisodeFailure.STEP_LIMIT
        out.num_misplaced = int(info["num_misplaced"][0])
        if not out.success and out.goal_missed and not self.search.full_knowledge:
            # before not_at_goal: the objects whose goals were never seen are why they are not home
            extra = f"; seen now as obstacles: {sorted(self.strangers.seen)}" if self.strangers.seen else ""
            moved = f"; moved off goals: {sorted(self.strangers.cleared)}" if self.strangers.cleared else ""
            out.fail(EpisodeFailure.GOAL_MISSED, f"goal-state exploration missed {list(out.goal_missed)}{extra}{moved}")
        if not out.success and not out.error:
            away = ", ".join(f"{o} {d * 100:.0f} cm" for o, d in sorted(self.u.misplaced_objects().items()))
            out.fail(EpisodeFailure.NOT_AT_GOAL, f"{out.num_misplaced} objects not at their goal ({away})")
        out.perception_s += self.ctx.perception_s - p0 + self._fused_s
        out.wall_s = time.perf_counter() - t0
        # skills: everything that is neither perception nor planning (motion, joints, physics, rendering)
        out.skills_s = out.wall_s - out.perception_s - out.planning_s
        return out

    def _all_done(self) -> bool:
        return self.wm is not None and all(o.status == "done" for o in self.wm.objects)


def where(exc: BaseException) -> str:
    """The last three frames of ``exc``'s traceback, innermost first (``file:line < ...``)."""
    tb = traceback.extract_tb(exc.__traceback__)
    return " < ".join(f"{f.filename.rsplit('/', 1)[-1]}:{f.lineno}" for f in tb[-3:][::-1])
