"""``ours-ge``: coverage exploration comes before rearrangement, as a greedy tour."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.planning import Search
from mopor_maniskill.core.world_model import ObjectEntry, WorldModel
from mopor_maniskill.eval.runner import EpisodeRunner, greedy_tour


def test_greedy_tour_always_goes_to_the_nearest_point_left():
    pts = np.array([[0.0, 0.0], [5.0, 0.0], [1.0, 0.0], [2.5, 0.0], [-1.5, 0.0]])
    d = np.abs(pts[:, None, 0] - pts[None, :, 0])
    # from 0: 1.0 (k=2), then 2.5 (k=3), then 5.0 is 2.5 away and -1.5 is 4.0: 5.0, then -1.5
    assert greedy_tour(d) == [2, 3, 1, 4]
    d[0, 2] = d[2, 0] = d[3, 2] = d[2, 3] = d[1, 2] = d[2, 1] = d[4, 2] = d[2, 4] = np.inf
    assert greedy_tour(d)[-1] == 2  # unreachable last


def _world(seen_ids):
    entries = [ObjectEntry(oid, "cup", (float(k), 0.0, 0.8), Box3D((float(k), 0.0, 0.8), (0.1, 0.1, 0.1)))
               for k, oid in enumerate(["cup_0", "cup_1"])]
    wm = WorldModel.from_goal_state((0.0, 0.0, 0.0), entries, [])
    return wm.with_observations([e for e in entries if e.object_id in seen_ids])


def _runner(search, next_view=0, views=2, abandoned=()):
    return SimpleNamespace(method=SimpleNamespace(search=search), _next_view=next_view,
                           _viewpoints=[(1.0, 1.0)] * views, _abandoned=set(abandoned),
                           _view_anchor=lambda k: f"rec_{k}")


def test_coverage_explores_while_an_object_is_unseen_and_a_viewpoint_is_left():
    wm = _world({"cup_0"})  # cup_1 unseen; cup_0 visible and movable, but exploration goes first
    assert wm.object("cup_1").status == "unseen"
    assert EpisodeRunner._exploration_step(_runner("coverage"), wm) == Search("cup_1", "rec_0")
    assert EpisodeRunner._exploration_step(_runner("coverage", next_view=1), wm) == Search("cup_1", "rec_1")
    # the tour is over, or nothing is unseen (or left to look for): the planner decides
    assert EpisodeRunner._exploration_step(_runner("coverage", next_view=2), wm) is None
    assert EpisodeRunner._exploration_step(_runner("coverage"), _world({"cup_0", "cup_1"})) is None
    assert EpisodeRunner._exploration_step(_runner("coverage", abandoned={"cup_1"}), wm) is None
    # the other search policies interleave search and rearrangement through the planner
    for search in ("uodm", "random", "oracle"):
        assert EpisodeRunner._exploration_step(_runner(search), wm) is None
