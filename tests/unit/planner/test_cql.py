"""Masked per-graph CQL loss against a direct computation on a hand-built batch."""

import math

import pytest
import torch
import torch.nn.functional as F
from mopor_maniskill.policies.planner.cql import cql_loss, graph_argmax, graph_logsumexp


def test_masked_cql_loss_matches_direct_computation():
    # graph 0: nodes 0..3 (valid 1, 2); graph 1: nodes 4..8 (valid 5, 6, 7)
    q = torch.tensor([9.0, 1.0, 2.0, 50.0, -3.0, 0.5, -1.0, 0.25, 40.0], requires_grad=True)
    valid = torch.tensor([0, 1, 1, 0, 0, 1, 1, 1, 0], dtype=torch.bool)
    batch = torch.tensor([0, 0, 0, 0, 1, 1, 1, 1, 1])
    actions = torch.tensor([2, 6])
    rewards = torch.tensor([-1.5, -0.5])
    dones = torch.tensor([0.0, 1.0])
    # next state of transition 0 only (transition 1 is terminal): nodes 0..2, valid 0 and 2
    qn_online = torch.tensor([0.1, 7.0, 0.3])
    qn_target = torch.tensor([-2.0, 5.0, -4.0])
    valid_n = torch.tensor([1, 0, 1], dtype=torch.bool)
    batch_n = torch.zeros(3, dtype=torch.long)
    next_of = torch.tensor([0, -1])
    gamma, alpha = 0.9, 0.7
    loss = cql_loss(q, valid, batch, actions, rewards, dones, qn_online, qn_target, valid_n, batch_n,
                    next_of, gamma, alpha)

    # direct: double DQN picks node 2 of s' by the online net (0.3 > 0.1, node 1 invalid), target -4.0
    y0 = -1.5 + gamma * -4.0
    y1 = -0.5
    td = F.smooth_l1_loss(torch.tensor([2.0, -1.0]), torch.tensor([y0, y1]))
    lse0 = math.log(math.exp(1.0) + math.exp(2.0))
    lse1 = math.log(math.exp(0.5) + math.exp(-1.0) + math.exp(0.25))
    cons = ((lse0 - 2.0) + (lse1 - (-1.0))) / 2
    assert loss.td_loss.item() == pytest.approx(float(td), rel=1e-6)
    assert loss.conservative_loss.item() == pytest.approx(cons, rel=1e-6)
    assert loss.total.item() == pytest.approx(float(td) + alpha * cons, rel=1e-6)
    loss.total.backward()
    assert q.grad[0] == 0 and q.grad[3] == 0 and q.grad[8] == 0  # masked nodes get no gradient


def test_graph_reductions_ignore_invalid_nodes():
    q = torch.tensor([5.0, 1.0, 3.0, 100.0, 2.0])
    valid = torch.tensor([0, 1, 1, 0, 0], dtype=torch.bool)
    batch = torch.tensor([0, 0, 0, 1, 1])
    assert graph_argmax(q, valid, batch, 2).tolist() == [2, -1]
    lse = graph_logsumexp(q, valid, batch, 2)
    assert float(lse[0]) == pytest.approx(math.log(math.exp(1) + math.exp(3)))
    assert math.isinf(float(lse[1]))
