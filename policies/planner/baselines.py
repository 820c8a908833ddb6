"""Heuristic planners over a PlanningState: ``hp`` (the paper's), ``nearest``, ``random``.

Each scores the valid actions (one per actionable object: pick-place a known object, or search
an unseen one at its first predicted receptacle) and takes the best.
"""

from __future__ import annotations

import numpy as np

from mopor_maniskill.core.planning import Action, PlanningState, PlanningStateError, points_array


def _actionable(state: PlanningState):
    objs = [o for o in state.objects if o.actionable]
    if not objs:
        raise PlanningStateError("no valid action: every object is done or blocked")
    src = points_array([o.source_position for o in objs])
    dst = points_array([o.goal_position for o in objs])
    return objs, src, dst


class HeuristicPlanner:
    """``hp``: next the pick-place with the shortest agent traversal (agent -> object -> target)."""

    name = "hp"

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, state: PlanningState) -> Action:
        objs, src, dst = _actionable(state)
        m = state.metric
        to_src = m.pairwise(points_array([state.agent_position]), src)[0]
        carry = np.array([m.pairwise(src[k:k + 1], dst[k:k + 1])[0, 0] for k in range(len(objs))])
        return state.action_for(objs[int(np.argmin(to_src + carry))].object_id)


class NearestPlanner:
    """``nearest``: the object (or predicted receptacle) nearest to the agent first."""

    name = "nearest"

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, state: PlanningState) -> Action:
        objs, src, _ = _actionable(state)
        to_src = state.metric.pairwise(points_array([state.agent_position]), src)[0]
        return state.action_for(objs[int(np.argmin(to_src))].object_id)


class RandomPlanner:
    """``random``: a uniformly random valid action (seeded by ``reset``)."""

    name = "random"

    def __init__(self):
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, state: PlanningState) -> Action:
        objs, _, _ = _actionable(state)
        return state.action_for(objs[int(self.rng.integers(len(objs)))].object_id)
