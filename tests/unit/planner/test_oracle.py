"""Held-Karp against brute force; OR-Tools and the assignment bound against the optimum."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mopor_maniskill.policies.planner.generator import FULL, PARTIAL, random_mdp
from mopor_maniskill.policies.planner.mdp import RearrangementMDP, run_episode
from mopor_maniskill.policies.planner.oracle import (
    Chain,
    ChainProblem,
    OraclePlanner,
    assignment_lower_bound,
    brute_force,
    chain_problem,
    held_karp,
    oracle_solution,
    ortools_atsp,
    path_cost,
    refine_order,
)

from mopor_maniskill.core.planning import EuclideanMetric, PickPlace, PlanningStateError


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


def test_the_oracle_beyond_held_karp_does_not_depend_on_the_clock(monkeypatch):
    """Past Held-Karp the routing stops after a number of solutions (OR-Tools' own clock is not
    Python's, so here it is only asked for the same answer twice) and the Or-opt refinement after
    a number of order costs, never on the wall clock by default: a clock that jumps a minute per
    reading (a machine loaded to a standstill) leaves the refinement's answer as it is."""
    import time as real_time

    from mopor_maniskill.policies.planner import oracle as oracle_module

    p = _problem(5, 20, with_preds=True)
    target = list(range(19, -1, -1))

    def cost(order):
        return float(sum(abs(order.index(j) - target.index(j)) for j in range(20)))

    quiet = ortools_atsp(p), refine_order(list(range(20)), cost, p.preds)
    ticks = iter(range(10 ** 9))
    monkeypatch.setattr(oracle_module.time, "perf_counter", lambda: 60.0 * next(ticks))
    assert (ortools_atsp(p), refine_order(list(range(20)), cost, p.preds)) == quiet
    assert quiet[1][0] < cost(list(range(20)))
    monkeypatch.setattr(oracle_module.time, "perf_counter", real_time.perf_counter)
    few = refine_order(list(range(20)), cost, p.preds, max_evaluations=5)
    assert few[0] > quiet[1][0], "the evaluation bound stops the refinement"
    assert ortools_atsp(p, solution_limit=1)[0] >= quiet[0][0] - 1e-9


def test_held_karp_names_a_precedence_cycle_or_an_unreachable_leg():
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


def _shelf_swap_mdp(start_done):
    """Two objects trading the two shelves of one cabinet (3 cm apart in the plane) and a third
    object across the room."""
    return RearrangementMDP(positions=np.array([[1.0, 1.0], [1.03, 1.0], [4.0, 4.0]]),
                            goals=np.array([[1.03, 1.0], [1.0, 1.0], [5.0, 5.0]]), agent_start=(0.0, 0.0),
                            block_radius_m=0.05, start_done=start_done)


def test_objects_trading_shelves_are_planned_when_the_start_says_they_are_misplaced():
    # in the plane both look home already: the oracle would leave them where they are
    assert _shelf_swap_mdp(None).start_done.tolist() == [True, True, False]
    assert len(oracle_solution(_shelf_swap_mdp(None)).order) == 1
    mdp = _shelf_swap_mdp([False, False, False])
    planner = OraclePlanner(mdp)
    r = run_episode(mdp, planner)
    assert r["success"] and r["n_steps"] == 4
    assert sorted(a.object_id for a in planner.plan if a.target == "goal") == ["obj0", "obj1", "obj2"]
    buffered = [a.object_id for a in planner.plan if a.target == "buffer"]
    assert len(buffered) == 1 and buffered[0] in ("obj0", "obj1")
    # a member is done once carried home, and not while it waits in its buffer
    mdp.reset()
    mdp.step(PickPlace(buffered[0], "buffer"))
    assert not mdp.done_mask.any()
    mdp.step(PickPlace("obj1" if buffered[0] == "obj0" else "obj0", "goal"))
    assert mdp.done_mask.tolist() == [buffered[0] == "obj1", buffered[0] == "obj0", False]


def test_start_done_must_name_every_object():
    with pytest.raises(PlanningStateError, match="start_done has 2 entries for 3 objects"):
        _shelf_swap_mdp([False, False])
