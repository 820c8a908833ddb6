"""The Directed State Graph (DSG) of a PlanningState.

Nodes: ``0`` the agent, ``1..n`` a source node per object (current or predicted position),
``n+1..2n`` a goal node per object (goal or buffer), for the ``n`` objects that are not done.
Directed edges: agent -> every source; source ``i`` -> goal ``i``; goal ``i`` -> every other
source ``j``. Edge attribute: the travel distance (the state's metric, geodesic in real
layouts). Node features: node type, position relative to the agent, flags (unseen, blocked,
buffer, done, occupies another's goal), the two distances a pick-place of this object
costs (agent -> source, source -> goal), all lengths divided by ``LENGTH_SCALE_M``, and the
length of an unseen object's candidate list, ``log(1 + n) / log(1 + CANDIDATES_SCALE)`` capped
at 1 (feature ``candidates_log``): bounded, so the ~20 receptacles of a run-time list and the
1-3 left late in a search lie in the same range the network was trained on.

A network records the node features it was trained with (``DSGQNet.node_features``); the one
older layout, :data:`NODE_FEATURES_V1` (``n_candidates``: the count divided by 3, unbounded),
is still built for checkpoints trained on it.

The arrays form (:class:`DSGArrays`) is what training stores; :func:`collate` batches many of
them straight into tensors; :meth:`DSGArrays.to_data` gives a ``torch_geometric.data.Data``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
from torch_geometric.data import Data

from mopor_maniskill.core.planning import PlanningState, points_array

LENGTH_SCALE_M = 10.0
NODE_TYPES = ("agent", "source", "goal")
CANDIDATES_SCALE = 64
"""candidate lists this long (or longer) give ``candidates_log`` = 1."""
_BASE_FEATURES = (
    "is_agent", "is_source", "is_goal", "rel_x", "rel_y", "unseen", "blocked", "buffer", "done",
    "occupies_goal", "agent_to_source", "carry",
)
NODE_FEATURES = (*_BASE_FEATURES, "candidates_log")
"""The node features this code trains with."""
NODE_FEATURES_V1 = (*_BASE_FEATURES, "n_candidates")
"""The layout of checkpoints trained before ``candidates_log`` (count / 3, unbounded)."""
NODE_LAYOUTS = (NODE_FEATURES, NODE_FEATURES_V1)
"""Every node-feature layout this code can build (a checkpoint must name one of them)."""
EDGE_TYPES = ("agent_source", "source_goal", "goal_source")
EDGE_FEATURES = ("distance", "agent_source", "source_goal", "goal_source", "reversed")
NODE_DIM = len(NODE_FEATURES)
EDGE_DIM = len(EDGE_FEATURES)


@dataclass
class DSGArrays:
    """One DSG as numpy arrays (float32).

    x: (2n+1, NODE_DIM) node features. d_agent: (n,) agent -> source distances / scale.
    carry: (n,) source -> goal. d_goal_src: (n, n) goal i -> source j (diagonal unused).
    valid: (n,) which source nodes are valid actions. object_ids: the object of source node k.
    """

    x: np.ndarray
    d_agent: np.ndarray
    carry: np.ndarray
    d_goal_src: np.ndarray
    valid: np.ndarray
    object_ids: list[str]

    @property
    def n(self) -> int:
        return len(self.object_ids)

    def to_data(self):
        """A ``torch_geometric.data.Data`` with ``x``, ``edge_index``, ``edge_attr`` (distance /
        scale), ``edge_type``, ``valid`` (per node; only source nodes can be true) and
        ``object_ids``."""
        ei, et = _edge_template(self.n)
        return Data(x=torch.from_numpy(self.x), edge_index=torch.from_numpy(ei),
                    edge_attr=torch.from_numpy(_edge_distances(self))[:, None],
                    edge_type=torch.from_numpy(et), valid=torch.from_numpy(_node_valid(self)),
                    object_ids=list(self.object_ids))


@lru_cache(maxsize=256)
def _edge_template_cached(n: int) -> tuple[bytes, bytes]:
    src_nodes = np.arange(1, n + 1)
    goal_nodes = np.arange(n + 1, 2 * n + 1)
    a = np.stack([np.zeros(n, dtype=np.int64), src_nodes])
    b = np.stack([src_nodes, goal_nodes])
    gi, sj = np.nonzero(~np.eye(n, dtype=bool))
    c = np.stack([goal_nodes[gi], src_nodes[sj]])
    ei = np.concatenate([a, b, c], 1).astype(np.int64)
    et = np.concatenate([np.zeros(n), np.ones(n), np.full(len(gi), 2)]).astype(np.int64)
    return ei.tobytes(), et.tobytes()


def _edge_template(n: int) -> tuple[np.ndarray, np.ndarray]:
    ei, et = _edge_template_cached(n)
    return np.frombuffer(ei, dtype=np.int64).reshape(2, -1).copy(), np.frombuffer(et, dtype=np.int64).copy()


def _edge_distances(g: DSGArrays) -> np.ndarray:
    gi, sj = np.nonzero(~np.eye(g.n, dtype=bool))
    return np.concatenate([g.d_agent, g.carry, g.d_goal_src[gi, sj]]).astype(np.float32)


def _node_valid(g: DSGArrays) -> np.ndarray:
    return np.concatenate([[False], g.valid, np.zeros(g.n, dtype=bool)])


def candidates_feature(ncand: np.ndarray, node_features: tuple[str, ...] = NODE_FEATURES) -> np.ndarray:
    """The candidate-list feature of the layout ``node_features`` for list lengths ``ncand``."""
    ncand = np.asarray(ncand, dtype=np.float32)
    if node_features[-1] == "n_candidates":
        return ncand / 3.0
    return np.minimum(np.log1p(ncand) / np.log1p(CANDIDATES_SCALE), 1.0).astype(np.float32)


def build_dsg(state: PlanningState, include_done: bool = False,
              node_features: tuple[str, ...] = NODE_FEATURES) -> DSGArrays:
    """The DSG of ``state``; done objects are left out unless ``include_done``; node features in
    the layout ``node_features`` (one of :data:`NODE_LAYOUTS`)."""
    objs = [o for o in state.objects if include_done or not o.done]
    n = len(objs)
    m = state.metric
    agent = points_array([state.agent_position])
    src = points_array([o.source_position for o in objs])
    dst = points_array([o.goal_position for o in objs])
    d_agent = m.pairwise(agent, src)[0] if n else np.zeros(0)
    d_goal_src = m.pairwise(dst, src) if n else np.zeros((0, 0))
    carry = _carry(m, src, dst)
    flags = np.array([[o.unseen, o.blocked, o.buffer, o.done, bool(o.occupies_goal_of)] for o in objs],
                     dtype=np.float32).reshape(n, 5)
    ncand = np.array([len(o.candidate_receptacles) for o in objs], dtype=np.float32)
    valid = np.array([o.actionable for o in objs], dtype=bool)
    return assemble_dsg(agent[0], src, dst, flags, ncand, d_agent, carry, d_goal_src, valid,
                        [o.object_id for o in objs], node_features)


def _carry(m, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Source k -> goal k for every k (one pairwise call per object)."""
    return np.array([m.pairwise(src[k:k + 1], dst[k:k + 1])[0, 0] for k in range(len(src))]) if len(src) else np.zeros(0)


