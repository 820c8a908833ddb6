"""Search bookkeeping: what counts as a try of a receptacle, and the order receptacles are offered in."""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.eval.runner import EpisodeRunner


def _runner():
    return SimpleNamespace(_tried={}, _unreached=set())


def test_a_receptacle_looked_at_is_tried_at_once():
    r = _runner()
    EpisodeRunner._count_try(r, "dice_set_0", "bedroom_0/bed_0", reached=True)
    assert r._tried == {"dice_set_0": {"bedroom_0/bed_0"}}


def test_a_drive_that_stops_short_allows_one_more_search_then_strikes_it_off():
    r = _runner()
    EpisodeRunner._count_try(r, "dice_set_0", "bedroom_0/bed_0", reached=False)
    assert r._tried == {}  # still offered: it was never looked at
    EpisodeRunner._count_try(r, "dice_set_0", "bedroom_0/bed_0", reached=False)
    assert r._tried == {"dice_set_0": {"bedroom_0/bed_0"}}


def test_the_retry_is_per_object():
    r = _runner()
    EpisodeRunner._count_try(r, "dice_set_0", "bedroom_0/bed_0", reached=False)
    EpisodeRunner._count_try(r, "marker_0", "bedroom_0/bed_0", reached=False)
    assert r._tried == {}


def _ranker(search: str):
    import numpy as np

    recs = [SimpleNamespace(receptacle_id=r) for r in ("living_room_0/tv_stand_0", "kitchen_0/counter_0",
                                                        "bedroom_0/bed_0", "bathroom_0/towel_shelf_0")]
    goal = SimpleNamespace(goal=SimpleNamespace(receptacle_id="living_room_0/tv_stand_0"))
    scores = {"living_room_0/tv_stand_0": 0.58, "kitchen_0/counter_0": 0.43, "bedroom_0/bed_0": 0.2,
              "bathroom_0/towel_shelf_0": 0.3}
    return SimpleNamespace(receptacles=recs, _searched=set(), _tried={}, method=SimpleNamespace(search=search),
                           _scores={"dice_set": scores}, wm=SimpleNamespace(object=lambda oid: SimpleNamespace(label="dice_set")),
                           spec=SimpleNamespace(object=lambda oid: goal), _random_order={},
                           rng=np.random.default_rng(0))


def test_the_goal_receptacle_is_searched_last_whatever_uodm_scores_it():
    r = _ranker("uodm")
    ranked = [rid for rid, _ in EpisodeRunner._candidates(r, "dice_set_0")]
    assert ranked == ["kitchen_0/counter_0", "bathroom_0/towel_shelf_0", "bedroom_0/bed_0",
                      "living_room_0/tv_stand_0"]


def test_random_search_also_leaves_the_goal_receptacle_for_last_and_keeps_its_order():
    r = _ranker("random")
    ranked = [rid for rid, _ in EpisodeRunner._candidates(r, "dice_set_0")]
    assert ranked[-1] == "living_room_0/tv_stand_0" and len(ranked) == 4
    again = [rid for rid, _ in EpisodeRunner._candidates(r, "dice_set_0")]
    assert again == ranked  # the object's random order is drawn once
