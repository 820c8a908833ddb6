"""Inference-time lookahead with the learned Q: a beam search over whole plans.

From the current PlanningState the planner imagines the rest of the episode with a simple
model (every known object goes where its state says; an unseen object is where its first
candidate receptacle is; moving an object frees the goals it occupied). A beam of ``width``
partial plans is extended one object at a time; a child's score is
``(reward so far) + Q(parent, a)`` — the learned Q stands in for everything after it — so each
depth costs one batched forward pass over the beam. Complete plans are then compared by
their imagined travel, the pure greedy-Q plan among them, and the best plan's first action is
taken.

The plan is kept and followed while the world behaves as imagined (same objects, same
positions and flags); any surprise (a discovery, a failed search, a new swap) triggers a
new search. Time per decision is therefore amortised over the steps of a plan.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mopor_maniskill.core.planning import Action, PlanningState, PlanningStateError, points_array

from .checkpoint import load_checkpoint
from .dsg import LENGTH_SCALE_M, assemble_dsg, collate
from .gnn import DSGQNet


class QBeamPlanner:
    """``dsg-cql-beam``: beam search over plans scored by the learned Q (see module docstring).

    width: plans kept per depth. expand: best actions (by Q) tried per plan. horizon: depth
    at which the search stops (None: the whole episode); cut plans are compared by their
    score (travel so far + Q), and the best one is followed until it runs out or the world
    surprises.
    """

    name = "dsg-cql-beam"

    def __init__(self, net: DSGQNet | None = None, checkpoint: str | Path | None = None,
                 width: int = 4, expand: int = 4, horizon: int | None = 12):
        self.net = net if net is not None else load_checkpoint(checkpoint)[0]
        self.net.eval()
        self.width, self.expand, self.horizon = width, expand, horizon
        self._plan: list[tuple[str, tuple]] = []

    def reset(self, seed: int | None = None) -> None:
        self._plan = []

    @staticmethod
    def _signature(state: PlanningState) -> tuple:
        """The part of a state the imagined model predicts (objects not done, in order)."""
        return tuple((o.object_id, o.source_position, o.goal_position, o.unseen, o.blocked)
                     for o in state.objects if not o.done)

    def act(self, state: PlanningState) -> Action:
        if self._plan and self._plan[0][1] == self._signature(state):
            oid = self._plan.pop(0)[0]
            if state.object(oid).actionable:
                return state.action_for(oid)
        self._plan = self._search(state)
        if not self._plan:
            raise PlanningStateError("no valid action: every object is done or blocked")
        return state.action_for(self._plan.pop(0)[0])

    # ------------------------------------------------------------------ search
    @torch.no_grad()
    def _search(self, state: PlanningState) -> list[tuple[str, tuple]]:
        objs = [o for o in state.objects if not o.done]
        n = len(objs)
        if n == 0:
            return []
        ids = [o.object_id for o in objs]
        agent = points_array([state.agent_position])
        src = points_array([o.source_position for o in objs])
        dst = points_array([o.goal_position for o in objs])
        pts = np.concatenate([agent, src, dst])
        dist = state.metric.pairwise(pts, pts)
        flags0 = np.array([[o.unseen, o.blocked, o.buffer, False, bool(o.occupies_goal_of)] for o in objs],
                          dtype=np.float32).reshape(n, 5)
        ncand = np.array([len(o.candidate_receptacles) for o in objs], dtype=np.float32)
        frees = [[ids.index(j) for j in o.occupies_goal_of if j in ids] for o in objs]
        carry = dist[1 + np.arange(n), 1 + n + np.arange(n)]

        # a beam entry: (travel so far, agent point index, remaining mask, flags, plan, score)
        beam = [(0.0, 0, np.ones(n, dtype=bool), flags0, [], 0.0)]
        done_plans: list[tuple[float, list[int], float]] = []
        greedy_alive = True
        for _ in range(min(n, self.horizon or n)):
            graphs, metas = [], []
            for travel, ap, rem, flags, plan, _ in beam:
                r = np.flatnonzero(rem)
                valid = flags[r, 1] < 0.5
                if not valid.any():
                    continue
                graphs.append(assemble_dsg(pts[ap], src[r], dst[r], flags[r], ncand[r], dist[ap, 1 + r],
                                           carry[r], dist[np.ix_(1 + n + r, 1 + r)], valid,
                                           [ids[k] for k in r], self.net.node_features))
                metas.append((travel, ap, rem, flags, plan, r, valid))
            if not graphs:
                break
            q_all = self.net(collate(graphs))
            offsets = np.cumsum([0] + [g.x.shape[0] for g in graphs])
            children = []
            for b, (travel, ap, rem, flags, plan, r, valid) in enumerate(metas):
                q = q_all[offsets[b] + 1: offsets[b] + 1 + len(r)].numpy().astype(np.float64)
                q[~valid] = -np.inf
                top = np.argsort(-q)[: self.expand]
                for rank, t in enumerate(top):
                    if not np.isfinite(q[t]):
                        continue
                    k = int(r[t])
                    step = dist[ap, 1 + k] + carry[k]
                    score = -travel / LENGTH_SCALE_M + q[t]
                    children.append((score, b == 0 and rank == 0 and greedy_alive, travel + step, k, b))
            if not children:
                break
            children.sort(key=lambda c: -c[0])
            keep = children[: self.width]
            greedy = next((c for c in children if c[1]), None)
            if greedy is not None and greedy not in keep:
                keep = keep[:-1] + [greedy]  # the pure greedy-Q plan stays a candidate
            greedy_alive = greedy is not None
            new_beam = []
            for score, is_greedy, travel, k, b in sorted(keep, key=lambda c: not c[1]):
                _, _, rem, flags, plan, _, _ = metas[b]
                rem2 = rem.copy()
                rem2[k] = False
                flags2 = flags.copy()
                for j in frees[k]:
                    flags2[j, 1] = 0.0
                plan2 = plan + [k]
                if not rem2.any():
                    done_plans.append((travel, plan2, score))
                else:
                    new_beam.append((travel, 1 + n + k, rem2, flags2, plan2, score))
            beam = new_beam
            if not beam:
                break
        cut = [e for e in beam if e[4]]
        if done_plans and not cut:
            best = min(done_plans, key=lambda p: p[0])[1]  # complete plans: compare real travel
        else:  # horizon reached (or some objects stay blocked in imagination): compare scores
            cands = [(e[5], e[4]) for e in cut] + [(p[2], p[1]) for p in done_plans]
            if not cands:
                return []
            best = max(cands, key=lambda c: c[0])[1]
        # what the state should look like before each later step, if the world behaves as imagined
        out = [(ids[best[0]], None)]
        left = np.ones(n, dtype=bool)
        blocked = flags0[:, 1].copy()
        for p, k in enumerate(best[:-1]):
            left[k] = False
            for j in frees[k]:
                blocked[j] = 0.0
            sig = tuple((ids[j], objs[j].source_position, objs[j].goal_position, objs[j].unseen, bool(blocked[j]))
                        for j in np.flatnonzero(left))
            out.append((ids[best[p + 1]], sig))
        return out