def assemble_dsg(agent: np.ndarray, src: np.ndarray, dst: np.ndarray, flags: np.ndarray, ncand: np.ndarray,
                 d_agent: np.ndarray, carry: np.ndarray, d_goal_src: np.ndarray, valid: np.ndarray,
                 object_ids: list[str], node_features: tuple[str, ...] = NODE_FEATURES) -> DSGArrays:
    """A DSG from positions (metres), flags ``(n, 5)`` (unseen, blocked, buffer, done,
    occupies_goal), candidate counts and distances in metres; node features in the layout
    ``node_features``."""
    if tuple(node_features) not in NODE_LAYOUTS:
        raise ValueError(f"node features {list(node_features)!r} are none of this code's layouts")
    n = len(object_ids)
    s = LENGTH_SCALE_M
    x = np.zeros((2 * n + 1, NODE_DIM), dtype=np.float32)
    x[0, 0] = 1.0
    if n:
        for block, pts, t in ((slice(1, n + 1), src, 1), (slice(n + 1, 2 * n + 1), dst, 2)):
            x[block, t] = 1.0
            x[block, 3:5] = (pts - agent[None]) / s
            x[block, 5:10] = flags
            x[block, 10] = d_agent / s
            x[block, 11] = carry / s
            x[block, 12] = candidates_feature(ncand, tuple(node_features))
    return DSGArrays(x=x, d_agent=(np.asarray(d_agent) / s).astype(np.float32),
                     carry=(np.asarray(carry) / s).astype(np.float32),
                     d_goal_src=(np.asarray(d_goal_src) / s).astype(np.float32).reshape(n, n),
                     valid=np.asarray(valid, dtype=bool), object_ids=list(object_ids))


