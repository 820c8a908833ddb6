"""The planner-facing calls of the shipped model, on labels never seen in training."""

import numpy as np
import pytest
from mopor_maniskill.policies.uodm import ReceptacleCandidate as RC
from mopor_maniskill.policies.uodm.data import PROJECT_RECEPTACLE_ALIASES, canonical_receptacle

from mopor_maniskill.core.receptacle_catalog import RECEPTACLE_CATEGORIES

pytestmark = pytest.mark.encoder

APARTMENT = [
    RC("kitchen", "fridge", "k_fridge"),
    RC("kitchen", "stove", "k_stove"),
    RC("kitchen", "kitchen_cabinet", "k_cab"),
    RC("kitchen", "counter", "k_counter"),
    RC("bathroom", "toilet", "b_toilet"),
    RC("bathroom", "sink", "b_sink"),
    RC("bathroom", "bathroom_cabinet", "b_cab"),
    RC("bedroom", "bed", "bed_bed"),
    RC("bedroom", "nightstand", "bed_night"),
    RC("bedroom", "wardrobe", "bed_wardrobe"),
    RC("living_room", "sofa", "l_sofa"),
    RC("living_room", "tv_stand", "l_tv"),
    RC("office", "desk", "o_desk"),
    RC("hallway", "shelf", "h_shelf"),
]


def _pos(ranked):
    return {rid: i for i, (rid, _) in enumerate(ranked)}


@pytest.mark.parametrize(
    "obj, above, below",
    [
        ("frying_pan", ["k_stove", "k_cab"], ["b_toilet", "bed_bed"]),
        ("milk_carton", ["k_fridge"], ["b_toilet", "bed_wardrobe"]),
        ("shampoo", ["b_cab"], ["k_stove", "k_fridge"]),
    ],
)
def test_obvious_unseen_objects_rank_plausible_above_implausible(shipped_model, obj, above, below):
    pos = _pos(shipped_model.rank_receptacles(obj, APARTMENT))
    for a in above:
        for b in below:
            assert pos[a] < pos[b], f"{obj}: {a} ranked {pos[a]}, below {b} at {pos[b]}"


def test_ranking_is_a_sorted_permutation_of_the_ids(shipped_model):
    ranked = shipped_model.rank_receptacles("garden gnome", APARTMENT)
    assert sorted(r for r, _ in ranked) == sorted(rc.id for rc in APARTMENT)
    scores = [s for _, s in ranked]
    assert scores == sorted(scores, reverse=True)
    assert all(-1.0 <= s <= 1.0 for s in scores)


def test_batch_call_matches_single_calls(shipped_model):
    objs = ["frying_pan", "toothbrush", "teddy bear"]
    batch = shipped_model.rank_receptacles_batch(objs, APARTMENT)
    for obj, got in zip(objs, batch):
        single = shipped_model.rank_receptacles(obj, APARTMENT)
        assert [r for r, _ in got] == [r for r, _ in single]
        np.testing.assert_allclose([s for _, s in got], [s for _, s in single], atol=1e-5)


def test_implausible_pairs_rank_after_probable_ones(shipped_model):
    objs, rooms, recs = (
        ["frying_pan"] * len(APARTMENT),
        [r.room for r in APARTMENT],
        [r.category for r in APARTMENT],
    )
    res = shipped_model.predict_pairs(objs, rooms, recs)
    probable = res.p_probable >= shipped_model.config.threshold
    assert probable.any() and (~probable).any()
    assert res.score[probable].min() > res.score[~probable].max()


def test_bad_calls_are_errors(shipped_model):
    with pytest.raises(ValueError, match="duplicate receptacle ids"):
        shipped_model.rank_receptacles(
            "mug", [RC("kitchen", "sink", "a"), RC("bathroom", "sink", "a")]
        )
    with pytest.raises(ValueError, match="object label '' is empty"):
        shipped_model.score_pairs([""], ["kitchen"], ["sink"])
    assert shipped_model.rank_receptacles("mug", []) == []


def test_project_receptacle_names_score_as_their_housekeep_category(shipped_model):
    """The apartments' 'nightstand' or 'office' are scored as the Housekeep names the networks
    learned ('chest', 'home_office'), not as unseen words."""
    project = shipped_model.score_pairs(["apple", "book", "laptop"], ["kitchen", "bedroom", "office"],
                                        ["kitchen_cabinet", "nightstand", "desk"])
    housekeep = shipped_model.score_pairs(["apple", "book", "laptop"], ["kitchen", "bedroom", "home_office"],
                                          ["bottom_cabinet", "chest", "table"])
    np.testing.assert_allclose(project, housekeep)
    assert canonical_receptacle("fridge") == "fridge"  # Housekeep names pass through
    unknown = set(PROJECT_RECEPTACLE_ALIASES) - set(RECEPTACLE_CATEGORIES)
    assert not unknown, f"aliases for categories the apartments never have: {unknown}"
