"""A buffer spot where the carried object did not settle is not asked for again: the spot keeps
later buffers clear of it and a buffer an episode planner promised there is withdrawn (seed
1313 multi-10-po episode 5: a pillow placed three times on one spot of a sofa, 9.8 cm off each
time, until the carry was given up and the towel whose goal it stood on with it)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.eval.runner import EpisodeRunner

PILLOW_GOAL = Box3D((2.0, 3.0, 0.55), (0.40, 0.40, 0.12), 0.0)


def _runner(planned=None, resolution=None):
    pillow = SimpleNamespace(object_id="pillow_0", goal=SimpleNamespace(box=PILLOW_GOAL, centroid=PILLOW_GOAL.center))
    r = SimpleNamespace(wm=SimpleNamespace(object={"pillow_0": pillow}.__getitem__), failed_buffers=[],
                        planned_buffers=dict(planned or {}))
    r._buffer_failed = EpisodeRunner._buffer_failed.__get__(r)
    return r


def test_a_failed_buffer_spot_is_remembered_as_the_objects_box_there_and_a_promise_withdrawn():
    promised = SimpleNamespace(position=(2.6, 3.1, 0.5), yaw=0.0, receptacle_id="sofa_0", surface_id="seat")
    r = _runner(planned={"pillow_0": promised})
    r._buffer_failed("pillow_0", np.array([2.6, 3.1, 0.5]), 0.3)
    [box] = r.failed_buffers
    assert box.center == (2.6, 3.1, 0.5) and box.size == PILLOW_GOAL.size and box.yaw == 0.3
    assert "pillow_0" not in r.planned_buffers
    # the next buffer is the resolution's, which was computed keeping clear of the failed spot
    cem = SimpleNamespace(is_buffer=True, resolved_goal=SimpleNamespace(
        position=(3.4, 2.2, 0.5), yaw=0.0, receptacle_id="sofa_0", surface_id="seat"))
    dst, target, _ = EpisodeRunner._buffer_target(r, "pillow_0", {"pillow_0": cem})
    assert dst == ("sofa_0", "seat") and tuple(target()) == (3.4, 2.2, 0.5)
