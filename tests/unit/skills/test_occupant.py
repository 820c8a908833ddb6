"""Which object occupies a release spot (the place skill refuses to release into one)."""

from __future__ import annotations

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.skills.scene import occupant_of

CEREAL = Box3D((1.0, 1.0, 0.16), (0.199, 0.08, 0.185), 0.0)


def test_a_swap_partner_standing_on_the_goal_occupies_it():
    partner = Box3D((1.02, 0.99, 0.13), (0.12, 0.12, 0.12), 0.3)
    assert occupant_of(CEREAL, {"partner": partner}) == "partner"


def test_a_thin_object_under_the_footprint_occupies_it_though_it_never_penetrates_3_cm():
    marker = Box3D((1.03, 1.0, 0.08), (0.02, 0.13, 0.02), 0.0)
    assert occupant_of(CEREAL, {"marker": marker}) == "marker"


def test_a_neighbour_grazed_by_a_perceived_goal_a_little_off_does_not():
    # 2 cm of overlap at the edge, centre outside: a goal perceived 5 cm off next to a
    # neighbour 3 cm away (the generator's gap) must still be placeable
    neighbour = Box3D((1.0 + 0.0995 + 0.05 - 0.02, 1.0, 0.13), (0.10, 0.10, 0.12), 0.0)
    assert occupant_of(CEREAL, {"neighbour": neighbour}) is None


def test_objects_on_another_shelf_or_clear_of_it_do_not():
    above = Box3D((1.0, 1.0, 0.60), (0.12, 0.12, 0.12), 0.0)
    beside = Box3D((1.2, 1.0, 0.13), (0.12, 0.12, 0.12), 0.0)
    assert occupant_of(CEREAL, {"above": above, "beside": beside}) is None
    assert occupant_of(CEREAL, {}) is None
