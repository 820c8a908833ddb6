"""Masked, per-graph discrete Conservative Q-Learning over batches of DSGs.

For a batch of transitions ``(s, a, r, s', done)`` where ``a`` is a source node of ``s``:

- Double-DQN target: ``a* = argmax_{valid a'} Q_online(s', a')``,
  ``y = r + gamma * (1 - done) * Q_target(s', a*)``; TD loss = Huber(Q(s, a) - y).
- Conservative term per graph: ``logsumexp_{valid a'} Q(s, a') - Q(s, a)`` (Kumar et al. 2020,
  the discrete CQL(H) form d3rlpy uses), averaged over graphs and weighted by ``alpha``.

Only valid actions (``valid`` node mask) enter the logsumexp and the argmax; the action sets
differ per graph, so every reduction is a scatter over the graph index.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch_geometric.utils import scatter


@dataclass
class CQLLoss:
    """The terms of one CQL update (``total = td_loss + alpha * conservative_loss``)."""

    total: torch.Tensor
    td_loss: torch.Tensor
    conservative_loss: torch.Tensor


def graph_logsumexp(q: torch.Tensor, valid: torch.Tensor, batch: torch.Tensor, num_graphs: int) -> torch.Tensor:
    """Per graph ``log sum_{v valid} exp q_v`` (``-inf`` for a graph without valid nodes)."""
    neg = torch.finfo(q.dtype).min
    qm = torch.where(valid, q, torch.full_like(q, neg))
    m = scatter(qm, batch, dim=0, dim_size=num_graphs, reduce="max").detach()
    e = torch.where(valid, torch.exp(q - m[batch]), torch.zeros_like(q))
    s = scatter(e, batch, dim=0, dim_size=num_graphs, reduce="sum")
    return torch.where(s > 0, m + torch.log(s.clamp_min(1e-30)), torch.full_like(s, float("-inf")))


def graph_argmax(q: torch.Tensor, valid: torch.Tensor, batch: torch.Tensor, num_graphs: int) -> torch.Tensor:
    """Per graph the node index of the best valid node (``-1`` where none is valid)."""
    neg = torch.finfo(q.dtype).min
    qm = torch.where(valid, q, torch.full_like(q, neg))
    m = scatter(qm, batch, dim=0, dim_size=num_graphs, reduce="max")
    idx = torch.arange(q.shape[0], device=q.device)
    big = q.shape[0]
    hit = valid & (qm >= m[batch])
    first = scatter(torch.where(hit, idx, torch.full_like(idx, big)), batch, dim=0, dim_size=num_graphs, reduce="min")
    return torch.where(first < big, first, torch.full_like(first, -1))


def cql_loss(q_s: torch.Tensor, valid_s: torch.Tensor, batch_s: torch.Tensor, action_nodes: torch.Tensor,
             rewards: torch.Tensor, dones: torch.Tensor,
             q_next_online: torch.Tensor | None, q_next_target: torch.Tensor | None,
             valid_next: torch.Tensor | None, batch_next: torch.Tensor | None, next_graph_of: torch.Tensor,
             gamma: float, alpha: float) -> CQLLoss:
    """CQL loss for ``G`` transitions.

    ``q_s`` node values of the ``G`` current-state graphs; ``action_nodes[g]`` the node index of
    transition ``g``'s action. Next states are batched separately (only non-terminal ones):
    ``next_graph_of[g]`` is the graph index of ``s'_g`` in that batch (``-1`` when terminal).
    """
    num_graphs = action_nodes.shape[0]
    q_sa = q_s[action_nodes]
    with torch.no_grad():
        boot = torch.zeros(num_graphs, dtype=q_s.dtype)
        live = next_graph_of >= 0
        if live.any():
            n_next = int(next_graph_of.max()) + 1
            a_star = graph_argmax(q_next_online, valid_next, batch_next, n_next)
            q_star = torch.where(a_star >= 0, q_next_target[a_star.clamp_min(0)], torch.zeros_like(a_star, dtype=q_s.dtype))
            boot[live] = q_star[next_graph_of[live]]
        target = rewards + gamma * (1.0 - dones) * boot
    td = F.smooth_l1_loss(q_sa, target)
    lse = graph_logsumexp(q_s, valid_s, batch_s, num_graphs)
    conservative = (lse - q_sa).mean()
    return CQLLoss(total=td + alpha * conservative, td_loss=td, conservative_loss=conservative)


@torch.no_grad()
def polyak_update(target: torch.nn.Module, online: torch.nn.Module, tau: float) -> None:
    """``target <- (1 - tau) * target + tau * online``."""
    for pt, po in zip(target.parameters(), online.parameters()):
        pt.mul_(1.0 - tau).add_(po, alpha=tau)
