"""ours-prior: listed among the methods, builds the prior searcher, which ranks like the prior."""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.eval.ledgers import SearchLedger
from mopor_maniskill.eval.methods import get_method, method_names
from mopor_maniskill.eval.searchers import (
    PriorSearch,
    make_searcher,
    prior_scores,
    searcher_names,
    shared_prior,
)


def test_ours_prior_is_ours_with_the_prior_search():
    assert "ours-prior" in method_names() and "prior" in searcher_names()
    m, ours = get_method("ours-prior"), get_method("ours")
    assert (m.perception, m.planner) == (ours.perception, ours.planner)
    s = make_searcher(m.search)  # searches as ours does (uodm: the top rank first), with the prior's scores
    assert isinstance(s, PriorSearch) and s.scorer is prior_scores and s.order == "rank" and not s.algorithm1
    b = make_searcher("prior-belief")  # as uodm-belief: the belief and the index rule
    assert isinstance(b, PriorSearch) and b.scorer is prior_scores and b.order == "index" and b.algorithm1


def test_the_paper_methods_search_as_table1_and_the_belief_search_is_its_own_method():
    ours, rs, belief, rs_a1 = (make_searcher(get_method(m).search) for m in ("ours", "ours-rs", "ours-belief", "ours-rs-a1"))
    assert (ours.order, ours.algorithm1, rs.algorithm1) == ("rank", False, False)
    assert (belief.order, belief.algorithm1, rs_a1.algorithm1) == ("index", True, True)


def test_the_prior_search_in_rank_order_ranks_by_the_prior_with_the_goal_last():
    recs = [("kitchen_0/kitchen_cabinet_0", "kitchen", "kitchen_cabinet"), ("closet_0/shelf_0", "closet", "shelf"),
            ("kitchen_0/fridge_0", "kitchen", "fridge"), ("bedroom_0/bed_0", "bedroom", "bed")]
    # perception names each receptacle's room by its type, as UODM and the prior read it
    ep = SimpleNamespace(
        receptacles=[SimpleNamespace(receptacle_id=i, room=t, category=c) for i, t, c in recs],
        searches=SearchLedger(), agent=SimpleNamespace(goal_receptacle=lambda oid: "closet_0/shelf_0"),
        wm=SimpleNamespace(object=lambda oid: SimpleNamespace(label="mug")),
        outcome=SimpleNamespace(unseen_start=("mug_0",), planning_s=0.0), seed=0)
    s = PriorSearch(order="rank", algorithm1=False)  # the scorer's ranking itself (ours-prior: the index rule on it)
    s.start(ep)
    ranked = [rid for rid, _ in s.candidates(ep, "mug_0")]
    prior = shared_prior()
    expect = sorted((i for i, _, _ in recs if i != "closet_0/shelf_0"), key=lambda i: -prior.score(
        next(t for j, t, _ in recs if j == i), next(c for j, _, c in recs if j == i)))
    assert ranked == [*expect, "closet_0/shelf_0"]
    assert ep.outcome.planning_s > 0.0
