"""The full-knowledge oracle as an episode planner: its optimal plan executed against the runtime state.

:func:`oracle_planner` plans the episode once (the MDP of the episode spec, priced in the
metres the skills drive from stand point to stand point) and wraps the plan in an
:class:`OracleQueue`. See docs/design.md, Evaluation.
"""

from __future__ import annotations

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.collision import CollisionResolution, ResolvedGoal
from mopor_maniskill.core.planning import Action, PickPlace, PlanningState
from mopor_maniskill.core.stand_points import StandPointMetric
from mopor_maniskill.policies.planner.baselines import NearestPlanner
from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
from mopor_maniskill.policies.planner.mdp import RingBuffer
from mopor_maniskill.policies.planner.registry import make_planner
from mopor_maniskill.skills.carry import find_buffer

__all__ = ["OracleQueue", "oracle_planner"]


class OracleQueue:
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


def oracle_planner(episode, resolution: CollisionResolution | None) -> OracleQueue:
    """The oracle's queue for ``episode`` (an :class:`~mopor_maniskill.eval.runner.EpisodeRunner`).

    Planned with the metres the skills drive (stand point to stand point), the order then refined
    for the stands the skills really take one after another. Its buffers are the first
    resolution's, which the carries then use (``episode.planned_buffers``: a later resolution,
    from another state, may put a buffer elsewhere than was planned). A swap member that
    resolution left unbuffered is priced at the spot its carry will use (:func:`find_buffer` near
    its goal, clear of the buffers already promised, kept for the carry), so both members of a
    pair are weighed on equal terms; a ring point stands in when no spot is free.
    """
    spec = episode.ctx.spec  # the oracle knows everything (and plans on the skills' map)
    planned = episode.planned_buffers
    planned.update({r.object_id: r.resolved_goal for r in (resolution or ()) if r.is_buffer})
    stand_metric = StandPointMetric.from_spec(spec, episode.ctx.geodesics, episode.skill_metric)
    start = (spec.agent_start.x, spec.agent_start.y)

    def buffer_search(object_index: int, goal, occupied):
        oid = spec.objects[object_index].id
        if oid not in planned:
            avoid = [Box3D(tuple(g.position), tuple(spec.object(b).size), g.yaw) for b, g in planned.items()]
            fb = find_buffer(episode.ctx, oid, episode.wm.object(oid).goal.centroid[:2], avoid=avoid)
            if fb is None:
                return RingBuffer()(object_index, goal, occupied)
            planned[oid] = ResolvedGoal(tuple(float(v) for v in fb[2]), 0.0, fb[0], fb[1], "buffer")
        g = planned[oid]
        return float(g.position[0]), float(g.position[1])

    buffers = {oid: tuple(g.position[:2]) for oid, g in planned.items()}
    mdp = mdp_from_episode(spec, stand_metric, seed=0, buffers=buffers, buffer_fallback=buffer_search)
    return OracleQueue(make_planner("oracle", mdp=mdp, route_cost=lambda legs: stand_metric.route_m(start, legs)))
