"""ours-prior: listed among the methods, builds the prior searcher, which ranks like the prior."""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.eval.ledgers import SearchLedger
from mopor_maniskill.eval.methods import get_method, method_names
from mopor_maniskill.eval.prior_search import PriorSearch, prior_scores, shared_prior
from mopor_maniskill.eval.searchers import make_searcher, searcher_names


def test_ours_prior_is_ours_with_the_prior_search():
    assert "ours-prior" in method_names() and "prior" in searcher_names()
    m, ours = get_method("ours-prior"), get_method("ours")
    assert (m.perception, m.planner) == (ours.perception, ours.planner)
    s = make_searcher(m.search)
    assert isinstance(s, PriorSearch) and s.scorer is prior_scores and s.order == "index"


def test_the_prior_search_in_rank_order_ranks_by_the_prior_with_the_goal_last():
    recs = [("kitchen_0/kitchen_cabinet_0", "kitchen", "kitchen_cabinet"), ("closet_0/shelf_0", "closet", "shelf"),
            ("kitchen_0/fridge_0", "kitchen", "fridge"), ("bedroom_0/bed_0", "bedroom", "bed")]
    goal = SimpleNamespace(goal=SimpleNamespace(receptacle_id="closet_0/shelf_0"))
    ep = SimpleNamespace(
        receptacles=[SimpleNamespace(receptacle_id=i, room=i.split("/")[0], category=c) for i, _, c in recs],
        searches=SearchLedger(), spec=SimpleNamespace(
            object=lambda oid: goal, layout=SimpleNamespace(rooms=[SimpleNamespace(id=i.split("/")[0], type=t)
                                                                   for i, t, _ in recs])),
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
