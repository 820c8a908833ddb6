"""Held-Karp against brute force; OR-Tools and the assignment bound against the optimum."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mopor_maniskill.policies.planner.generator import FULL, PARTIAL, random_mdp
from mopor_maniskill.policies.planner.mdp import run_episode
from mopor_maniskill.policies.planner.oracle import (
    Chain,
    OraclePlanner,
    assignment_lower_bound,
    brute_force,
    chain_problem,
    held_karp,
    oracle_solution,
    ortools_atsp,
    path_cost,
)

from mopor_maniskill.core.planning import EuclideanMetric


def _problem(seed, n, with_preds):
    rng = np.random.default_rng(seed)
    chains = [Chain(i, tuple(rng.uniform(0, 10, 2)), tuple(rng.uniform(0, 10, 2))) for i in range(n)]
    preds = None
    if with_preds and n >= 3:
        preds = [set() for _ in range(n)]
        preds[2] = {0}
        preds[1] = {2}
    return chain_problem((5.0, 5.0), chains, EuclideanMetric(), preds)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), with_preds=st.booleans())
def test_held_karp_equals_brute_force(seed, n, with_preds):
    p = _problem(seed, n, with_preds)
    hk_cost, hk_order = held_karp(p)
    bf_cost, _ = brute_force(p)
    assert hk_cost == pytest.approx(bf_cost, rel=1e-9)
    assert path_cost(p, hk_order) == pytest.approx(hk_cost, rel=1e-9)


def test_ortools_and_lower_bound_bracket_the_optimum():
    for seed in range(3):
        p = _problem(seed, 9, with_preds=True)
        opt, _ = held_karp(p)
        ot, order = ortools_atsp(p, time_limit_s=0.5)
        assert ot >= opt - 1e-6 and ot <= 1.05 * opt
        assert path_cost(p, order) == pytest.approx(ot)
        assert assignment_lower_bound(p) <= opt + 1e-6


@pytest.mark.parametrize("cfg", [FULL, PARTIAL])
def test_oracle_solution_respects_collisions(cfg):
    mdp = random_mdp(cfg, np.random.default_rng(3), 10)
    sol = oracle_solution(mdp)
    assert sol.exact or len(sol.chains) > 12
    assert sol.lower_bound_m <= sol.ttl_m + 1e-6
    moved = [sol.chains[j].object_index for j in sol.order]
    assert sorted(set(moved)) == sorted(set(range(mdp.n)))


def test_oracle_planner_executes_its_plan():
    mdp = random_mdp(FULL, np.random.default_rng(4), 9)
    planner = OraclePlanner(mdp)
    r = run_episode(mdp, planner)
    assert r["success"] and r["ttl_m"] == pytest.approx(planner.solution.ttl_m)


def test_refine_order_improves_an_order_cost_and_keeps_precedences():
    from mopor_maniskill.policies.planner.oracle import refine_order

    target = [4, 3, 2, 1, 0]

    def cost(order):  # displacement from the target order: no pairwise metric can express it
        return sum(abs(order.index(j) - target.index(j)) for j in range(5))

    preds = (0, 1 << 0, 0, 0, 0)  # chain 1 only after chain 0
    best, order = refine_order([0, 1, 2, 3, 4], cost, preds, time_limit_s=5.0)
    assert sorted(order) == [0, 1, 2, 3, 4]
    assert order.index(0) < order.index(1)
    assert best == cost(order) < cost([0, 1, 2, 3, 4])
    # without precedences it reaches the target
    assert refine_order([0, 1, 2, 3, 4], cost, (), time_limit_s=5.0) == (0.0, target)


def test_held_karp_names_a_precedence_cycle_or_an_unreachable_leg():
    from mopor_maniskill.core.planning import PlanningStateError
    from mopor_maniskill.policies.planner.oracle import ChainProblem

    p = _problem(0, 4, False)
    cyclic = ChainProblem(p.start, p.cost, (1 << 1, 1 << 0, 0, 0))  # 0 after 1 and 1 after 0
    with pytest.raises(PlanningStateError, match=r"cycle among chains \[0, 1\]"):
        held_karp(cyclic)
    cost = p.cost.copy()
    cost[:, 3] = np.inf  # no leg can reach chain 3's source
    start = p.start.copy()
    start[3] = np.inf
    with pytest.raises(PlanningStateError, match=r"infinite cost .*reaches: \[3\]"):
        held_karp(ChainProblem(start, cost, (0, 0, 0, 0)))
