"""The simulator-free rearrangement planning MDP.

State: the agent's floor position; per object its true position, its goal, whether the agent
has seen it, and whether it is done. Actions (:mod:`mopor_maniskill.core.planning`):

- ``PickPlace(i, goal|buffer)`` on a known object: travel agent -> object -> target.
- ``Search(i, r)`` on an unseen object: travel to receptacle ``r`` and open/look into it. Every
  unseen object there is discovered; if ``i`` is there it is pick-placed at once (Algorithm 1,
  lines 18-21 of the paper); ``r`` is dropped from every unseen object's candidates.

Along the way the agent discovers objects by a visibility model: an open receptacle is *seen*
when the agent stands within ``view_radius_m`` of it in the same room (its unseen 'po' objects
are discovered, and it leaves every candidate list); an enclosed receptacle ('fo' objects) only
when it is searched.

Collisions (docs/design.md, "Collision resolution and buffers"): object ``k`` *occupies the
goal* of ``i`` when it sits within ``block_radius_m`` of it. ``i`` is then **blocked** (static
until ``k`` leaves) unless it is on a cycle of such relations (a **swap**), in which case it gets
a **buffer** position from a
:class:`BufferProvider` and may be moved there. Only relations between known objects are in the
planner's state; placing an object onto a goal occupied by an object nobody has seen yet
discovers the occupant and parks the carried object at its buffer.

Rewards (the paper's four parts; metres): ``-(path length)`` for moving a misplaced object;
``-static_penalty`` for choosing a done, blocked or otherwise invalid object (no state change);
``+completion_bonus`` when everything is at its goal; ``+goal_occupant_bonus`` for moving an
object that occupies another's goal (collision-resolution priority).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from mopor_maniskill.core.planning import (
    Action,
    Metric,
    ObjectState,
    PickPlace,
    PlanningState,
    PlanningStateError,
    Point,
    Search,
    as_metric,
    points_array,
)

Observability = Literal["visible", "po", "fo"]


class BufferProvider(Protocol):
    """Chooses a buffer position for a swap object near its goal.

    ``occupied``: (n, 2) positions (objects and goals) the buffer must keep clear of.
    """

    def __call__(self, object_index: int, goal: np.ndarray, occupied: np.ndarray) -> Point: ...


@dataclass(frozen=True)
class RingBuffer:
    """Buffer on a ring around the goal: the first of ``n_dirs`` directions at ``offset_m`` (then
    growing rings) that keeps ``clearance_m`` from every occupied point."""

    offset_m: float = 0.6
    clearance_m: float = 0.3
    n_dirs: int = 12

    def __call__(self, object_index: int, goal: np.ndarray, occupied: np.ndarray) -> Point:
        phase = 0.5 * object_index  # different objects fan out differently
        for ring in range(1, 6):
            radius = self.offset_m * ring
            for k in range(self.n_dirs):
                a = phase + 2 * math.pi * k / self.n_dirs
                p = goal + radius * np.array([math.cos(a), math.sin(a)])
                if len(occupied) == 0 or np.min(np.hypot(*(occupied - p).T)) >= self.clearance_m:
                    return (float(p[0]), float(p[1]))
        raise PlanningStateError(f"RingBuffer: no free buffer within {5 * self.offset_m} m of object {object_index}'s goal")


@dataclass(frozen=True)
class MDPRewards:
    """Reward weights (metres of travel are the unit)."""

    static_penalty: float = 5.0
    """cost of choosing a done/blocked/invalid object (nothing moves)."""
    completion_bonus: float = 10.0
    """paid once when every object is at its goal."""
    goal_occupant_bonus: float = 0.5
    """paid for moving an object that occupies another object's goal (collision-resolution priority)."""


@dataclass
class StepInfo:
    """What one step did: metres travelled, whether the object was found/moved, discoveries."""

    travel_m: float
    valid: bool
    moved: int | None = None
    found: bool | None = None
    discovered: list[int] = field(default_factory=list)


