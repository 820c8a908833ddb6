"""A belief search's look ends when the sought object is seen or its receptacle is seen empty."""

from __future__ import annotations

from types import SimpleNamespace

from mopor_maniskill.core.planning import Search
from mopor_maniskill.eval import searchers
from mopor_maniskill.eval.searchers import RandomSearch


def _episode(covered: dict[str, float], seen: set[str]):
    box = SimpleNamespace(size=(0.1, 0.1, 0.1))
    obj = SimpleNamespace(object_id="mug_0", goal=SimpleNamespace(box=box), status="unseen")
    return SimpleNamespace(
        ctx=SimpleNamespace(coverage=SimpleNamespace(covered_fraction=lambda rid, size: covered.get(rid, 0.0))),
        current_perceiver=SimpleNamespace(memory=SimpleNamespace(seen=lambda kind: set(seen))),
        wm=SimpleNamespace(unseen=[obj], object=lambda oid: obj), observe=lambda: None)


def _stop_of(monkeypatch, search, episode):
    got = {}

    def fake_search_receptacle(ctx, rid, sought, found, stop=None):
        got["stop"] = stop
        return [], True

    monkeypatch.setattr(searchers, "search_receptacle", fake_search_receptacle)
    search.look(episode, Search("mug_0", "kitchen_0/fridge_0"))
    return got["stop"]


def test_the_look_stops_once_the_receptacle_is_seen_empty_for_the_object(monkeypatch):
    covered = {"kitchen_0/fridge_0": 0.5}
    stop = _stop_of(monkeypatch, RandomSearch(), _episode(covered, set()))
    assert not stop()
    covered["kitchen_0/fridge_0"] = 0.9  # the views inside showed 90% of where a mug could rest
    assert stop()


def test_the_look_stops_when_the_object_is_seen_and_not_on_coverage_when_told_not_to(monkeypatch):
    seen: set[str] = set()
    s = RandomSearch()
    s.stop_when_seen_empty = False
    stop = _stop_of(monkeypatch, s, _episode({"kitchen_0/fridge_0": 1.0}, seen))
    assert not stop()
    seen.add("mug_0")
    assert stop()


def test_the_v0_search_has_no_stop(monkeypatch):
    assert _stop_of(monkeypatch, RandomSearch(algorithm1=False), _episode({}, set())) is None


def test_a_second_chance_search_of_a_receptacle_seen_empty_looks_for_real(monkeypatch):
    # every candidate seen empty: the second chance goes round them all again. Stopping on the
    # seen-empty rule there ended each search at its first view (seed 6565 multi-10-po #6, real
    # tier: socks on a sofa the far views had missed, never looked at again; gave up)
    seen: set[str] = set()
    stop = _stop_of(monkeypatch, RandomSearch(), _episode({"kitchen_0/fridge_0": 0.95}, seen))
    assert not stop()
    seen.add("mug_0")
    assert stop()