@dataclass
class GraphBatch:
    """Many DSGs as one disjoint graph: ``batch[v]`` is the graph of node ``v``; ``ptr[g]`` the
    first node of graph ``g``; ``valid`` per node. Edges carry ``EDGE_FEATURES`` (forward edges
    and their reversed copies, so messages flow both ways)."""

    x: torch.Tensor
    edge_index: torch.Tensor
    edge_attr: torch.Tensor
    batch: torch.Tensor
    ptr: torch.Tensor
    valid: torch.Tensor
    num_graphs: int


def collate(graphs: list[DSGArrays]) -> GraphBatch:
    xs, eis, eas, batch, valid = [], [], [], [], []
    ptr = [0]
    off = 0
    for g_i, g in enumerate(graphs):
        ei, et = _edge_template(g.n)
        xs.append(g.x)
        eis.append(ei + off)
        feat = np.zeros((ei.shape[1], EDGE_DIM), dtype=np.float32)
        feat[:, 0] = _edge_distances(g)
        feat[np.arange(len(et)), 1 + et] = 1.0
        eas.append(feat)
        nn_ = g.x.shape[0]
        batch.append(np.full(nn_, g_i, dtype=np.int64))
        valid.append(_node_valid(g))
        off += nn_
        ptr.append(off)
    ei = np.concatenate(eis, 1)
    ea = np.concatenate(eas, 0)
    rev = ea.copy()
    rev[:, 4] = 1.0
    return GraphBatch(
        x=torch.from_numpy(np.concatenate(xs, 0)),
        edge_index=torch.from_numpy(np.concatenate([ei, ei[::-1]], 1).copy()),
        edge_attr=torch.from_numpy(np.concatenate([ea, rev], 0)),
        batch=torch.from_numpy(np.concatenate(batch)),
        ptr=torch.tensor(ptr, dtype=torch.long),
        valid=torch.from_numpy(np.concatenate(valid)),
        num_graphs=len(graphs),
    )


def batch_from_data(data) -> GraphBatch:
    """A :class:`GraphBatch` from a torch-geometric ``Data``/``Batch`` made by ``to_data``."""
    n_nodes = data.x.shape[0]
    et = data.edge_type
    ea = torch.zeros(et.shape[0], EDGE_DIM)
    ea[:, 0] = data.edge_attr[:, 0]
    ea[torch.arange(et.shape[0]), 1 + et] = 1.0
    rev = ea.clone()
    rev[:, 4] = 1.0
    batch = data.batch if getattr(data, "batch", None) is not None else torch.zeros(n_nodes, dtype=torch.long)
    num_graphs = int(batch.max()) + 1 if n_nodes else 0
    ptr = getattr(data, "ptr", None)
    if ptr is None:
        ptr = torch.tensor([0, n_nodes])
    return GraphBatch(x=data.x, edge_index=torch.cat([data.edge_index, data.edge_index.flip(0)], 1),
                      edge_attr=torch.cat([ea, rev], 0), batch=batch, ptr=ptr, valid=data.valid,
                      num_graphs=num_graphs)
