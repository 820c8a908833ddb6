import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mopor_maniskill.policies.collision import detect_collisions

from mopor_maniskill.core.boxes import Box3D, BoxArray, boxes_overlap
from mopor_maniskill.core.collision import ObjectFootprint

Z = 0.75


def cube(x, y, s=0.1):
    return Box3D((x, y, Z + s / 2), (s, s, s))


def obj(name, cur, goal):
    return ObjectFootprint(name, cube(*cur), cube(*goal), "table", "table")


def test_each_case_is_detected_with_the_right_direction():
    objs = [
        obj("a", (-0.4, 0.0), (0.4, 0.0)),  # a sits on b's goal: a blocks b
        obj(
            "b", (0.0, 0.3), (-0.4, 0.0)
        ),  # ... and b's current is not on a's goal -> blocked, not swap
        obj("c", (0.4, 0.0), (0.0, -0.3)),  # c sits on a's goal: c blocks a
        obj("d", (0.8, 0.3), (0.8, -0.3)),  # d and e swap
        obj("e", (0.8, -0.3), (0.8, 0.3)),
        obj("f", (-0.8, 0.3), (-0.8, -0.3)),  # f: nothing
    ]
    cm = detect_collisions(objs)
    assert cm.blockers_of("b") == ("a",)
    assert cm.blockers_of("a") == ("c",)
    assert cm.blockers_of("f") == ()
    assert cm.pair_case("a", "b") == "blocked" and cm.pair_case("b", "a") == "blocked"
    assert cm.pair_case("a", "c") == "blocked"
    assert cm.pair_case("d", "e") == "swap"
    assert cm.pair_case("a", "f") == "none" and cm.pair_case("b", "c") == "none"
    assert cm.swap_pairs() == (("d", "e"),)
    # paper, (i, j) = (a, b): (i) B_a ∩ (B_b at p_b) true, (ii) (B_a at p_a) ∩ B_b false
    i, j = cm.index("a"), cm.index("b")
    assert cm.blocks[i, j] and not cm.blocks[j, i]
    assert not cm.goals_overlap.any() and not cm.currents_overlap.any()


def test_objects_on_different_shelves_do_not_collide():
    low = ObjectFootprint(
        "low", Box3D((0, 0, 0.45), (0.1, 0.1, 0.1)), Box3D((1, 0, 0.45), (0.1, 0.1, 0.1)), "s", "s"
    )
    high = ObjectFootprint(
        "high", Box3D((2, 0, 0.85), (0.1, 0.1, 0.1)), Box3D((0, 0, 0.85), (0.1, 0.1, 0.1)), "s", "s"
    )
    assert detect_collisions([low, high]).pair_case(0, 1) == "none"


def test_inconsistent_states_are_flagged_and_duplicate_ids_rejected():
    cm = detect_collisions([obj("a", (0, 0), (0.5, 0)), obj("b", (0.05, 0), (0.52, 0))])
    assert cm.currents_overlap[0, 1] and cm.goals_overlap[0, 1]
    with pytest.raises(ValueError, match="duplicate object ids"):
        detect_collisions([obj("a", (0, 0), (1, 0)), obj("a", (2, 0), (3, 0))])


pos = st.floats(-0.6, 0.6)
footprint = st.builds(
    lambda x, y, s, yaw: Box3D((x, y, Z + s / 2), (s, s * 1.5, s), yaw),
    pos,
    pos,
    st.floats(0.05, 0.3),
    st.floats(-math.pi, math.pi),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(footprint, footprint), min_size=1, max_size=12))
def test_vectorised_detection_matches_a_pairwise_loop(pairs):
    objs = [ObjectFootprint(f"o{k}", c, g, "t", "t") for k, (c, g) in enumerate(pairs)]
    cm = detect_collisions(objs)
    n = len(objs)
    for i in range(n):
        for j in range(n):
            if i == j:
                assert not cm.blocks[i, j]
                continue
            cond_i = boxes_overlap(
                BoxArray.from_boxes([objs[i].current]), BoxArray.from_boxes([objs[j].goal])
            )[0]
            cond_ii = boxes_overlap(
                BoxArray.from_boxes([objs[i].goal]), BoxArray.from_boxes([objs[j].current])
            )[0]
            assert cm.blocks[i, j] == cond_i and cm.blocks[j, i] == cond_ii
            assert cm.pair_case(i, j) == ("none", "blocked", "swap")[int(cond_i) + int(cond_ii)]
    assert (cm.currents_overlap == cm.currents_overlap.T).all()
    assert np.array_equal(cm.misplaced, [o.misplaced for o in objs])
