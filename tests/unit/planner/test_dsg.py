"""The Directed State Graph: nodes, edge directions and attributes on a hand-built state."""

import numpy as np
import pytest
from mopor_maniskill.policies.planner.dsg import (
    LENGTH_SCALE_M,
    NODE_FEATURES,
    batch_from_data,
    build_dsg,
    collate,
)

from mopor_maniskill.core.planning import ObjectState, PlanningState


def _state():
    objs = (
        ObjectState("a", "cup", (1.0, 0.0), (4.0, 0.0)),
        ObjectState("b", "book", (0.0, 3.0), (0.0, 7.0), blocked=True),
        ObjectState("c", "apple", (2.0, 2.0), (2.0, 5.0), unseen=True, candidate_receptacles=("fridge",)),
        ObjectState("d", "pan", (9.0, 9.0), (9.0, 9.0), done=True),
    )
    return PlanningState((0.0, 0.0), objs, receptacle_positions={"fridge": (2.0, 2.0)})


def test_nodes_edges_and_directions():
    g = build_dsg(_state())
    assert g.object_ids == ["a", "b", "c"]  # done objects are left out
    data = g.to_data()
    n = 3
    assert data.x.shape == (2 * n + 1, len(NODE_FEATURES))
    assert data.edge_index.shape[1] == n + n + n * (n - 1)
    edges = {(int(s), int(t)): (int(k), float(d)) for s, t, k, d in
             zip(data.edge_index[0], data.edge_index[1], data.edge_type, data.edge_attr[:, 0])}
    src = {"a": 1, "b": 2, "c": 3}
    goal = {"a": 4, "b": 5, "c": 6}
    for o in "abc":
        assert edges[(0, src[o])][0] == 0  # agent -> every source
        assert edges[(src[o], goal[o])][0] == 1  # source -> own goal
        assert (goal[o], src[o]) not in edges
        assert (src[o], 0) not in edges
        for p in "abc":
            if p != o:
                assert edges[(goal[o], src[p])][0] == 2  # goal -> every other source
                assert (src[o], goal[p]) not in edges
    assert edges[(0, 1)][1] == pytest.approx(1.0 / LENGTH_SCALE_M)
    assert edges[(1, 4)][1] == pytest.approx(3.0 / LENGTH_SCALE_M)
    assert edges[(4, 2)][1] == pytest.approx(5.0 / LENGTH_SCALE_M)  # goal a (4,0) -> source b (0,3)
    assert data.valid.tolist() == [False, True, False, True, False, False, False]


def test_node_features_flags():
    g = build_dsg(_state())
    f = {name: k for k, name in enumerate(NODE_FEATURES)}
    x = g.x
    assert x[0, f["is_agent"]] == 1 and x[1:4, f["is_source"]].tolist() == [1, 1, 1]
    assert x[4:7, f["is_goal"]].tolist() == [1, 1, 1]
    assert x[2, f["blocked"]] == 1 and x[5, f["blocked"]] == 1
    assert x[3, f["unseen"]] == 1 and x[1, f["unseen"]] == 0
    assert x[4, f["rel_x"]] == pytest.approx(0.4)


def test_include_done_and_batches_agree():
    s = _state()
    assert build_dsg(s, include_done=True).n == 4
    g = build_dsg(s)
    a = collate([g, g])
    assert a.num_graphs == 2 and a.ptr.tolist() == [0, 7, 14]
    assert a.edge_index.shape[1] == 2 * 2 * 12  # forward + reversed copies, two graphs
    b = batch_from_data(g.to_data())
    one = collate([g])
    assert np.allclose(b.edge_attr.numpy(), one.edge_attr.numpy())
    assert (b.edge_index == one.edge_index).all()
