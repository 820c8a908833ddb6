"""Exploration recall rows: where an object sits, its size bucket, the CSV round trip, the table."""

from __future__ import annotations

from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.eval.exploration_recall import (
    LOCATION_CLASSES,
    EpisodeRecall,
    ObjectRecall,
    location_class,
    objects_of,
    read_rows,
    recall_table,
    size_bucket,
    write_rows,
)


def test_size_buckets_use_the_middle_extent():
    assert size_bucket((0.13, 0.02, 0.02)) == "small"  # a marker: long, but 2 cm wide
    assert size_bucket((0.09, 0.09, 0.1)) == "medium"
    assert size_bucket((0.3, 0.2, 0.05)) == "large"


def test_every_surface_of_the_default_episode_has_a_location_class():
    spec = default_episode(0)
    seen = set()
    for rec in spec.receptacles:
        for s in rec.surfaces:
            c = location_class(rec, s)
            assert c in LOCATION_CLASSES
            seen.add(c)
            if s.joint is not None and rec.joint(s.joint).kind == "prismatic":
                assert c == "drawer"
            elif not s.enclosed and s.z >= rec.size[2] - 0.05:
                assert c == "open_top"
    assert "open_top" in seen


def test_rows_round_trip_and_the_table_names_what_was_missed(tmp_path):
    spec = default_episode(0)
    first = spec.objects[0].id
    found = [o.id for o in spec.objects[1:]]
    rows = objects_of(spec, 7, 3, found, {first: 0}, {first: 0}, {first: False})
    assert [r.found for r in rows] == [False] + [True] * (len(rows) - 1)
    assert [r.observable for r in rows] == [False] + [True] * (len(rows) - 1)
    ep = EpisodeRecall(spec.split, 7, 3, spec.episode_id, len(rows), len(found), 100.0, 300, 10.0, 2, 3.5, first)
    write_rows(tmp_path / "objects.csv", rows)
    write_rows(tmp_path / "episodes.csv", [ep])
    back = read_rows(tmp_path / "objects.csv", ObjectRecall)
    assert back == rows
    eps = read_rows(tmp_path / "episodes.csv", EpisodeRecall)
    assert eps == [ep] and not eps[0].complete
    table = recall_table(back, eps)
    assert f"objects found: {len(found)}/{len(rows)}" in table
    assert "episodes complete: 0/1" in table
    assert "missed: 1, of which hidden from every reachable stand: 1" in table
    assert first in table.split("missed objects")[1]


def test_an_object_on_an_open_top_is_observable_unless_no_stand_is_reachable():
    from mopor_maniskill.core.navgrid import M2D
    from mopor_maniskill.eval.exploration_recall import observable_from_stands

    spec = default_episode(0)
    geo = M2D.from_episode(spec).geodesics
    on_top = next(o for o in spec.objects
                  if not spec.receptacle(o.goal.receptacle_id).surface(o.goal.surface_id).enclosed)
    assert observable_from_stands(spec, on_top.id, geo)

    class Nowhere:  # a map where no stand is reachable
        def approach(self, xy, max_snap_m=None):
            from types import SimpleNamespace
            return SimpleNamespace(ok=False, xy=xy)

    assert not observable_from_stands(spec, on_top.id, Nowhere())
