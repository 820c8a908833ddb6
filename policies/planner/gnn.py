"""Graph Q-network over the DSG: GATv2 message passing with edge attributes, a Q value per
source node (one action per object), valid for any number of objects.

``Q(s, a_k) = prior_k + A(h_src_k, h_goal_k, h_agent, mean h) + V(s)``:

- ``prior_k = -(agent -> source_k + source_k -> goal_k)`` (scaled): the immediate reward of the
  pick-place, known exactly from the edge attributes, so the network learns the cost-to-go.
- ``A``: an MLP head per source node.
- ``V(s)``: a sum over source nodes (the cost-to-go grows with the number of objects left);
  it does not change the argmax but carries the TD target's magnitude.

Attention (softmax over incoming edges) keeps node updates on the same scale for 5 or 100
objects; edges are used both ways (a reversed copy with a flag), so a goal node also hears
about the sources it leads to.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch_geometric.nn import GATv2Conv
from torch_geometric.utils import scatter

from .dsg import EDGE_DIM, NODE_DIM, NODE_FEATURES, GraphBatch


@dataclass(frozen=True)
class QNetConfig:
    """Q-network shape."""

    hidden: int = 48
    """width of node embeddings."""
    layers: int = 3
    """message-passing rounds."""
    heads: int = 1
    """attention heads per round (averaged)."""


class DSGQNet(nn.Module):
    """Per-source-node Q values on a :class:`GraphBatch`.

    ``node_features``: the node-feature layout its inputs must be built in (one of
    :data:`.dsg.NODE_LAYOUTS`; the checkpoint records it)."""

    def __init__(self, cfg: QNetConfig = QNetConfig(), node_features: tuple[str, ...] = NODE_FEATURES):
        super().__init__()
        self.cfg = cfg
        self.node_features = tuple(node_features)
        h = cfg.hidden
        self.encode = nn.Sequential(nn.Linear(NODE_DIM, h), nn.ReLU(), nn.Linear(h, h))
        self.convs = nn.ModuleList(
            GATv2Conv(h, h, heads=cfg.heads, concat=False, edge_dim=EDGE_DIM, add_self_loops=False)
            for _ in range(cfg.layers))
        self.norms = nn.ModuleList(nn.LayerNorm(h) for _ in range(cfg.layers))
        self.ffns = nn.ModuleList(nn.Sequential(nn.Linear(h, h), nn.ReLU(), nn.Linear(h, h)) for _ in range(cfg.layers))
        self.advantage = nn.Sequential(nn.Linear(4 * h, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, 1))
        self.value = nn.Sequential(nn.Linear(3 * h, h), nn.ReLU(), nn.Linear(h, 1))

    def config_dict(self) -> dict:
        return asdict(self.cfg)

    def forward(self, g: GraphBatch) -> torch.Tensor:
        """Q for every node (only source nodes are meaningful; mask with ``g.valid``)."""
        h = self.encode(g.x)
        for conv, norm, ffn in zip(self.convs, self.norms, self.ffns):
            h = norm(h + conv(h, g.edge_index, g.edge_attr))
            h = h + ffn(h)
        is_src = g.x[:, 1] > 0.5
        src = torch.nonzero(is_src).squeeze(1)
        sizes = g.ptr[1:] - g.ptr[:-1]
        n_obj = (sizes - 1) // 2
        gb = g.batch[src]
        goal = src + n_obj[gb]
        agent_h = h[g.ptr[:-1]]
        mean_h = scatter(h, g.batch, dim=0, dim_size=g.num_graphs, reduce="mean")
        ctx = torch.cat([agent_h, mean_h], 1)
        adv = self.advantage(torch.cat([h[src], h[goal], ctx[gb]], 1)).squeeze(1)
        prior = -(g.x[src, 10] + g.x[src, 11])
        per_node_v = self.value(torch.cat([h[src], ctx[gb]], 1)).squeeze(1)
        v = scatter(per_node_v, gb, dim=0, dim_size=g.num_graphs, reduce="sum")
        q = torch.zeros(h.shape[0], dtype=h.dtype)
        q = q.index_put((src,), prior + adv + v[gb])
        return q
