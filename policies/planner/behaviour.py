"""Behaviour policies that generate the off-policy training data (and an ε-greedy wrapper).

``WindowHeldKarp``: a receding-horizon expert. Among the ``window`` actionable objects nearest
to the agent it solves the open-path chain ATSP exactly (Held-Karp) and takes the first chain.
"""

from __future__ import annotations

import numpy as np

from mopor_maniskill.core.planning import Action, PlanningState, points_array

from .oracle import Chain, chain_problem, held_karp


class WindowHeldKarp:
    """Exact order over the ``window`` nearest actionable objects; execute its first step."""

    name = "window-hk"

    def __init__(self, window: int = 7):
        self.window = window

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, state: PlanningState) -> Action:
        objs = [o for o in state.objects if o.actionable]
        src = points_array([o.source_position for o in objs])
        near = np.argsort(state.metric.pairwise(points_array([state.agent_position]), src)[0])[: self.window]
        chains = [Chain(int(k), objs[k].source_position, objs[k].goal_position) for k in near]
        _, order = held_karp(chain_problem(state.agent_position, chains, state.metric))
        return state.action_for(objs[chains[order[0]].object_index].object_id)


class EpsilonGreedy:
    """With probability ``epsilon`` a uniformly random valid action, else ``inner``'s."""

    def __init__(self, inner, epsilon: float, rng: np.random.Generator):
        self.inner, self.epsilon, self.rng = inner, epsilon, rng
        self.name = f"{inner.name}-eps{epsilon:.2f}"

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)

    def act(self, state: PlanningState) -> Action:
        if self.rng.random() < self.epsilon:
            ids = [o.object_id for o in state.objects if o.actionable]
            return state.action_for(ids[int(self.rng.integers(len(ids)))])
        return self.inner.act(state)
