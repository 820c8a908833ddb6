"""ours-prior: listed among the methods, builds the prior searcher, which ranks like the prior."""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.eval.ledgers import SearchLedger
from mopor_maniskill.eval.methods import get_method, method_names
from mopor_maniskill.eval.searchers import (
    OURS_RS_V0,
    OURS_V0,
    PriorSearch,
    RandomSearch,
    make_searcher,
    prior_scores,
    searcher_names,
    shared_prior,
)


def test_ours_prior_is_ours_with_the_prior_search():
    assert "ours-prior" in method_names() and "prior" in searcher_names()
    m, ours = get_method("ours-prior"), get_method("ours")
    assert (m.perception, m.planner) == (ours.perception, ours.planner)
    s = make_searcher(m.search)  # searches as ours does (the belief and the index rule), with the prior's scores
    assert isinstance(s, PriorSearch) and s.scorer is prior_scores and s.order == "index" and s.algorithm1
    v0 = make_searcher("prior")  # as uodm: the top rank first, no belief
    assert isinstance(v0, PriorSearch) and v0.scorer is prior_scores and v0.order == "rank" and not v0.algorithm1


def test_the_paper_methods_search_by_belief_with_algorithm1_and_the_v0_searches_stay_for_comparison():
    ours, gt, hp, rs = (make_searcher(get_method(m).search) for m in ("ours", "ours-gt", "ours-hp", "ours-rs"))
    assert all((s.order, s.algorithm1) == ("index", True) for s in (ours, gt, hp))
    assert isinstance(rs, RandomSearch) and rs.algorithm1
    v0, rs_v0 = make_searcher(OURS_V0.search), make_searcher(OURS_RS_V0.search)
    assert (v0.order, v0.algorithm1, rs_v0.algorithm1) == ("rank", False, False)
    assert "ours-belief" not in method_names() and "ours-rs-a1" not in method_names()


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


def test_the_belief_prior_weights_the_receptacles_holding_the_other_objects_goals_as_the_agent_saw_them():
    goals = {"mug_0": "kitchen_0/fridge_0", "cup_0": "bedroom_0/bed_0", "pen_0": None}
    ep = SimpleNamespace(agent=SimpleNamespace(goal_receptacle=goals.get),
                         wm=SimpleNamespace(objects=[SimpleNamespace(object_id=o) for o in goals]))
    assert PriorSearch.goal_hosts(ep, "mug_0") == {"bedroom_0/bed_0"}
    assert PriorSearch.goal_hosts(ep, "pen_0") == {"kitchen_0/fridge_0", "bedroom_0/bed_0"}