class RearrangementMDP:
    """A rearrangement planning problem over a distance metric (see module docstring).

    Per object ``i``: ``positions[i]`` where it is now, ``goals[i]``, ``observability[i]``,
    ``current_receptacle[i]`` (index into the receptacles, or -1 when it is not on one) and, for
    unseen objects, ``candidates[i]`` (receptacle indices, most probable first: the UODM's
    prediction). ``block_radius_m`` (scalar or per object): another object closer than this to
    an object's goal occupies it. ``room_fn`` maps (n, 2) points to room labels for the same-room visibility test
    (``None``: radius only). ``start_done[i]``: object ``i`` is at its goal at the start; by
    default it is when within ``done_tol_m`` of it in the plane, which cannot tell two shelves of
    one cabinet apart (pass it from the 3D episode then). After the start an object is done from
    its carry to the goal until it is moved again.

    The MDP of a benchmark episode is :func:`.episode_mdp.mdp_from_episode` (which builds on
    this module, not the other way round).
    """

    def __init__(
        self,
        *,
        positions: np.ndarray,
        goals: np.ndarray,
        agent_start: Point,
        metric: Metric | Callable[[Point, Point], float] | None = None,
        object_ids: Sequence[str] | None = None,
        labels: Sequence[str] | None = None,
        observability: Sequence[Observability] | None = None,
        receptacle_ids: Sequence[str] = (),
        receptacle_positions: np.ndarray | None = None,
        receptacle_enclosed: Sequence[bool] = (),
        current_receptacle: Sequence[int] | None = None,
        candidates: Mapping[int, Sequence[int]] | None = None,
        room_fn: Callable[[np.ndarray], np.ndarray] | None = None,
        view_radius_m: float = 3.0,
        block_radius_m: float | Sequence[float] = 0.25,
        done_tol_m: float = 0.10,
        start_done: Sequence[bool] | None = None,
        buffer_provider: BufferProvider | None = None,
        rewards: MDPRewards = MDPRewards(),
        max_steps: int | None = None,
    ):
        self.goals = points_array(goals)
        self.start_positions = points_array(positions)
        n = len(self.goals)
        if self.start_positions.shape != (n, 2):
            raise PlanningStateError(f"positions has shape {self.start_positions.shape}, goals {self.goals.shape}")
        self.n = n
        self.metric = as_metric(metric)
        self.object_ids = list(object_ids) if object_ids is not None else [f"obj{i}" for i in range(n)]
        self.labels = list(labels) if labels is not None else ["object"] * n
        self.observability = list(observability) if observability is not None else ["visible"] * n
        for name, seq in (("object_ids", self.object_ids), ("labels", self.labels), ("observability", self.observability)):
            if len(seq) != n:
                raise PlanningStateError(f"{name} has {len(seq)} entries for {n} objects")
        for i, ob in enumerate(self.observability):
            if ob not in ("visible", "po", "fo"):
                raise PlanningStateError(f"object {self.object_ids[i]}: observability {ob!r} is not visible/po/fo")
        self.receptacle_ids = list(receptacle_ids)
        r = len(self.receptacle_ids)
        self.receptacle_positions = points_array(receptacle_positions if receptacle_positions is not None else [])
        if len(self.receptacle_positions) != r:
            raise PlanningStateError(f"{r} receptacle ids but {len(self.receptacle_positions)} positions")
        self.receptacle_enclosed = np.array(list(receptacle_enclosed) or [False] * r, dtype=bool)
        if len(self.receptacle_enclosed) != r:
            raise PlanningStateError(f"receptacle_enclosed has {len(self.receptacle_enclosed)} entries for {r} receptacles")
        self.start_receptacle = np.array(
            list(current_receptacle) if current_receptacle is not None else [-1] * n, dtype=np.int64)
        self.start_candidates = {int(k): [int(x) for x in v] for k, v in (candidates or {}).items()}
        for i, ob in enumerate(self.observability):
            if ob == "visible":
                continue
            if not 0 <= self.start_receptacle[i] < r:
                raise PlanningStateError(f"unseen object {self.object_ids[i]} must start on a receptacle")
            if ob == "fo" and not self.receptacle_enclosed[self.start_receptacle[i]]:
                raise PlanningStateError(f"'fo' object {self.object_ids[i]} is not in an enclosed receptacle")
            if not self.start_candidates.get(i):
                raise PlanningStateError(f"unseen object {self.object_ids[i]} has no candidate receptacles")
        self.room_fn = room_fn
        self.rec_rooms = room_fn(self.receptacle_positions) if (room_fn is not None and r) else None
        self.view_radius_m = view_radius_m
        self.block_radius = np.broadcast_to(np.asarray(block_radius_m, dtype=np.float64), (n,)).copy()
        self.done_tol_m = done_tol_m
        if start_done is None:
            self.start_done = np.hypot(*(self.start_positions - self.goals).T) <= done_tol_m
        else:
            self.start_done = np.array(list(start_done), dtype=bool)
            if self.start_done.shape != (n,):
                raise PlanningStateError(f"start_done has {self.start_done.size} entries for {n} objects")
        self.buffer_provider = buffer_provider or RingBuffer()
        self.rewards = rewards
        self.max_steps = max_steps if max_steps is not None else 3 * n + r + 10
        self.agent_start = (float(agent_start[0]), float(agent_start[1]))
        self.reset()

    # ------------------------------------------------------------------ episode state
    def reset(self) -> PlanningState:
        self.pos = self.start_positions.copy()
        self.at_goal = self.start_done.copy()
        self.agent = np.array(self.agent_start, dtype=np.float64)
        self.known = np.array([o == "visible" for o in self.observability], dtype=bool)
        self.on_receptacle = self.start_receptacle.copy()
        self.candidates = {i: list(v) for i, v in self.start_candidates.items() if not self.known[i]}
        self.searched = np.zeros(len(self.receptacle_ids), dtype=bool)
        self.buffer_pos: dict[int, np.ndarray] = {}
        self.in_buffer = np.zeros(self.n, dtype=bool)
        self.ttl_m = 0.0
        self.n_steps = 0
        self.n_search_attempts = 0
        self.n_invalid = 0
        self.n_fallback_searches = 0
        self.terminated = False
        self._refresh()
        return self.observation()

    @property
    def done_mask(self) -> np.ndarray:
        return self.at_goal.copy()

    @property
    def success(self) -> bool:
        return bool(self.done_mask.all())

    def _refresh(self) -> None:
        """Recompute occupancy relations, blocked/swap flags and buffers."""
        done = self.done_mask
        d = np.sqrt(((self.pos[None, :, :] - self.goals[:, None, :]) ** 2).sum(-1))  # [i, k]: goal_i to obj k
        # an object in its buffer occupies nothing: the buffer was chosen clear of every footprint
        # (in the plane it may still lie near a goal: two shelves of one cabinet)
        occ = ((d < self.block_radius[:, None]) & ~np.eye(self.n, dtype=bool) & ~done[None, :] & ~done[:, None]
               & ~self.in_buffer[None, :])
        self.occupants = occ  # occ[i, k]: k sits on the goal of i
        known_occ = occ & self.known[None, :] & self.known[:, None]
        reach = known_occ.copy()
        for _ in range(max(1, math.ceil(math.log2(max(self.n, 2))) + 1)):
            reach = reach | ((reach.astype(np.uint8) @ reach.astype(np.uint8)) > 0)
        # an object already in its buffer is out of its swap: it waits for its goal like a
        # blocked one and never goes to the buffer again (a loop of free moves otherwise)
        self.swap = np.diag(reach) & ~self.in_buffer
        self.blocked = known_occ.any(1) & ~self.swap
        for i in np.flatnonzero(self.swap):
            if int(i) not in self.buffer_pos:
                self._assign_buffer(int(i))

    def _assign_buffer(self, i: int) -> np.ndarray:
        occupied = np.concatenate([np.delete(self.pos, i, 0), self.goals,
                                   points_array(list(self.buffer_pos.values()))])
        self.buffer_pos[i] = np.array(self.buffer_provider(i, self.goals[i], occupied), dtype=np.float64)
        return self.buffer_pos[i]

    # ------------------------------------------------------------------ observation
    def _source(self, i: int) -> np.ndarray:
        if self.known[i]:
            return self.pos[i]
        return self.receptacle_positions[self.candidates[i][0]]

    def observation(self) -> PlanningState:
        done = self.done_mask
        objs = []
        for i in range(self.n):
            unseen = not self.known[i] and not done[i]  # an unseen object already home needs nothing
            buffer = bool(self.swap[i]) and not unseen
            goal = self.buffer_pos[i] if buffer else self.goals[i]
            src = self._source(i)
            occ_of = ()
            if not unseen:
                occ_of = tuple(self.object_ids[j] for j in np.flatnonzero(self.occupants[:, i]) if self.known[j])
            objs.append(ObjectState(
                object_id=self.object_ids[i], label=self.labels[i],
                source_position=(float(src[0]), float(src[1])), goal_position=(float(goal[0]), float(goal[1])),
                unseen=unseen, blocked=bool(self.blocked[i]) and not unseen and not done[i], buffer=buffer,
                done=bool(done[i]),
                candidate_receptacles=tuple(self.receptacle_ids[r] for r in self.candidates[i]) if unseen else (),
                occupies_goal_of=occ_of,
            ))
        rec = {rid: (float(p[0]), float(p[1])) for rid, p in zip(self.receptacle_ids, self.receptacle_positions)}
        return PlanningState(agent_position=(float(self.agent[0]), float(self.agent[1])), objects=tuple(objs),
                             receptacle_positions=rec, metric=self.metric)

    # ------------------------------------------------------------------ dynamics
    def _travel(self, points: list[np.ndarray]) -> float:
        total = 0.0
        here = self.agent
        for p in points:
            total += float(self.metric.pairwise(here[None], p[None])[0, 0])
            here = p
        self.agent = np.array(here, dtype=np.float64)
        return total

    def _look(self, waypoints: list[np.ndarray], info: StepInfo) -> None:
        """Apply the visibility model at each waypoint the agent stood at."""
        if not len(self.receptacle_ids):
            return
        wp = points_array(waypoints)
        near = np.sqrt(((wp[:, None, :] - self.receptacle_positions[None]) ** 2).sum(-1)) <= self.view_radius_m
        if self.rec_rooms is not None:
            near &= self.room_fn(wp)[:, None] == self.rec_rooms[None, :]
        seen = near.any(0)
        if seen.any():
            self._reveal(np.flatnonzero(seen), info, searched=False)

    def _reveal(self, recs: np.ndarray, info: StepInfo, searched: bool) -> None:
        """Receptacles ``recs`` were looked at (``searched``: opened too). 'po' objects on them
        are discovered; 'fo' ones only when searched. Receptacles whose contents are now fully
        known leave the candidate lists (an enclosed one only once searched)."""
        rec_set = {int(r) for r in recs}
        for i in range(self.n):
            if not self.known[i] and int(self.on_receptacle[i]) in rec_set and (
                    searched or self.observability[i] != "fo"):
                self.known[i] = True
                self.candidates.pop(i, None)
                info.discovered.append(i)
        if not searched:
            rec_set = {r for r in rec_set if not self.receptacle_enclosed[r]}
        for i, c in self.candidates.items():
            c[:] = [r for r in c if r not in rec_set]
            if not c:  # predictions exhausted: search every remaining receptacle, nearest first
                rest = np.flatnonzero(~self.searched)
                order = np.argsort(self.metric.pairwise(self.agent[None], self.receptacle_positions[rest])[0])
                c[:] = [int(rest[k]) for k in order if int(rest[k]) not in rec_set]
                self.n_fallback_searches += 1

    def _place(self, i: int, target: np.ndarray, in_buffer: bool) -> None:
        self.pos[i] = target
        self.in_buffer[i] = in_buffer
        self.at_goal[i] = not in_buffer
        self.on_receptacle[i] = -1

    def _pick_place(self, i: int, want_buffer: bool, info: StepInfo, reward: list[float]) -> None:
        """Carry known, actionable object ``i`` from where the agent is to its goal or buffer."""
        bonus = self.rewards.goal_occupant_bonus if self.occupants[:, i].any() else 0.0
        if want_buffer:
            target = self.buffer_pos[i]
            travel = self._travel([self.pos[i].copy(), target])
            self._place(i, target, True)
        else:
            target = self.goals[i]
            travel = self._travel([self.pos[i].copy(), target])
            hidden = [k for k in np.flatnonzero(self.occupants[i]) if not self.known[k]]
            if hidden:  # the goal is occupied by an object nobody had seen: discover it, park at a buffer
                for k in hidden:
                    self.known[k] = True
                    self.candidates.pop(int(k), None)
                    info.discovered.append(int(k))
                buf = self.buffer_pos.get(i)
                if buf is None:
                    buf = self._assign_buffer(i)
                travel += self._travel([buf])
                self._place(i, buf, True)
            else:
                self._place(i, target, False)
        info.moved = i
        info.travel_m += travel
        reward[0] += -travel + bonus

    def step(self, action: Action) -> tuple[PlanningState, float, bool, StepInfo]:
        if self.terminated:
            raise PlanningStateError("step() after the episode ended; call reset()")
        info = StepInfo(travel_m=0.0, valid=True)
        reward = [0.0]
        try:
            i = self.object_ids.index(action.object_id)
        except ValueError:
            raise PlanningStateError(f"action names unknown object {action.object_id!r}") from None
        done = self.done_mask
        self.n_steps += 1
        if isinstance(action, PickPlace):
            ok = self.known[i] and not done[i] and not self.blocked[i] and (action.target == "buffer") == bool(self.swap[i])
            if ok:
                start = self.agent.copy()
                self._pick_place(i, action.target == "buffer", info, reward)
                self._look([start, self.agent], info)
        elif isinstance(action, Search):
            r = self.receptacle_ids.index(action.receptacle_id) if action.receptacle_id in self.receptacle_ids else -1
            ok = (not self.known[i]) and r >= 0 and r in self.candidates.get(i, [])
            if ok:
                self.n_search_attempts += 1
                start = self.agent.copy()
                info.travel_m += self._travel([self.receptacle_positions[r]])
                reward[0] -= info.travel_m
                self.searched[r] = True
                self._reveal(np.array([r]), info, searched=True)
                self._look([start, self.agent], info)
                info.found = bool(self.known[i])
                if info.found:
                    self._refresh()
                    if not self.blocked[i] and not self.done_mask[i]:
                        self._pick_place(i, bool(self.swap[i]), info, reward)
                        self._look([self.agent], info)
        else:
            raise PlanningStateError(f"unknown action type {type(action).__name__}")
        if not ok:
            info.valid = False
            self.n_invalid += 1
            reward[0] -= self.rewards.static_penalty
        self.ttl_m += info.travel_m
        self._refresh()
        finished = self.success
        if finished:
            reward[0] += self.rewards.completion_bonus
        self.terminated = finished or self.n_steps >= self.max_steps
        return self.observation(), reward[0], self.terminated, info


def run_episode(mdp: RearrangementMDP, planner, seed: int | None = None) -> dict:
    """Roll ``planner`` through ``mdp`` from reset; returns the episode's metrics."""
    state = mdp.reset()
    planner.reset(seed)
    think_s = 0.0
    decisions = 0
    done = False
    while not done:
        t0 = time.perf_counter()
        action = planner.act(state)
        think_s += time.perf_counter() - t0
        decisions += 1
        state, _, done, _ = mdp.step(action)
    return {
        "success": mdp.success, "ttl_m": mdp.ttl_m, "n_steps": mdp.n_steps,
        "n_search_attempts": mdp.n_search_attempts, "n_invalid": mdp.n_invalid,
        "decisions": decisions, "planning_s": think_s,
    }
