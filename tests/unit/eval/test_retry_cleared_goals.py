"""An object given up after failed carries is tried again once its goal is cleared."""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.eval.runner import EpisodeRunner
from mopor_maniskill.eval.task import EvalConfig


def _runner(goals: dict[str, tuple[float, float, float]], failed: dict[str, int]):
    objs = {oid: SimpleNamespace(goal=SimpleNamespace(centroid=g)) for oid, g in goals.items()}
    return SimpleNamespace(_abandoned=set(goals), _failed_carries=dict(failed),
                           config=EvalConfig(), wm=SimpleNamespace(object=objs.__getitem__))


def test_carrying_an_object_off_a_given_up_goal_retries_it_and_only_it():
    r = _runner({"cereal_box_0": (8.35, 7.55, 0.16), "far_0": (2.0, 2.0, 0.5), "unfound_0": (8.4, 7.5, 0.2)},
                {"cereal_box_0": 3, "far_0": 3})
    # the marker hidden on the cereal box's goal was just carried away from there
    EpisodeRunner._retry_cleared_goals(r, (8.40, 7.50, 0.09))
    assert r._abandoned == {"far_0", "unfound_0"}  # unfound_0 was given up as not found
    assert r._failed_carries["cereal_box_0"] == 0 and r._failed_carries["far_0"] == 3


def test_a_goal_on_another_shelf_above_is_not_cleared():
    r = _runner({"book_0": (1.0, 1.0, 1.2)}, {"book_0": 3})
    EpisodeRunner._retry_cleared_goals(r, (1.0, 1.0, 0.2))
    assert r._abandoned == {"book_0"}
