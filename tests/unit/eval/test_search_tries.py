"""Search bookkeeping: what counts as a try of a receptacle, and the order receptacles are offered in."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.belief import LocationBelief
from mopor_maniskill.eval.ledgers import SearchLedger
from mopor_maniskill.eval.searchers import RandomSearch, UODMSearch


def test_a_receptacle_looked_at_is_tried_at_once():
    s = SearchLedger()
    s.count_try("dice_set_0", "bedroom_0/bed_0", reached=True)
    assert s.tried == {"dice_set_0": {"bedroom_0/bed_0"}}


def test_a_drive_that_stops_short_allows_one_more_search_then_strikes_it_off():
    s = SearchLedger()
    s.count_try("dice_set_0", "bedroom_0/bed_0", reached=False)
    assert s.tried == {}  # still offered: it was never looked at
    s.count_try("dice_set_0", "bedroom_0/bed_0", reached=False)
    assert s.tried == {"dice_set_0": {"bedroom_0/bed_0"}}


def test_the_retry_is_per_object():
    s = SearchLedger()
    s.count_try("dice_set_0", "bedroom_0/bed_0", reached=False)
    s.count_try("marker_0", "bedroom_0/bed_0", reached=False)
    assert s.tried == {}


def test_receptacles_seen_empty_are_skipped_until_all_are_then_only_tries_are():
    s = SearchLedger()
    recs = ["a", "b", "c"]
    s.mark_empty("a")
    s.count_try("cup_0", "b", reached=True)
    assert s.left_for("cup_0", recs) == ["c"]
    s.mark_empty("c")
    assert s.left_for("cup_0", recs) == ["a", "c"]  # second pass: every receptacle but the try
    assert s.searched == set()


RECS = ("living_room_0/tv_stand_0", "kitchen_0/counter_0", "bedroom_0/bed_0", "bathroom_0/towel_shelf_0")


def _episode():
    return SimpleNamespace(receptacles=[SimpleNamespace(receptacle_id=r) for r in RECS], searches=SearchLedger(),
                           wm=SimpleNamespace(object=lambda oid: SimpleNamespace(label="dice_set")),
                           agent=SimpleNamespace(goal_receptacle=lambda oid: "living_room_0/tv_stand_0"), seed=0,
                           ctx=SimpleNamespace(coverage=None), outcome=SimpleNamespace(unseen_start=frozenset()))


def test_the_goal_receptacle_is_searched_last_whatever_uodm_scores_it():
    s = UODMSearch(order="rank")  # the paper's ordering (the index rule weighs the goal receptacle in its prior)
    s.scores = {"dice_set": {"living_room_0/tv_stand_0": 0.58, "kitchen_0/counter_0": 0.43, "bedroom_0/bed_0": 0.2,
                             "bathroom_0/towel_shelf_0": 0.3}}
    ranked = [rid for rid, _ in s.candidates(_episode(), "dice_set_0")]
    assert ranked == ["kitchen_0/counter_0", "bathroom_0/towel_shelf_0", "bedroom_0/bed_0",
                      "living_room_0/tv_stand_0"]


def test_random_search_also_leaves_the_goal_receptacle_for_last_and_keeps_its_order():
    ep = _episode()
    s = RandomSearch()
    s.start(ep)
    ranked = [rid for rid, _ in s.candidates(ep, "dice_set_0")]
    assert ranked[-1] == "living_room_0/tv_stand_0" and sorted(ranked) == sorted(RECS)
    again = [rid for rid, _ in s.candidates(ep, "dice_set_0")]
    assert again == ranked  # the object's random order is drawn once
    other = RandomSearch()
    other.start(ep)
    assert [rid for rid, _ in other.candidates(ep, "dice_set_0")] == ranked  # seeded by the episode


class _Coverage:
    """A coverage stand-in: the share of each receptacle seen, whatever the object."""

    def __init__(self, seen):
        self.seen = dict(seen)

    def covered_fraction(self, rid, size):
        return self.seen.get(rid, 0.0)


def _episode_with_coverage(seen):
    ep = _episode()
    box = SimpleNamespace(size=(0.1, 0.1, 0.1))
    ep.wm = SimpleNamespace(object=lambda oid: SimpleNamespace(label="dice_set", goal=SimpleNamespace(box=box)))
    ep.ctx = SimpleNamespace(coverage=_Coverage(seen))
    return ep


def test_a_receptacle_seen_empty_leaves_the_candidates_of_random_search_too():
    ep = _episode_with_coverage({"kitchen_0/counter_0": 0.95, "bedroom_0/bed_0": 0.5})
    s = RandomSearch()
    s.start(ep)
    ranked = [rid for rid, _ in s.candidates(ep, "dice_set_0")]
    assert "kitchen_0/counter_0" not in ranked  # seen whole: Algorithm 1, line 24
    assert "bedroom_0/bed_0" in ranked  # half seen: still a candidate (its belief is lower)
    legacy = RandomSearch(algorithm1=False)
    legacy.start(ep)
    assert "kitchen_0/counter_0" in [rid for rid, _ in legacy.candidates(ep, "dice_set_0")]


def test_when_every_receptacle_was_seen_empty_all_come_back():
    ep = _episode_with_coverage({r: 1.0 for r in RECS})
    s = RandomSearch()
    s.start(ep)
    assert sorted(rid for rid, _ in s.candidates(ep, "dice_set_0")) == sorted(RECS)


class _StraightLines:
    def distances_from(self, source, targets):
        t = np.asarray(targets, float).reshape(-1, 2)
        return np.hypot(t[:, 0] - source[0], t[:, 1] - source[1])


def _belief_episode(beliefs, where):
    """Unseen objects with beliefs, receptacles at ``where`` (id -> xy), the agent at the origin."""
    objs = {oid: SimpleNamespace(object_id=oid, label="thing", location=b, status="unseen", current=None,
                                 goal=SimpleNamespace(box=SimpleNamespace(size=(0.1, 0.1, 0.1))))
            for oid, b in beliefs.items()}
    wm = SimpleNamespace(object=lambda oid: objs[oid], unseen=tuple(objs.values()), visible=())
    recs = [SimpleNamespace(receptacle_id=r, centroid=(x, y, 0.5), articulated=False) for r, (x, y) in where.items()]
    return SimpleNamespace(receptacles=recs, searches=SearchLedger(), wm=wm,
                           agent=SimpleNamespace(goal_receptacle=lambda o: "elsewhere"),
                           seed=0, abandoned=set(), outcome=SimpleNamespace(n_steps=0, unseen_start=frozenset()),
                           ctx=SimpleNamespace(coverage=None), geodesics=_StraightLines(), pose=lambda: (0.0, 0.0, 0.0))


def test_the_index_rule_searches_a_near_receptacle_that_serves_two_objects_first():
    where = {"near": (3.0, 0.0), "far": (12.0, 0.0), "farther": (20.0, 0.0)}
    beliefs = {"cup_0": LocationBelief("cup_0", {"near": 0.35, "far": 0.40, "farther": 0.25}),
               "book_0": LocationBelief("book_0", {"near": 0.5, "far": 0.1, "farther": 0.4})}
    ep = _belief_episode(beliefs, where)
    s = UODMSearch(scorer=lambda episode, labels: {}, node="index")
    assert s.candidates(ep, "cup_0")[0][0] == "near"
    # the planner's node sits at the most probable receptacle; the search goes where the index says
    probable = UODMSearch(scorer=lambda episode, labels: {})
    assert probable.candidates(ep, "cup_0")[0][0] == "far"
    assert probable.by_index(ep, "cup_0", list(where))[0][0] == "near"
