"""The coverage tour (`...:OURS_GE_TOUR`, `ours-ge` before the frontier exploration): exploration before rearrangement, as a greedy tour."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.planning import Search
from mopor_maniskill.eval.searchers import CoverageSearch, greedy_tour, make_searcher


def test_greedy_tour_always_goes_to_the_nearest_point_left():
    pts = np.array([[0.0, 0.0], [5.0, 0.0], [1.0, 0.0], [2.5, 0.0], [-1.5, 0.0]])
    d = np.abs(pts[:, None, 0] - pts[None, :, 0])
    # from 0: 1.0 (k=2), then 2.5 (k=3), then 5.0 is 2.5 away and -1.5 is 4.0: 5.0, then -1.5
    assert greedy_tour(d) == [2, 3, 1, 4]
    d[0, 2] = d[2, 0] = d[3, 2] = d[2, 3] = d[1, 2] = d[2, 1] = d[4, 2] = d[2, 4] = np.inf
    assert greedy_tour(d)[-1] == 2  # unreachable last


def _coverage(next_view=0):
    s = CoverageSearch()
    s.viewpoints = [(1.0, 1.0), (4.0, 1.0)]
    s.next_view = next_view
    return s


EPISODE = SimpleNamespace(receptacles=[SimpleNamespace(receptacle_id="rec_a", centroid=(1.0, 1.2, 0.5)),
                                       SimpleNamespace(receptacle_id="rec_b", centroid=(4.2, 1.0, 0.5))])


def test_coverage_explores_while_an_object_is_unseen_and_a_viewpoint_is_left():
    # the viewpoint stands in as the receptacle nearest to it
    assert _coverage().exploration_step(EPISODE, ["cup_1"]) == Search("cup_1", "rec_a")
    assert _coverage(next_view=1).exploration_step(EPISODE, ["cup_1"]) == Search("cup_1", "rec_b")
    # the tour is over, or nothing is unseen (or left to look for): the planner decides
    assert _coverage(next_view=2).exploration_step(EPISODE, ["cup_1"]) is None
    assert _coverage().exploration_step(EPISODE, []) is None


def test_coverage_offers_the_next_viewpoint_as_the_only_candidate_then_nothing():
    s = _coverage()
    assert s.candidates(EPISODE, "cup_1") == (("rec_a", 0.0),)
    assert s.receptacle_positions(EPISODE, {"rec_a": (1.0, 1.2)})["rec_a"] == (1.0, 1.0)
    s.next_view = 2
    assert s.exhausted(EPISODE) and s.candidates(EPISODE, "cup_1") == ()  # the runner gives the object up


def test_the_other_strategies_interleave_search_and_rearrangement_through_the_planner():
    for name in ("uodm", "random", "oracle"):
        assert make_searcher(name).exploration_step(EPISODE, ["cup_1"]) is None
    assert make_searcher("oracle").full_knowledge and not make_searcher("uodm").full_knowledge
