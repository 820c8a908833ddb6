"""The DSG-CQL planner: build the DSG, run the Q-network, take the best valid action."""

from __future__ import annotations

from pathlib import Path

import torch

from mopor_maniskill.core.planning import Action, PlanningState, PlanningStateError

from .checkpoint import load_checkpoint
from .dsg import build_dsg, collate
from .gnn import DSGQNet


class DSGCQLPlanner:
    """Greedy in the learned Q: ``argmax_{valid a} Q(DSG(s), a)`` (Algorithm 1, line 14).

    ``net``: a Q-network; default: the shipped checkpoint (or ``checkpoint`` path).
    """

    name = "dsg-cql"

    def __init__(self, net: DSGQNet | None = None, checkpoint: str | Path | None = None):
        self.net = net if net is not None else load_checkpoint(checkpoint)[0]
        self.net.eval()

    def reset(self, seed: int | None = None) -> None:
        pass

    @torch.no_grad()
    def q_values(self, state: PlanningState) -> dict[str, float]:
        """Q of every valid action, keyed by object id."""
        g = build_dsg(state, node_features=self.net.node_features)
        q = self.net(collate([g]))[1: g.n + 1]
        return {oid: float(q[k]) for k, oid in enumerate(g.object_ids) if g.valid[k]}

    @torch.no_grad()
    def act(self, state: PlanningState) -> Action:
        g = build_dsg(state, node_features=self.net.node_features)
        if not g.valid.any():
            raise PlanningStateError("no valid action: every object is done or blocked")
        q = self.net(collate([g]))[1: g.n + 1]
        q = torch.where(torch.from_numpy(g.valid), q, torch.full_like(q, float("-inf")))
        return state.action_for(g.object_ids[int(torch.argmax(q))])
