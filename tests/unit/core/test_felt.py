"""A failed place that names its occupant is an observation of it at the target (Algorithm 1,
lines 18-19): the world model takes it where the views did not show the occupant on the target."""

from __future__ import annotations

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.world_model import ObjectEntry, with_felt

TARGET = Box3D((1.0, 0.0, 0.8), (0.07, 0.05, 0.07))  # where the carried apple would have gone


def entry(oid: str, xy, size=(0.15, 0.2, 0.25)) -> ObjectEntry:
    c = (float(xy[0]), float(xy[1]), 0.8)
    return ObjectEntry(oid, oid.split("_")[0], c, Box3D(c, size))


def test_an_occupant_the_views_did_not_show_is_added_at_the_target():
    out = with_felt((entry("mug_0", (3.0, 0.0)),), [(entry("wrench_0", (1.0, 0.0)), TARGET)])
    assert [e.object_id for e in out] == ["mug_0", "wrench_0"] and out[1].centroid[0] == 1.0


def test_an_occupant_seen_only_by_its_near_face_is_moved_onto_the_target():
    # the views saw a 1 cm slab of the teddy bear in front of the apple's goal: clear of the target
    seen = (entry("teddy_bear_0", (1.0, 0.06), size=(0.2, 0.01, 0.24)),)
    (e,) = with_felt(seen, [(entry("teddy_bear_0", (1.0, 0.0)), TARGET)])
    assert e.centroid[1] == 0.0 and e.box.size[1] == 0.2


def test_an_occupant_the_views_showed_on_the_target_keeps_its_perceived_box():
    seen = (entry("teddy_bear_0", (1.02, 0.03)),)
    (e,) = with_felt(seen, [(entry("teddy_bear_0", (1.0, 0.0)), TARGET)])
    assert e.centroid[:2] == (1.02, 0.03)
    assert with_felt(seen, []) == seen
