"""A search whose drive stops short of the receptacle is not yet a try of that receptacle."""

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
